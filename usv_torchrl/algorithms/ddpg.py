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


class DDPGAlgorithm(Algorithm):
    def __init__(self, cfg, envs) -> None:
        super().__init__(cfg, envs)
        self.actor, self.critic = make_ddpg_agent(cfg, envs[0])
        self.policy = make_exploration(cfg, self.actor, envs[0])
        self.noise = get_noise_module(self.policy)
        self.buffer = make_replay_buffer(cfg)
        self.loss, self.target_updater = make_loss_module(cfg, self.actor, self.critic)
        self.actor_opt, self.critic_opt = make_optimizer(cfg, self.loss)

    def exploration_step(self, env_steps: int) -> None:
        self.noise.step(int(env_steps))

    def exploration_scale(self) -> float:
        return float(self.noise.sigma.reshape(-1)[0])

    def update(self, progress: float) -> dict[str, float]:
        per = self.cfg.algo.per
        anneal_beta(self.buffer, per.beta, per.beta_end, progress)
        sample = self.buffer.sample()
        return update_step(self.loss, self.actor_opt, self.critic_opt, self.target_updater, sample,
                           self.buffer, self.cfg.algo.max_grad_norm)

    def state_dict(self, with_buffer: bool = False) -> dict[str, Any]:
        return {
            "actor": self.actor.state_dict(),
            "loss": self.loss.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "noise": self.noise.state_dict(),
            "buffer": self.buffer.state_dict() if with_buffer else None,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.loss.load_state_dict(state["loss"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        self.noise.load_state_dict(state["noise"])
        if state.get("buffer") is not None:
            self.buffer.load_state_dict(state["buffer"])

    @classmethod
    def eval_actor_from_state(cls, state, device="cpu"):
        from usv_torchrl.agents import make_ddpg_agent as _make

        algo = state["config"]["algo"]
        actor, _ = _make(
            int(state["observation_dim"]), Bounded(-1.0, 1.0, shape=(2,)),
            actor_hidden=tuple(algo["actor_hidden"]), critic_hidden=tuple(algo["critic_hidden"]),
            activation=algo["activation"], device=device,
        )
        actor.load_state_dict(state["algorithm"]["actor"] if "algorithm" in state else state["actor"])
        return actor
