"""TD3, the DDPG family's second learner (``algo.family: td3``): TorchRL's ``TD3Loss``.

TD3 (Fujimoto et al. 2018) adds to DDPG the three changes that make it robust on harder task
distributions: twin critics with the minimum in the target (less over-estimation), target
policy smoothing (clipped noise on the target action) and delayed actor updates. Everything
else is the DDPG family's: the same networks, exploration noise, prioritized buffer (priority
``|delta|``, the larger of the two critics' errors) and soft target updates.

The networks, noise, buffer and checkpoints come from the family's base
(:class:`~usv_torchrl.algorithms.ddpg.OffPolicyActorCritic`); the options are ``algo.td3``
(:class:`~usv_torchrl.algorithms.ddpg.TD3Config`).

What TorchRL 0.15's ``TD3Loss`` does, which :meth:`TD3Algorithm.update` relies on: it returns
``loss_actor`` (``-Q1(s, pi(s))`` through a detached copy of the critics) and ``loss_qvalue``
(the sum over both critics), and writes the per-sample SQUARED TD error (max over the two
critics) under ``"td_error"``.
"""

from __future__ import annotations

from torch import nn
from torchrl.data import Bounded
from torchrl.objectives import TD3Loss, ValueEstimators

from usv_torchrl.algorithms.ddpg import DDPGAlgoConfig, OffPolicyActorCritic
from usv_torchrl.algorithms.loss import (
    build_adam,
    build_loss_forward,
    build_target_updater,
    optimizer_parameters,
    trainable_parameters,
)
from usv_torchrl.algorithms.replay import PRIORITY_KEY
from usv_torchrl.errors import ConfigError

__all__ = ["TD3Algorithm", "build_td3_loss"]


def build_td3_loss(actor, critic, action_spec, gamma: float, policy_noise: float,
                   noise_clip: float) -> TD3Loss:
    """``TD3Loss`` with twin critics, target actor and critics, and a TD(0) target."""
    if not 0.0 <= gamma <= 1.0:
        raise ConfigError(f"algo.gamma must be in [0, 1], got {gamma}")
    if policy_noise < 0 or noise_clip < 0:
        raise ConfigError(f"algo.td3.policy_noise and noise_clip must be >= 0, "
                         f"got {policy_noise}, {noise_clip}")
    loss = TD3Loss(
        actor, critic, action_spec=action_spec, num_qvalue_nets=2, policy_noise=float(policy_noise),
        noise_clip=float(noise_clip), loss_function="l2", delay_actor=True, delay_qvalue=True,
        use_prioritized_weights="auto",
    )
    loss.make_value_estimator(ValueEstimators.TD0, gamma=float(gamma))
    return loss


class TD3Algorithm(OffPolicyActorCritic):
    """TD3 (``algo.family: td3``) on any DDPG-family preset."""

    def __init__(self, config: DDPGAlgoConfig, envs, device="cpu") -> None:
        super().__init__(config, envs, device)
        spec = self.envs[0].action_spec
        td3 = config.td3
        action_spec = Bounded(spec.space.low[0], spec.space.high[0], shape=(2,))
        self.loss = build_td3_loss(self.actor, self.critic, action_spec, float(config.gamma),
                                   float(td3.policy_noise), float(td3.noise_clip))
        self.target_updater = build_target_updater(self.loss, tau=float(config.tau))
        actor_params = trainable_parameters(self.loss.actor_network_params)
        critic_params = trainable_parameters(self.loss.qvalue_network_params)
        wd, impl = float(config.weight_decay), config.optimizer_impl
        self.actor_opt = build_adam(actor_params, config.actor_lr, wd, impl)
        self.critic_opt = build_adam(critic_params, config.critic_lr, wd, impl)
        self.loss_forward = build_loss_forward(self.loss, config.compile)
        if config.imitation.enabled:
            raise ConfigError("algo.imitation.enabled (labels and the behaviour-cloning term) is DDPG's "
                              "(algo.family=ddpg); TD3 takes the demonstrations alone (algo.imitation.demo_frames): "
                              "with algo.family=td3 set algo.imitation.enabled=false, as algo=td3 does")
        self.policy_delay = int(td3.policy_delay)
        if self.policy_delay < 1:
            raise ConfigError(f"algo.td3.policy_delay must be >= 1, got {self.policy_delay}")

    def update(self, progress: float) -> dict[str, float]:
        """One critic step; every ``policy_delay``-th call also the target update and, after
        ``algo.actor_start_updates`` updates, an actor step (with ``algo.residual.penalty`` in its loss)."""
        batch = self.replay_sample(progress)
        out = self.loss_forward(batch)
        self.updates += 1
        actor_turn = self.updates % self.policy_delay == 0
        step_actor = actor_turn and self.updates > int(self.config.actor_start_updates)
        self.last_penalty = None
        loss_actor = out["loss_actor"]
        if self.residual_penalty > 0:
            loss_actor = self.residual_actor_loss(loss_actor, out["pred_value"], batch.get("observation"))
        self.actor_opt.zero_grad(set_to_none=True)
        self.critic_opt.zero_grad(set_to_none=True)
        # The actor loss reaches the critics only through a detached copy: the sum is two backward passes.
        (out["loss_qvalue"] + (loss_actor if step_actor else 0.0)).backward()
        max_norm = self.config.max_grad_norm
        if max_norm is not None:
            nn.utils.clip_grad_norm_(optimizer_parameters(self.critic_opt), float(max_norm))
            nn.utils.clip_grad_norm_(optimizer_parameters(self.actor_opt), float(max_norm))
        self.critic_opt.step()
        if step_actor:
            self.actor_opt.step()
        if actor_turn:
            self.target_updater.step()
        td_abs = batch.get(self.loss.tensor_keys.priority).detach().sqrt()
        batch.set(PRIORITY_KEY, td_abs)
        self.buffer.update_tensordict_priority(batch)
        return {
            "loss_actor": float(loss_actor.detach()),
            "loss_value": float(out["loss_qvalue"].detach()),
            "td_abs_error": float(td_abs.mean()),
            "q_value": float(out["pred_value"].mean()),
            **self.residual_metrics(batch),
        }
