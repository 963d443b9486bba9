"""DDPG loss, target networks, optimizers and one gradient update with PER priority write-back.

What TorchRL 0.15's ``DDPGLoss`` does (``torchrl/objectives/ddpg.py``), which
the functions below rely on:

* critic loss (``loss_value``): ``l(Q(s, a), y)`` with
  ``y = r + gamma * (1 - terminated) * Q'(s', pi'(s'))`` from the TD(0)
  estimator and the *target* actor/critic (``delay_actor=True``,
  ``delay_value=True``). The input is ``.detach()``-ed, so no gradient reaches
  the actor. ``l2`` is ``F.mse_loss`` without the 1/2 factor.
* actor loss (``loss_actor``): ``-Q(s, pi(s))`` evaluated with a *detached*
  copy of the critic parameters, so the actor loss puts no gradient on the
  critic. Summing both losses and stepping two optimizers is therefore the
  same as two separate backward passes.
* with ``use_prioritized_weights="auto"`` and a ``"priority_weight"`` entry in
  the batch (the PER importance weights), BOTH the critic and the actor losses
  are reduced as a weighted mean ``sum(w * l) / sum(w)`` (``_reduce`` in
  ``torchrl/objectives/utils.py``; ``loss_actor`` also calls
  ``_maybe_get_priority_weight``). PER (Schaul et al.) only prescribes the
  weights for the TD loss; TorchRL applies them to the actor too.
* it writes the per-sample SQUARED TD error ``(Q - y)^2`` into the batch
  under ``"td_error"`` (in place). The paper's priority (Eq. 10) is ``|delta|``,
  so :func:`update_step` writes ``sqrt`` of it under ``"td_abs_error"``, the
  buffer's priority key.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn
from torchrl.data import TensorDictPrioritizedReplayBuffer
from torchrl.objectives import DDPGLoss, SoftUpdate, ValueEstimators

from usv_torchrl.algorithms.replay import PRIORITY_KEY
from usv_torchrl.errors import ConfigError

__all__ = [
    "build_loss_module", "build_optimizers", "build_target_updater", "optimizer_parameters",
    "trainable_parameters", "update_step",
]


def build_loss_module(
    actor: TensorDictModuleBase,
    critic: TensorDictModuleBase,
    gamma: float,
    loss_function: str = "l2",
) -> DDPGLoss:
    """DDPG loss with target actor and critic, TD(0) target ``r + gamma (1 - terminated) Q'(s', pi'(s'))``.

    The loss module holds the online parameters by reference (training it
    trains ``actor`` and ``critic``) and its own target copies
    (``target_actor_network_params``, ``target_value_network_params``),
    initialised equal to the online ones.
    """
    if loss_function not in ("l2", "l1", "smooth_l1"):
        raise ConfigError(f"algo.loss_function: expected 'l2', 'l1' or 'smooth_l1', got {loss_function!r}")
    if not 0.0 <= gamma <= 1.0:
        raise ConfigError(f"algo.gamma must be in [0, 1], got {gamma}")
    loss = DDPGLoss(
        actor,
        critic,
        loss_function=loss_function,
        # delay_actor defaults to False in TorchRL: DDPG needs a target actor too.
        delay_actor=True,
        delay_value=True,
        use_prioritized_weights="auto",
    )
    # gamma is not a DDPGLoss constructor argument anymore (raises TypeError).
    loss.make_value_estimator(ValueEstimators.TD0, gamma=float(gamma))
    return loss


def build_target_updater(loss: DDPGLoss, tau: float) -> SoftUpdate:
    """Polyak averaging ``target <- (1 - tau) * target + tau * online``, applied by ``updater.step()``."""
    if not 0.0 < tau <= 1.0:
        raise ConfigError(f"algo.tau must be in (0, 1], got {tau}")
    return SoftUpdate(loss, tau=float(tau))


def trainable_parameters(params) -> list[nn.Parameter]:
    """The parameters of a loss module's ``TensorDictParams`` that get gradients: what an optimizer
    steps (the params also hold buffers, e.g. TanhModule's action_low/high)."""
    return [p for p in params.values(True, True) if isinstance(p, nn.Parameter) and p.requires_grad]


def build_optimizers(
    loss: DDPGLoss,
    actor_lr: float,
    critic_lr: float,
    weight_decay: float = 0.0,
) -> tuple[torch.optim.Adam, torch.optim.Adam]:
    """Two Adam optimizers: over the actor's parameters and over the critic's (no overlap).

    The target copies are not optimized (they only follow by soft update).
    """
    actor_params = trainable_parameters(loss.actor_network_params)
    critic_params = trainable_parameters(loss.value_network_params)
    actor_ids = {id(p) for p in actor_params}
    if any(id(p) in actor_ids for p in critic_params):
        raise ValueError("the actor and the critic share parameters; DDPG here expects separate networks")
    actor_opt = torch.optim.Adam(actor_params, lr=float(actor_lr), weight_decay=float(weight_decay))
    critic_opt = torch.optim.Adam(critic_params, lr=float(critic_lr), weight_decay=float(weight_decay))
    return actor_opt, critic_opt


def optimizer_parameters(opt: torch.optim.Optimizer) -> list[torch.Tensor]:
    """Every parameter ``opt`` steps (all its groups), e.g. for gradient-norm clipping."""
    return [p for group in opt.param_groups for p in group["params"]]


def update_step(
    loss: DDPGLoss,
    actor_opt: torch.optim.Optimizer,
    critic_opt: torch.optim.Optimizer,
    target_updater: SoftUpdate,
    batch: TensorDictBase,
    buffer: TensorDictPrioritizedReplayBuffer | None = None,
    max_grad_norm: float | None = None,
    actor_loss_fn=None,
    step_actor: bool = True,
) -> dict[str, float]:
    """One DDPG gradient step on a sampled ``batch``, then soft target update and priority write-back.

    Order: losses on the batch -> backward of ``loss_actor + loss_value`` (the
    two do not share gradients, see the module docstring) -> optional grad-norm
    clipping per network -> both optimizer steps -> ``target_updater.step()`` ->
    ``batch["td_abs_error"] = |delta|`` (TD error of the critic *before* this
    step) -> ``buffer.update_tensordict_priority(batch)`` if a buffer is given
    (the batch must then carry the ``"index"`` the buffer's ``sample()`` wrote).

    Returns floats: ``loss_actor``, ``loss_value``, ``td_abs_error`` (mean
    ``|delta|``), ``q_value`` (mean ``Q(s, a)`` of the batch), and
    ``grad_norm_actor``/``grad_norm_critic`` (before clipping) when
    ``max_grad_norm`` is set.

    ``actor_loss_fn(loss_td, batch) -> tensor`` replaces the actor loss (imitation adds a
    behaviour-cloning term to it); it must put gradients on the actor only. With
    ``step_actor=False`` only the critic (and the targets) move.
    """
    loss_td = loss(batch)
    loss_actor = loss_td["loss_actor"] if actor_loss_fn is None else actor_loss_fn(loss_td, batch)
    loss_value = loss_td["loss_value"]

    actor_opt.zero_grad(set_to_none=True)
    critic_opt.zero_grad(set_to_none=True)
    (loss_actor + loss_value).backward()

    metrics: dict[str, float] = {}
    if max_grad_norm is not None:
        gn_actor = nn.utils.clip_grad_norm_(optimizer_parameters(actor_opt), float(max_grad_norm))
        gn_critic = nn.utils.clip_grad_norm_(optimizer_parameters(critic_opt), float(max_grad_norm))
        metrics["grad_norm_actor"] = float(gn_actor)
        metrics["grad_norm_critic"] = float(gn_critic)
    if step_actor:
        actor_opt.step()
    critic_opt.step()
    target_updater.step()

    # DDPGLoss wrote (pred - target)^2; the paper's priority is |delta|.
    td_abs = batch.get(loss.tensor_keys.priority).detach().sqrt()
    batch.set(PRIORITY_KEY, td_abs)
    if buffer is not None:
        buffer.update_tensordict_priority(batch)

    metrics.update(
        loss_actor=float(loss_actor.detach()),
        loss_value=float(loss_value.detach()),
        td_abs_error=float(td_abs.mean()),
        q_value=float(loss_td["pred_value"].detach().mean()),
    )
    return metrics
