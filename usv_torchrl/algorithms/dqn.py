"""The DQN family: the baseline of the paper's Table 4, on a discretized action set.

The continuous action ``[steering, propulsion]`` in ``[-1, 1]^2`` is replaced by a fixed grid of
``steering_levels x throttle_levels`` points (steering in ``linspace(-1, 1, steering_levels)``,
propulsion in ``linspace(-1, 1, throttle_levels)``; index ``i * throttle_levels + j`` is steering
level ``i`` and propulsion level ``j``). The environment is untouched: the policies map the
discrete choice back to a continuous ``action`` themselves.

Modules (all TorchRL):

* ``qnet``: ``MLP(observation) -> action_value -> QValueModule``, which writes the greedy one-hot
  ``action_index``, ``action_value`` (Q of every grid point) and ``chosen_action_value``;
* ``policy`` (collectors): ``qnet -> EGreedyModule(action_index) -> IndexToAction`` (epsilon
  annealed linearly over ``algo.dqn.eps_decay_steps`` vectorized env steps);
* ``actor`` (greedy evaluation): ``qnet -> IndexToAction``;
* learner: ``DQNLoss(qnet, delay_value=True, double_dqn=algo.dqn.double_dqn)`` reading the
  one-hot ``action_index``, TD(0) with ``algo.gamma``, ``SoftUpdate(tau=algo.tau)`` of the target
  network after every gradient step (the same target-update rule as the DDPG family, so the
  comparison differs in the learner only), Adam with ``algo.dqn.lr``.

Replay is the prioritized buffer of ``algorithms/replay.py`` (the preset sets ``algo.per.alpha = 0``:
uniform). With ``alpha > 0`` the priority written back is |TD error|: DQNLoss writes the *squared*
error ``(pred - target)^2`` into its ``td_error`` key (torchrl 0.15 ``objectives/dqn.py``), so it
is square-rooted into the buffer's ``td_abs_error`` key, as the DDPG family does.

Warm-up frames: TorchRL's ``Collector`` acts with ``env.rand_action`` during
``init_random_frames``, which writes a continuous ``action`` only and bypasses the policy.
``store`` therefore derives ``action_index`` from the stored continuous ``action`` (the nearest
grid point, exact for the policy's own actions) and snaps ``action`` to that grid point. For the
warm-up transitions this labels a uniformly random continuous action with its nearest grid point
(an approximation confined to the warm-up data).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.data import OneHot
from torchrl.modules import MLP, EGreedyModule, QValueModule
from torchrl.objectives import DQNLoss, SoftUpdate, ValueEstimators

from usv_torchrl.agents.networks import get_activation
from usv_torchrl.algorithms.base import AlgoConfig, Algorithm
from usv_torchrl.algorithms.loss import optimizer_parameters
from usv_torchrl.algorithms.replay import PRIORITY_KEY, build_replay_buffer
from usv_torchrl.errors import ConfigError

__all__ = ["ACTION_INDEX", "DQNAlgoConfig", "DQNAlgorithm", "DQNConfig", "IndexToAction", "action_grid",
           "build_dqn_actor"]

ACTION_INDEX = "action_index"  # one-hot over the grid, what DQNLoss reads


@dataclass
class DQNConfig:
    """``algo.dqn``: the continuous action discretized to a steering x throttle grid, epsilon-greedy."""

    steering_levels: int = 5  # evenly spaced in [-1, 1]
    throttle_levels: int = 3  # evenly spaced in [-1, 1]
    eps_init: float = 1.0
    eps_end: float = 0.05
    eps_decay_steps: int = 3000  # vectorized env steps (annealed linearly)
    double_dqn: bool = True
    lr: float = 1e-3


@dataclass
class DQNAlgoConfig(AlgoConfig):
    """The ``algo`` node of the DQN family, stored as ``dqn_config``. The Q network's widths are
    ``critic_hidden``; there is no actor network and no action noise."""

    name: str = "dqn"
    label: str = "DQN"
    family: str = "dqn"
    dqn: DQNConfig = field(default_factory=DQNConfig)


def action_grid(steering_levels: int, throttle_levels: int) -> torch.Tensor:
    """``[steering_levels * throttle_levels, 2]`` table of continuous actions, steering-major."""
    if int(steering_levels) < 1 or int(throttle_levels) < 1:
        raise ConfigError(f"algo.dqn steering_levels and throttle_levels must be >= 1, got "
                         f"{steering_levels}, {throttle_levels}")

    def levels(n: int) -> torch.Tensor:
        return torch.zeros(1) if n == 1 else torch.linspace(-1.0, 1.0, n)

    s, t = torch.meshgrid(levels(int(steering_levels)), levels(int(throttle_levels)), indexing="ij")
    return torch.stack([s.reshape(-1), t.reshape(-1)], dim=-1)


class IndexToAction(nn.Module):
    """One-hot grid choice -> the continuous action of that grid point (``table[argmax]``)."""

    def __init__(self, table: torch.Tensor) -> None:
        super().__init__()
        self.register_buffer("table", table.clone())

    def forward(self, index: torch.Tensor) -> torch.Tensor:
        return self.table[index.argmax(-1)]

    def nearest(self, action: torch.Tensor) -> torch.Tensor:
        """Continuous actions ``[..., 2]`` -> one-hot of the nearest grid point."""
        d = (action.unsqueeze(-2) - self.table).pow(2).sum(-1)
        return torch.nn.functional.one_hot(d.argmin(-1), self.table.shape[0]).to(torch.long)


def build_dqn_actor(observation_dim: int, config: DQNAlgoConfig, device: str | torch.device = "cpu"):
    """``(qnet, to_action, actor)``: the Q network over the grid of ``config.dqn``, the grid lookup
    and the greedy actor (both share the Q network)."""
    table = action_grid(config.dqn.steering_levels, config.dqn.throttle_levels)
    n = table.shape[0]
    hidden = [int(h) for h in config.critic_hidden]
    mlp = MLP(in_features=int(observation_dim), out_features=n, num_cells=hidden,
              activation_class=get_activation(config.activation))
    spec = OneHot(n, dtype=torch.long, device=device)
    # QValueModule directly: QValueActor(spec=..., action_key="action_index") raises in torchrl 0.15
    # (its spec processing looks for an "action" leaf), and the one-hot spec lives in the loss and
    # the EGreedyModule anyway.
    qnet = TensorDictSequential(
        TensorDictModule(mlp, in_keys=["observation"], out_keys=["action_value"]),
        QValueModule(action_space="one_hot", out_keys=[ACTION_INDEX, "action_value", "chosen_action_value"]),
    ).to(device)
    qnet.action_spec = spec
    to_action = TensorDictModule(IndexToAction(table), in_keys=[ACTION_INDEX], out_keys=["action"]).to(device)
    actor = TensorDictSequential(qnet, to_action)
    return qnet, to_action, actor


class DQNAlgorithm(Algorithm):
    """DQN (``algo.family: dqn``) on the action grid; explores epsilon-greedily."""

    config_class = DQNAlgoConfig
    config: DQNAlgoConfig
    buffer_keys = (*Algorithm.buffer_keys, ACTION_INDEX)

    def __init__(self, config: DQNAlgoConfig, envs, device="cpu") -> None:
        super().__init__(config, envs, device)
        dqn = config.dqn
        self.qnet, self.to_action, self.actor = build_dqn_actor(self.envs[0].observation_dim, config, device)
        self.spec = self.qnet.action_spec
        self.egreedy = EGreedyModule(
            self.spec, eps_init=float(dqn.eps_init), eps_end=float(dqn.eps_end),
            annealing_num_steps=max(int(dqn.eps_decay_steps), 1), action_key=ACTION_INDEX,
            device=device,
        )
        self.policy = TensorDictSequential(self.qnet, self.egreedy, self.to_action)
        p = config.per
        self.buffer = build_replay_buffer(size=int(config.buffer_size), batch_size=int(config.batch_size),
                                          alpha=float(p.alpha), beta=float(p.beta), eps=float(p.eps),
                                          device=device)
        self.loss = DQNLoss(self.qnet, action_space=self.spec, delay_value=True,
                            double_dqn=bool(dqn.double_dqn))
        self.loss.set_keys(action=ACTION_INDEX)
        self.loss.make_value_estimator(ValueEstimators.TD0, gamma=float(config.gamma))
        self.target_updater = SoftUpdate(self.loss, tau=float(config.tau))
        self.optimizer = torch.optim.Adam(self.loss.parameters(), lr=float(dqn.lr))  # online Q only

    # -- data
    def store(self, batches) -> None:
        for batch in batches:
            flat = batch.select(*Algorithm.buffer_keys).reshape(-1)
            index = self.to_action.module.nearest(flat.get("action"))
            flat.set(ACTION_INDEX, index)
            flat.set("action", self.to_action.module(index))
            self.buffer.extend(flat)

    def collector_policy(self, i: int):
        return self.policy

    # -- exploration
    def exploration_step(self, env_steps: int) -> None:
        self.egreedy.step(int(env_steps))

    def exploration_scale(self) -> float:
        return float(self.egreedy.eps)

    # -- learning
    def update(self, progress: float) -> dict[str, float]:
        return self.update_on(self.replay_sample(progress))

    def update_on(self, sample: TensorDictBase) -> dict[str, float]:
        """One gradient step on ``sample`` (a buffer sample, or any batch with the buffer's keys)."""
        loss = self.loss(sample)["loss"]
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        metrics: dict[str, float] = {}
        max_norm = self.config.max_grad_norm
        if max_norm is not None:
            params = optimizer_parameters(self.optimizer)
            metrics["grad_norm_critic"] = float(nn.utils.clip_grad_norm_(params, float(max_norm)))
        self.optimizer.step()
        self.target_updater.step()
        # DQNLoss wrote (pred - target)^2 (before this step); the priority is |delta|.
        td_abs = sample.get(self.loss.tensor_keys.priority).detach().sqrt()
        sample.set(PRIORITY_KEY, td_abs)
        if "index" in sample.keys():  # a buffer sample (alpha = 0: every priority is 1, harmless)
            self.buffer.update_tensordict_priority(sample)
        metrics.update(loss_value=float(loss.detach()), td_abs_error=float(td_abs.mean()))
        return metrics

    # -- checkpoints
    def state_dict(self, with_buffer: bool = False) -> dict[str, Any]:
        return {
            "actor": self.actor.state_dict(),
            "loss": self.loss.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "egreedy": self.egreedy.state_dict(),
            "buffer": self.buffer.state_dict() if with_buffer else None,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.actor.load_state_dict(state["actor"])
        self.loss.load_state_dict(state["loss"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.egreedy.load_state_dict(state["egreedy"])
        if state.get("buffer") is not None:
            self.buffer.load_state_dict(state["buffer"])

    @classmethod
    def eval_actor_from_state(cls, state, device="cpu"):
        config = cls.config_class.from_dict(state["config"]["algo"])
        _, _, actor = build_dqn_actor(int(state["observation_dim"]), config, device)
        actor.load_state_dict(state["algorithm"]["actor"])
        return actor
