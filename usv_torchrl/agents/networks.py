"""Actor and critic factories for DDPG (the paper's deterministic policy and Q network).

In the style of TorchRL's ``sota-implementations/ddpg/utils.py``:

* actor: ``observation -> MLP -> "param" -> TanhModule -> "action"``, the tanh
  squashing maps the unbounded MLP output onto the action spec bounds;
* critic: ``ValueOperator(MLP(cat(observation, action)))`` writing
  ``"state_action_value"`` (the key :class:`torchrl.objectives.DDPGLoss` reads).

Both networks get explicit ``in_features`` so no lazy layers are created: the
parameters exist at construction time, which the optimizers, the target copies
made by ``DDPGLoss`` and ``state_dict`` checkpoints all need.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.data import TensorSpec
from torchrl.modules import MLP, TanhModule, ValueOperator

from usv_torchrl.errors import ConfigError

__all__ = [
    "ACTIVATIONS", "FINAL_LAYER_INIT", "build_ddpg_agent", "build_mlp", "get_activation",
    "unbatched_action_spec",
]

#: Activation names accepted by ``algo.activation``.
ACTIVATIONS: dict[str, type[nn.Module]] = {
    "relu": nn.ReLU,
    "tanh": nn.Tanh,
    "elu": nn.ELU,
    "leaky_relu": nn.LeakyReLU,
}

# DDPG (Lillicrap et al. 2016, sec. 7): the last actor layer is drawn from
# U(-3e-3, 3e-3) so that the initial pre-tanh outputs are near zero and the
# first actions are not saturated at the bounds.
FINAL_LAYER_INIT = 3e-3


def get_activation(name: str) -> type[nn.Module]:
    """Return the activation class for ``algo.activation`` (``relu``, ``tanh``, ``elu``, ``leaky_relu``)."""
    try:
        return ACTIVATIONS[str(name).lower()]
    except KeyError:
        raise ConfigError(
            f"algo.activation: unknown activation {name!r}; "
            f"expected one of {sorted(ACTIVATIONS)}"
        ) from None


def unbatched_action_spec(action_spec: TensorSpec) -> TensorSpec:
    """Drop the leading (environment) batch dimensions of an action spec.

    ``USVEnv.action_spec`` is ``Bounded(-1, 1, (N, 2))``; the networks and the
    noise modules must work for any batch (N env rows during collection, the
    replay batch size during training), so they get the per-row spec ``(2,)``.
    All env rows share the same bounds, so the first row is taken.
    """
    while action_spec.ndim > 1:
        action_spec = action_spec[0]
    return action_spec


def build_mlp(
    in_features: int,
    out_features: int,
    hidden: Sequence[int],
    activation: str,
    final_init: float | None = None,
    layer_norm: bool = False,
) -> MLP:
    """An ``MLP`` with ``hidden`` widths and ``activation`` (``algo.activation``).

    ``layer_norm``: a ``LayerNorm`` after every hidden linear layer (before its activation). It
    draws no random numbers, so the linear layers' initial weights are those of the plain MLP.

    ``final_init``: redraw the last layer's weights and biases from ``U(-final_init, final_init)``
    (after the default initialisation, weights first), e.g. ``FINAL_LAYER_INIT`` for a policy head.
    """
    hidden = [int(h) for h in hidden]
    if not hidden or any(h <= 0 for h in hidden):
        raise ValueError(f"hidden layer sizes must be a non-empty list of positive ints, got {hidden}")
    mlp = MLP(
        in_features=in_features,
        out_features=out_features,
        num_cells=hidden,
        activation_class=get_activation(activation),
        norm_class=nn.LayerNorm if layer_norm else None,
        norm_kwargs=[{"normalized_shape": h} for h in hidden] if layer_norm else None,
    )
    if final_init is not None:
        last = [m for m in mlp.modules() if isinstance(m, nn.Linear)][-1]
        with torch.no_grad():
            last.weight.uniform_(-final_init, final_init)
            last.bias.uniform_(-final_init, final_init)
    return mlp


def build_ddpg_agent(
    observation_dim: int,
    action_spec: TensorSpec,
    actor_hidden: Sequence[int] = (256, 256),
    critic_hidden: Sequence[int] = (256, 256),
    activation: str = "relu",
    device: torch.device | str = "cpu",
    critic_layer_norm: bool = False,
) -> tuple[TensorDictSequential, ValueOperator]:
    """Build the DDPG actor and critic.

    Args:
        observation_dim: size ``D`` of the ``"observation"`` vector.
        action_spec: a ``Bounded`` action spec; batched (``env.action_spec``,
            shape ``(N, A)``) or not (``env.action_spec_unbatched``, ``(A,)``).
        actor_hidden, critic_hidden: hidden layer widths.
        activation: ``relu`` | ``tanh`` | ``elu`` | ``leaky_relu`` (``algo.activation``).
        device: where the parameters live.
        critic_layer_norm: LayerNorm in the critic's hidden layers (``algo.critic_layer_norm``).

    Returns:
        ``(actor, critic)``. The actor reads ``"observation"`` and writes
        ``"param"`` (pre-tanh) and ``"action"`` (within the spec bounds); the
        critic reads ``"observation"`` and ``"action"`` and writes
        ``"state_action_value"`` ``[..., 1]``.
    """
    spec = unbatched_action_spec(action_spec).to(device)
    action_dim = int(spec.shape[-1])
    observation_dim = int(observation_dim)

    actor_mlp = build_mlp(observation_dim, action_dim, actor_hidden, activation, final_init=FINAL_LAYER_INIT)
    actor = TensorDictSequential(
        TensorDictModule(actor_mlp, in_keys=["observation"], out_keys=["param"]),
        TanhModule(in_keys=["param"], out_keys=["action"], spec=spec),
    )

    # MLP concatenates its positional inputs along the last dim, so the
    # ValueOperator's two in_keys become cat(observation, action).
    critic_mlp = build_mlp(observation_dim + action_dim, 1, critic_hidden, activation, layer_norm=critic_layer_norm)
    critic = ValueOperator(critic_mlp, in_keys=["observation", "action"])
    return actor.to(device), critic.to(device)
