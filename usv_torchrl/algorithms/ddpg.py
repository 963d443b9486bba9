"""The DDPG family: ``improved_ddpg`` (the paper's method), its paper variant and plain ``ddpg``.

What separates them is configuration only (reward, region restriction, replay alpha, number of
collectors, noise schedule); the learner is the same: TorchRL's ``DDPGLoss`` with target actor
and critic, TD(0), ``SoftUpdate(tau)``, a ``TensorDictPrioritizedReplayBuffer`` whose priority
is |TD error| and whose importance weights weight the loss.
"""

from __future__ import annotations

from typing import Any

from torchrl.data import Bounded

from usv_torchrl.agents import get_noise_module
from usv_torchrl.algorithms.base import Algorithm
from usv_torchrl.training.factories import (
    make_ddpg_agent, make_exploration, make_loss_module, make_optimizer, make_replay_buffer,
)
from usv_torchrl.training.loss import update_step
from usv_torchrl.training.replay import anneal_beta


def _residual_actor(algo, observation_dim: int, env_options: dict, device):
    """``algo.residual.enabled``: the potential field + learned correction, for this observation layout."""
    from usv_torchrl.agents.residual import make_residual_actor
    from usv_torchrl.envs.usv_env import OBSERVATION_FIELDS, OBSTACLE_FIELDS, USVEnvConfig

    env_cfg = USVEnvConfig(**{k: v for k, v in env_options.items() if k in USVEnvConfig.__dataclass_fields__})
    k = (observation_dim - len(OBSERVATION_FIELDS)) // len(OBSTACLE_FIELDS)
    return make_residual_actor(observation_dim, k, env_cfg.obs_scale, env_cfg.kinematics,
                               hidden=tuple(algo["actor_hidden"]), activation=algo["activation"],
                               scale=float(algo["residual"]["scale"]),
                               prior_gains=dict(algo["residual"].get("prior_gains") or {}), device=device)


def _residual_enabled(algo) -> bool:
    residual = algo.get("residual") if hasattr(algo, "get") else None
    return bool(residual and residual.get("enabled"))


class DDPGAlgorithm(Algorithm):
    def __init__(self, cfg, envs) -> None:
        super().__init__(cfg, envs)
        self.actor, self.critic = make_ddpg_agent(cfg, envs[0])
        if _residual_enabled(cfg.algo):
            self.actor = _residual_actor(cfg.algo, envs[0].observation_dim, envs[0].options(), cfg.device)
        self.policy = make_exploration(cfg, self.actor, envs[0])
        self.noise = get_noise_module(self.policy)
        self.buffer = make_replay_buffer(cfg)
        self.loss, self.target_updater = make_loss_module(cfg, self.actor, self.critic)
        self.actor_opt, self.critic_opt = make_optimizer(cfg, self.loss)
        self.imitation = None
        self.updates = 0  # gradient updates so far (the actor starts after algo.actor_start_updates)
        if cfg.algo.get("imitation") is not None and cfg.algo.imitation.enabled:
            from usv_torchrl.algorithms.imitation import EXPERT_KEY, Imitation

            if int(cfg.algo.warmup_frames) > 0:
                # Random warm-up actions bypass the policy, so those frames would carry no label.
                raise ValueError("algo.imitation.enabled needs algo.warmup_frames=0 (the demonstrations replace the warm-up)")
            self.imitation = Imitation(cfg.algo.imitation, envs, self.actor)
            self.buffer_keys = (*self.buffer_keys, EXPERT_KEY)

    def collector_policy(self, i: int):
        if self.imitation is None:
            return self.policy
        return self.imitation.collector_policy(i, self.policy)

    def pretrain(self) -> dict[str, float]:
        """With imitation: fill the buffer with demonstrations and learn from them first."""
        if self.imitation is None:
            return {}
        im = self.cfg.algo.imitation
        metrics: dict[str, float] = {}
        if int(im.demo_frames) > 0:
            demos = self.imitation.demonstrations(self.envs, int(im.demo_frames), self.buffer_keys)
            self.buffer.extend(demos)
            metrics["demo_frames"] = float(demos.shape[0])
        for _ in range(int(im.pretrain_updates) if self.ready() else 0):
            sample = self.buffer.sample()
            metrics.update(update_step(
                self.loss, self.actor_opt, self.critic_opt, self.target_updater, sample, self.buffer,
                self.cfg.algo.max_grad_norm,
                actor_loss_fn=lambda td, b: self.imitation.actor_loss(td, b, rl_weight=0.0),
            ))
            metrics["bc_error"] = self.imitation.last_bc
        return metrics

    def exploration_step(self, env_steps: int) -> None:
        self.noise.step(int(env_steps))

    def exploration_scale(self) -> float:
        return float(self.noise.sigma.reshape(-1)[0])

    def update(self, progress: float) -> dict[str, float]:
        per = self.cfg.algo.per
        anneal_beta(self.buffer, per.beta, per.beta_end, progress)
        sample = self.buffer.sample()
        actor_loss_fn = None if self.imitation is None else self.imitation.actor_loss
        if actor_loss_fn is None and _residual_enabled(self.cfg.algo) and float(self.cfg.algo.residual.penalty) > 0:
            actor_loss_fn = self._residual_actor_loss
        self.updates += 1
        metrics = update_step(self.loss, self.actor_opt, self.critic_opt, self.target_updater, sample,
                              self.buffer, self.cfg.algo.max_grad_norm, actor_loss_fn=actor_loss_fn,
                              step_actor=self.updates > int(self.cfg.algo.get("actor_start_updates", 0)))
        if self.imitation is not None:
            metrics["bc_error"] = self.imitation.last_bc
        return metrics

    def _residual_actor_loss(self, loss_td, batch):
        """``-Q / mean|Q| + penalty * mean |correction|^2`` (``algo.residual.penalty``)."""
        q_scale = loss_td["pred_value"].detach().abs().mean().clamp_min(1e-3)
        correction = self.actor.correction(batch.get("observation"))
        penalty = correction.pow(2).sum(-1).mean()
        self.last_penalty = float(penalty.detach())
        return loss_td["loss_actor"] / q_scale + float(self.cfg.algo.residual.penalty) * penalty

    def state_dict(self, with_buffer: bool = False) -> dict[str, Any]:
        return {
            "actor": self.actor.state_dict(),
            "loss": self.loss.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "noise": self.noise.state_dict(),
            "updates": self.updates,
            "buffer": self.buffer.state_dict() if with_buffer else None,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.loss.load_state_dict(state["loss"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        self.noise.load_state_dict(state["noise"])
        self.updates = int(state.get("updates", 0))
        if state.get("buffer") is not None:
            self.buffer.load_state_dict(state["buffer"])

    @classmethod
    def eval_actor_from_state(cls, state, device="cpu"):
        from usv_torchrl.agents import make_ddpg_agent as _make

        algo = state["config"]["algo"]
        if _residual_enabled(algo):
            actor = _residual_actor(algo, int(state["observation_dim"]), state["env_options"], device)
            actor.load_state_dict(state["algorithm"]["actor"] if "algorithm" in state else state["actor"])
            return actor
        actor, _ = _make(
            int(state["observation_dim"]), Bounded(-1.0, 1.0, shape=(2,)),
            actor_hidden=tuple(algo["actor_hidden"]), critic_hidden=tuple(algo["critic_hidden"]),
            activation=algo["activation"], device=device,
        )
        actor.load_state_dict(state["algorithm"]["actor"] if "algorithm" in state else state["actor"])
        return actor
