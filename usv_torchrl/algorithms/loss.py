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

import copy
import time

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn
from torchrl.data import TensorDictPrioritizedReplayBuffer
from torchrl.envs.utils import step_mdp
from torchrl.objectives import DDPGLoss, SoftUpdate, ValueEstimators
from torchrl.objectives.utils import distance_loss

from usv_torchrl.algorithms.replay import PRIORITY_KEY
from usv_torchrl.errors import ConfigError

__all__ = [
    "ADAM_IMPLS", "BoundDDPGLoss", "ForeachSoftUpdate", "bound_copy", "build_adam", "build_loss_forward",
    "build_loss_module",
    "build_optimizers", "build_target_updater", "optimizer_parameters", "set_adam_impl", "trainable_parameters",
    "update_step",
]

#: ``algo.optimizer_impl`` -> the ``torch.optim.Adam`` flags. ``for_loop`` is what CPU Adam picks by
#: default; ``foreach`` does the same per-tensor arithmetic in fewer calls (bitwise the same
#: parameters); ``fused`` is one kernel per step whose rounding differs.
ADAM_IMPLS: dict[str, dict[str, bool]] = {
    "for_loop": {"foreach": False, "fused": False},
    "foreach": {"foreach": True, "fused": False},
    "fused": {"foreach": False, "fused": True},
}


def build_loss_module(
    actor: TensorDictModuleBase,
    critic: TensorDictModuleBase,
    gamma: float,
    loss_function: str = "l2",
    bound: bool = True,
) -> DDPGLoss:
    """DDPG loss with target actor and critic, TD(0) target ``r + gamma (1 - terminated) Q'(s', pi'(s'))``:
    :class:`BoundDDPGLoss` (TorchRL's ``DDPGLoss``, bitwise, without its per-call parameter swaps),
    or with ``bound=False`` TorchRL's ``DDPGLoss`` itself (what the benchmarks compare against, and
    what a caller that swaps the loss's parameters itself, e.g. under ``torch.vmap``, needs).

    The loss module holds the online parameters by reference (training it
    trains ``actor`` and ``critic``) and its own target copies
    (``target_actor_network_params``, ``target_value_network_params``),
    initialised equal to the online ones.
    """
    if loss_function not in ("l2", "l1", "smooth_l1"):
        raise ConfigError(f"algo.loss_function: expected 'l2', 'l1' or 'smooth_l1', got {loss_function!r}")
    if not 0.0 <= gamma <= 1.0:
        raise ConfigError(f"algo.gamma must be in [0, 1], got {gamma}")
    loss = (BoundDDPGLoss if bound else DDPGLoss)(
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


def bound_copy(module: nn.Module, params: TensorDictBase) -> nn.Module:
    """A copy of ``module`` that holds the tensors of ``params`` themselves (``to_module``, not copies
    of them: whatever writes those tensors in place, an optimizer, a soft update, ``load_state_dict``,
    moves the copy too), with no gradient on them: a network evaluated with other weights, e.g. the
    target actor, without swapping them in and out on every call."""
    copied = copy.deepcopy(module)
    params.to_module(copied)
    for p in copied.parameters():  # Parameter wrappers of the bound tensors
        p.requires_grad_(False)
    return copied


class BoundDDPGLoss(DDPGLoss):
    """TorchRL's ``DDPGLoss`` with its four parameter swaps per call replaced by modules bound once.

    ``DDPGLoss`` runs each network under ``params.to_module(network)``: the online actor and critic
    with their own parameters, the critic with detached parameters (the actor loss), the
    actor-critic with the target parameters (the TD(0) target). Each swap walks every leaf in
    and out (~0.25 ms, ~1 ms of a ~6 ms update on the 2-core VM). Here the online networks run as
    they are (they hold ``actor_network_params`` / ``value_network_params`` themselves), and
    a copy of the critic and of the actor-critic hold the detached and the target tensors (views
    of the same storage, not copies: optimizer steps, soft updates and ``load_state_dict`` write
    them in place, so the copies follow). Same operations on the same tensors: losses, gradients
    and ``td_error`` equal ``DDPGLoss``'s bit for bit (``tests/test_replay_loss.py``).

    The copies are kept outside ``nn.Module``'s registry (no new ``state_dict`` keys, checkpoints
    unchanged) and bound again after ``.to()`` / ``_apply``, which may replace tensors."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._bind()

    def _bind(self) -> None:
        online = {id(p) for p in self.parameters()}
        critic = bound_copy(self.value_network, self._cached_detached_value_params)
        target = bound_copy(self.actor_critic, self._cached_target_params)
        if any(id(p) in online for module in (critic, target) for p in module.parameters()):
            raise RuntimeError("a bound copy holds an online parameter of the loss module")
        self.__dict__["_detached_critic"] = critic
        self.__dict__["_target_actor_critic"] = target

    def _apply(self, *args, **kwargs):
        out = super()._apply(*args, **kwargs)
        if "_target_actor_critic" in self.__dict__:
            self._bind()
        return out

    def loss_actor(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict]:
        # DDPGLoss.loss_actor, with the bound networks
        weights = self._maybe_get_priority_weight(tensordict)
        td_copy = tensordict.select(*self.actor_in_keys, *self.value_exclusive_keys, strict=False).detach()
        td_copy = self._detached_critic(self.actor_network(td_copy))
        loss_actor = -td_copy.get(self.tensor_keys.state_action_value).squeeze(-1)
        return self._reduce_loss(loss_actor, tensordict=tensordict, weights=weights), {}

    def loss_value(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict]:
        # DDPGLoss.loss_value, with the bound networks; TorchRL's TD(0) estimator given the next value
        weights = self._maybe_get_priority_weight(tensordict)
        td_copy = tensordict.select(*self.value_network.in_keys, strict=False).detach()
        self.value_network(td_copy)
        pred_val = td_copy.get(self.tensor_keys.state_action_value).squeeze(-1)

        step_td = step_mdp(tensordict, keep_other=False)
        self._target_actor_critic(step_td)
        next_value = step_td.get(self.value_estimator.tensor_keys.value)
        target_value = self.value_estimator.value_estimate(tensordict, next_value=next_value).squeeze(-1)

        loss_value = distance_loss(pred_val, target_value, loss_function=self.loss_function)
        td_error = (pred_val - target_value).pow(2).detach()
        if tensordict.device is not None:
            td_error = td_error.to(tensordict.device)
        tensordict.set(self.tensor_keys.priority, td_error, inplace=True)
        with torch.no_grad():
            metadata = {
                "td_error": td_error,
                "pred_value": pred_val,
                "target_value": target_value,
                "target_value_max": target_value.max(),
                "pred_value_max": pred_val.max(),
            }
        return self._reduce_loss(loss_value, tensordict=tensordict, weights=weights), metadata


class ForeachSoftUpdate(SoftUpdate):
    """TorchRL's ``SoftUpdate`` with its per-tensor loop made one ``torch._foreach_lerp_`` call.

    ``SoftUpdate.step`` runs ``target.data.lerp_(source.data, 1 - eps)`` over TensorDicts, one
    Python-level ``lerp_`` per tensor (~0.2 ms for the 12 tensors of actor and critic); the
    foreach call does the same ``lerp_`` on every pair (bitwise the same targets) in ~0.02 ms.
    The pairs are gathered once, at the first step: the loss module's target and online tensors
    are updated in place by the optimizers and by ``load_state_dict``, never replaced.
    """

    _pairs: tuple[list[torch.Tensor], list[torch.Tensor]] | None = None

    def step(self) -> None:
        if not self.initialized:
            raise RuntimeError(f"{type(self).__name__} must be initialized (init_()) before step()")
        if self._pairs is None:
            targets, sources = [], []
            for name, source in self._sources.items():
                target = self._targets.get(f"target_{name}")
                for key, leaf in source.items(True, True):
                    if target.get(key).requires_grad:
                        raise RuntimeError("the target parameter is part of a graph.")
                    targets.append(target.get(key).data)
                    sources.append(leaf.data)
            self._pairs = (targets, sources)
        torch._foreach_lerp_(*self._pairs, 1 - self.eps)


def build_target_updater(loss: DDPGLoss, tau: float) -> SoftUpdate:
    """Polyak averaging ``target <- (1 - tau) * target + tau * online``, applied by ``updater.step()``
    (:class:`ForeachSoftUpdate`: TorchRL's ``SoftUpdate``, bitwise, in one call)."""
    if not 0.0 < tau <= 1.0:
        raise ConfigError(f"algo.tau must be in (0, 1], got {tau}")
    return ForeachSoftUpdate(loss, tau=float(tau))


def trainable_parameters(params) -> list[nn.Parameter]:
    """The parameters of a loss module's ``TensorDictParams`` that get gradients: what an optimizer
    steps (the params also hold buffers, e.g. TanhModule's action_low/high)."""
    return [p for p in params.values(True, True) if isinstance(p, nn.Parameter) and p.requires_grad]


def _adam_flags(impl: str) -> dict[str, bool]:
    if impl not in ADAM_IMPLS:
        raise ConfigError(f"algo.optimizer_impl: expected one of {sorted(ADAM_IMPLS)}, got {impl!r}")
    return ADAM_IMPLS[impl]


def build_adam(params, lr: float, weight_decay: float = 0.0, impl: str = "foreach") -> torch.optim.Adam:
    """``torch.optim.Adam`` over ``params`` with the implementation ``impl`` (:data:`ADAM_IMPLS`)."""
    return torch.optim.Adam(params, lr=float(lr), weight_decay=float(weight_decay), **_adam_flags(impl))


def set_adam_impl(opt: torch.optim.Optimizer, impl: str) -> None:
    """Put ``impl``'s flags back into every group of ``opt``: ``load_state_dict`` restores the flags
    the checkpoint was saved with, and the run's ``algo.optimizer_impl`` should win."""
    flags = _adam_flags(impl)
    for group in opt.param_groups:
        group.update(flags)


def build_optimizers(
    loss: DDPGLoss,
    actor_lr: float,
    critic_lr: float,
    weight_decay: float = 0.0,
    impl: str = "foreach",
) -> tuple[torch.optim.Adam, torch.optim.Adam]:
    """Two Adam optimizers: over the actor's parameters and over the critic's (no overlap).

    The target copies are not optimized (they only follow by soft update). ``impl`` is
    ``algo.optimizer_impl`` (:data:`ADAM_IMPLS`).
    """
    actor_params = trainable_parameters(loss.actor_network_params)
    critic_params = trainable_parameters(loss.value_network_params)
    actor_ids = {id(p) for p in actor_params}
    if any(id(p) in actor_ids for p in critic_params):
        raise ValueError("the actor and the critic share parameters; DDPG here expects separate networks")
    actor_opt = build_adam(actor_params, actor_lr, weight_decay, impl)
    critic_opt = build_adam(critic_params, critic_lr, weight_decay, impl)
    return actor_opt, critic_opt


class _CompiledForward:
    """``torch.compile(forward)``, called eagerly once first (TorchRL's losses set lazy attributes on
    their first call, which would otherwise make the compiled code recompile at the second).
    ``compile_seconds`` is the wall time of the compiling call.

    Meant for one learner per process: the compiled code is guarded on the learner's parameters, so
    a second learner of the same loss class compiles again (and after dynamo's ``recompile_limit``
    of them, runs eagerly). On the 2-core CPU VM it is slower than eager (BENCHMARKS.md): inductor's
    CPU kernel that stores ReLU's backward mask as bools takes ~0.5 ms where eager takes ~0.02 ms,
    and evaluating the guards of TorchRL's loss costs ~0.3 ms a call."""

    def __init__(self, forward) -> None:
        self.eager = forward
        # fallback_random: inductor draws random numbers with ATen's generator, as eager does (TD3's
        # target-smoothing noise), so a compiled run follows the eager run's random stream.
        self.compiled = torch.compile(forward, dynamic=False, options={"fallback_random": True})
        self.calls = 0
        self.compile_seconds: float | None = None

    def __call__(self, batch: TensorDictBase):
        self.calls += 1
        if self.calls == 1:
            return self.eager(batch)
        if self.calls == 2:
            start = time.perf_counter()
            out = self.compiled(batch)
            self.compile_seconds = time.perf_counter() - start
            return out
        return self.compiled(batch)


def build_loss_forward(loss, compile: bool = False):
    """What an update calls on its batch: the TorchRL loss module itself, or, if ``compile``
    (``algo.compile``), that module compiled with ``torch.compile``."""
    if not isinstance(compile, bool):
        raise ConfigError(f"algo.compile must be true or false, got {compile!r}")
    return _CompiledForward(loss) if compile else loss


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
    forward=None,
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
    ``step_actor=False`` only the critic (and the targets) move. ``forward`` replaces ``loss`` as
    the callable that computes the losses (:func:`build_loss_forward`).
    """
    loss_td = (loss if forward is None else forward)(batch)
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
