"""CPER-MADDPG (reconstructed): the Liu et al. baseline of Hua et al. (2024), rebuilt from its description.

The original code and its hyperparameters are not available; this is a documented reconstruction
(see ``docs/cper_maddpg.md``). In short:

* two agents: the *forward* boat (collector 0, start -> goal) and the *backward* boat
  (collector 1, goal -> start), each with its own actor ``mu_i(o_i)`` (the DDPG actor of
  :func:`usv_torchrl.agents.build_ddpg_agent`);
* centralized critics (MADDPG, Lowe et al. 2017): ``Q_i(o_f, o_b, a_f, a_b)`` for each agent;
* a joint transition pairs boat ``k`` of the forward batch with boat ``k`` of the backward batch
  at the same time step (both collectors step in lockstep with the same ``N`` and ``T``);
* critic target of agent i:
  ``y_i = r_i + gamma (1 - terminated_i) Q'_i(o'_f, o'_b, mu'_f(o'_f), mu'_b(o'_b))``
  (each agent bootstraps with its OWN terminated flag; truncation bootstraps);
* actor loss of agent i: ``-Q_i(o, a_i = mu_i(o_i), a_-i from the buffer)`` (critic detached);
* combined prioritized replay: priority
  ``p = td_weight * |delta| + reward_weight * |r| + recency_weight * recency``, where
  ``|delta|`` and ``|r|`` are the means of the two agents' values and
  ``recency = 1 - (newest_id - id) / max(len(buffer) - 1, 1)`` (newest = 1, oldest = 0), on a
  ``TensorDictPrioritizedReplayBuffer`` (so ``P(i) ~ (p_i + eps)^alpha``); each batch is
  ``round(recent_fraction * B)`` newest transitions (importance weight 1) plus prioritized
  samples (importance weights ``(P(i)/min P)^-beta`` that weight the critic loss).

``DDPGLoss`` is not used: its value estimator runs ONE actor on the next state and its actor
loss replaces the critic's action input by that one actor's output, while MADDPG needs the other
agent's *target* action in the target and the other agent's *buffer* action in the actor loss.
The small loss is :class:`MADDPGLoss`, a TorchRL ``LossModule`` whose online/target parameters
come from ``convert_to_functional``, so TorchRL's ``SoftUpdate`` drives the target networks.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule, TensorDictModuleBase
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import MLP, ValueOperator
from torchrl.objectives import LossModule, SoftUpdate

from usv_torchrl.agents import build_ddpg_agent
from usv_torchrl.agents.networks import get_activation
from usv_torchrl.algorithms.base import ActionNoiseMixin, ActorCriticAlgoConfig, Algorithm
from usv_torchrl.algorithms.loss import optimizer_parameters, trainable_parameters
from usv_torchrl.algorithms.replay import PRIORITY_KEY, build_replay_buffer
from usv_torchrl.errors import ConfigError

__all__ = [
    "AGENTS", "CPERAlgoConfig", "CPERConfig", "CPERMADDPGAlgorithm", "DirectionalActor", "MADDPGLoss",
    "build_agent_actor", "build_central_critic", "cper_priority", "joint_transitions", "recency",
]

#: Agent names (the nested key of each agent's entries in a joint transition) by direction 0 / 1.
AGENTS = ("forward", "backward")
#: The keys of one agent in a joint transition (under ``agent`` and ``("next", agent)``).
_NOW_KEYS = ("observation", "action")
_NEXT_KEYS = ("observation", "reward", "done", "terminated")


# ----------------------------------------------------------------------------------------- schema
@dataclass
class CPERConfig:
    """``algo.cper``: the combined prioritized replay of the reconstructed CPER-MADDPG."""

    td_weight: float = 1.0  # weight of |TD error| (mean of the two critics') in the priority
    reward_weight: float = 0.5  # weight of |reward| (mean of the two boats') in the priority
    recency_weight: float = 0.5  # weight of recency (1: newest transition, 0: oldest in the buffer)
    recent_fraction: float = 0.25  # share of each batch that is the newest transitions


@dataclass
class CPERAlgoConfig(ActorCriticAlgoConfig):
    """The ``algo`` node of CPER-MADDPG, stored as ``cper_maddpg_config``. Networks, optimizers,
    replay alpha/beta and noise default to improved DDPG's (the shared schema defaults), so the
    comparison with it is fair."""

    name: str = "cper_maddpg"
    label: str = "CPER-MADDPG (reconstructed)"
    family: str = "cper_maddpg"
    collectors: int = 2  # the forward and the backward boat: the method needs both
    cper: CPERConfig = field(default_factory=CPERConfig)


# ------------------------------------------------------------------------------------------ actor
class DirectionalActor(TensorDictModuleBase):
    """One policy for both boats: rows with ``direction == 0`` get ``forward_actor``'s action, rows
    with ``direction == 1`` get ``backward_actor``'s (reads ``observation``, ``direction``; writes
    ``action``). Both actors run on every row and ``torch.where`` picks; the cost is two small MLPs.
    """

    def __init__(self, forward_actor: TensorDictModuleBase, backward_actor: TensorDictModuleBase) -> None:
        super().__init__()
        self.forward_actor = forward_actor
        self.backward_actor = backward_actor
        self.in_keys = ["observation", "direction"]
        self.out_keys = ["action"]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if "direction" not in tensordict.keys():
            raise KeyError("DirectionalActor needs the 'direction' entry (0: forward boat, 1: backward boat)")
        obs = tensordict.get("observation")
        direction = tensordict.get("direction")
        a_f = self.forward_actor(TensorDict({"observation": obs}, batch_size=obs.shape[:-1])).get("action")
        a_b = self.backward_actor(TensorDict({"observation": obs}, batch_size=obs.shape[:-1])).get("action")
        if direction.shape != a_f.shape[:-1] + (1,):
            direction = direction.reshape(*a_f.shape[:-1], 1)
        tensordict.set("action", torch.where(direction == 0, a_f, a_b))
        return tensordict


def build_central_critic(agent: str, observation_dim: int, action_dim: int, hidden, activation: str,
                         device="cpu") -> ValueOperator:
    """``Q_agent(o_f, o_b, a_f, a_b)``: reads both agents' observations and actions, writes
    ``(agent, "state_action_value")``."""
    mlp = MLP(
        in_features=2 * (int(observation_dim) + int(action_dim)), out_features=1,
        num_cells=[int(h) for h in hidden], activation_class=get_activation(activation),
    )
    in_keys = [(a, "observation") for a in AGENTS] + [(a, "action") for a in AGENTS]
    return ValueOperator(mlp, in_keys=in_keys, out_keys=[(agent, "state_action_value")]).to(device)


def build_agent_actor(observation_dim: int, config: ActorCriticAlgoConfig, device) -> TensorDictModuleBase:
    """One agent's actor: the DDPG actor of ``config``'s widths (the DDPG critic built beside it is
    dropped, which keeps the draw order of the initial weights of every earlier run)."""
    actor, _ = build_ddpg_agent(
        int(observation_dim), Bounded(-1.0, 1.0, shape=(2,)), actor_hidden=tuple(config.actor_hidden),
        critic_hidden=tuple(config.critic_hidden), activation=config.activation, device=device,
    )
    return actor


# ----------------------------------------------------------------------------------------- replay
def joint_transitions(forward: TensorDictBase, backward: TensorDictBase) -> TensorDict:
    """Pair boat ``k`` at step ``t`` of the forward ``[N, T]`` batch with the same ``(k, t)`` of the
    backward batch: ``{agent: {observation, action}, next: {agent: {observation, reward, done,
    terminated}}}`` for both agents, flattened to ``[N * T]`` (row-major: ``k * T + t``)."""
    if forward.batch_size != backward.batch_size:
        raise ValueError(
            f"the forward and backward collector batches must have the same [N, T] shape to pair "
            f"boats, got {tuple(forward.batch_size)} and {tuple(backward.batch_size)}"
        )
    data = {}
    nxt = {}
    for agent, batch in zip(AGENTS, (forward, backward)):
        data[agent] = {k: batch.get(k) for k in _NOW_KEYS}
        nxt[agent] = {k: batch.get(("next", k)) for k in _NEXT_KEYS}
    data["next"] = nxt
    out = TensorDict(data, batch_size=forward.batch_size, device=forward.device)
    return out.reshape(-1)


def recency(step_id: torch.Tensor, newest_id: int, size: int) -> torch.Tensor:
    """``1 - (newest_id - step_id) / max(size - 1, 1)`` clamped to [0, 1]: 1 for the newest joint
    transition, 0 for the oldest one still in a buffer of ``size`` transitions."""
    age = (int(newest_id) - step_id).to(torch.float32)
    return (1.0 - age / max(int(size) - 1, 1)).clamp(0.0, 1.0)


def cper_priority(td_abs: torch.Tensor, reward_abs: torch.Tensor, rec: torch.Tensor,
                  td_weight: float, reward_weight: float, recency_weight: float) -> torch.Tensor:
    """The combined priority ``td_weight * |delta| + reward_weight * |r| + recency_weight * recency``."""
    return float(td_weight) * td_abs + float(reward_weight) * reward_abs + float(recency_weight) * rec


# ------------------------------------------------------------------------------------------- loss
class MADDPGLoss(LossModule):
    """Two-agent MADDPG loss on joint transitions (see the module docstring for the formulas).

    ``forward(batch)`` returns ``loss_actor`` (sum of both agents' actor losses), ``loss_value``
    (sum of both critics' importance-weighted losses) and per-agent terms; it writes the per-sample
    ``|delta_i|`` under ``(agent, "td_abs_error")`` into ``batch``.
    """

    actor_forward: TensorDictModule
    actor_backward: TensorDictModule
    critic_forward: TensorDictModule
    critic_backward: TensorDictModule
    actor_forward_params: TensorDictParams
    actor_backward_params: TensorDictParams
    critic_forward_params: TensorDictParams
    critic_backward_params: TensorDictParams
    target_actor_forward_params: TensorDictParams
    target_actor_backward_params: TensorDictParams
    target_critic_forward_params: TensorDictParams
    target_critic_backward_params: TensorDictParams

    def __init__(self, actors: dict, critics: dict, gamma: float) -> None:
        super().__init__()
        if not 0.0 <= gamma <= 1.0:
            raise ConfigError(f"algo.gamma must be in [0, 1], got {gamma}")
        for agent in AGENTS:
            self.convert_to_functional(actors[agent], f"actor_{agent}", create_target_params=True)
            self.convert_to_functional(critics[agent], f"critic_{agent}", create_target_params=True)
        self.gamma = float(gamma)

    def _actor(self, agent: str, obs: torch.Tensor, target: bool) -> torch.Tensor:
        net = getattr(self, f"actor_{agent}")
        params = getattr(self, f"{'target_' if target else ''}actor_{agent}_params")
        with params.to_module(net):
            return net(TensorDict({"observation": obs}, batch_size=obs.shape[:-1])).get("action")

    def _q(self, agent: str, td: TensorDictBase, params) -> torch.Tensor:
        net = getattr(self, f"critic_{agent}")
        with params.to_module(net):
            return net(td.select(*net.in_keys).copy()).get((agent, "state_action_value"))

    def forward(self, batch: TensorDictBase) -> TensorDict:
        weight = batch.get("priority_weight", None)
        if weight is not None:
            weight = weight.reshape(-1, 1).to(torch.float32)
        nxt = batch.get("next")
        with torch.no_grad():
            next_joint = TensorDict({}, batch_size=batch.batch_size, device=batch.device)
            for agent in AGENTS:
                obs = nxt.get((agent, "observation"))
                next_joint.set((agent, "observation"), obs)
                next_joint.set((agent, "action"), self._actor(agent, obs, target=True))
        out = {}
        loss_actor = loss_value = 0.0
        for agent in AGENTS:
            # critic: importance-weighted squared TD error, own reward and own terminated flag
            with torch.no_grad():
                q_next = self._q(agent, next_joint, getattr(self, f"target_critic_{agent}_params"))
                not_term = 1.0 - nxt.get((agent, "terminated")).to(torch.float32)
                y = nxt.get((agent, "reward")) + self.gamma * not_term * q_next
            q = self._q(agent, batch, getattr(self, f"critic_{agent}_params"))
            err2 = (q - y).pow(2)
            if weight is not None:
                lv = (weight * err2).sum() / weight.sum().clamp_min(1e-12)
            else:
                lv = err2.mean()
            batch.set((agent, PRIORITY_KEY), err2.detach().sqrt())
            # actor: own action from the online actor, the other agent's action from the buffer
            joint = batch.select(*[(a, k) for a in AGENTS for k in _NOW_KEYS]).copy()
            joint.set((agent, "action"), self._actor(agent, batch.get((agent, "observation")), target=False))
            la = -self._q(agent, joint, getattr(self, f"critic_{agent}_params").detach()).mean()
            out[f"loss_actor_{agent}"] = la
            out[f"loss_value_{agent}"] = lv
            out[f"q_value_{agent}"] = q.detach().mean()
            loss_actor = loss_actor + la
            loss_value = loss_value + lv
        out["loss_actor"] = loss_actor
        out["loss_value"] = loss_value
        return TensorDict(out, batch_size=[])


# -------------------------------------------------------------------------------------- algorithm
class CPERMADDPGAlgorithm(ActionNoiseMixin, Algorithm):
    """``algo.family: cper_maddpg``; needs ``algo.collectors: 2`` (forward and backward boats)."""

    config_class = CPERAlgoConfig
    config: CPERAlgoConfig

    def __init__(self, config: CPERAlgoConfig, envs, device="cpu") -> None:
        super().__init__(config, envs, device)
        if int(config.collectors) != 2 or len(self.envs) != 2:
            raise ConfigError(
                f"algo.family=cper_maddpg is a two-agent method (forward and backward boat): it needs "
                f"algo.collectors: 2, got algo.collectors={config.collectors} ({len(self.envs)} envs)"
            )
        env = self.envs[0]
        obs_dim = int(env.observation_dim)
        action_dim = int(env.action_spec.shape[-1])
        self.actors = {a: build_agent_actor(obs_dim, config, device) for a in AGENTS}
        self.critics = {
            a: build_central_critic(a, obs_dim, action_dim, config.critic_hidden, config.activation, device)
            for a in AGENTS
        }
        self.actor = DirectionalActor(self.actors["forward"], self.actors["backward"])
        # One noise module on top of the direction-aware actor: independent N(0, sigma_t^2) per row,
        # one schedule (t counts vectorized steps of the lockstep collectors).
        if float(config.noise.arrived_scale) != 1.0:
            raise ConfigError("algo.noise.arrived_scale gates each direction's own noise; CPER-MADDPG "
                              "has one noise module over both agents: leave it at 1")
        self.add_noise(self.actor, env.action_spec, config.noise)
        p = config.per
        # No default batch size: each update draws batch_size - n_recent prioritized samples (``sample``).
        self.buffer = build_replay_buffer(size=int(config.buffer_size), batch_size=None, alpha=float(p.alpha),
                                          beta=float(p.beta), eps=float(p.eps), device=device)
        self.loss = MADDPGLoss(self.actors, self.critics, gamma=float(config.gamma))
        if not 0.0 < float(config.tau) <= 1.0:
            raise ConfigError(f"algo.tau must be in (0, 1], got {config.tau}")
        self.target_updater = SoftUpdate(self.loss, tau=float(config.tau))
        actor_params = [p for a in AGENTS
                        for p in trainable_parameters(getattr(self.loss, f"actor_{a}_params"))]
        critic_params = [p for a in AGENTS
                         for p in trainable_parameters(getattr(self.loss, f"critic_{a}_params"))]
        wd = float(config.weight_decay)
        self.actor_opt = torch.optim.Adam(actor_params, lr=float(config.actor_lr), weight_decay=wd)
        self.critic_opt = torch.optim.Adam(critic_params, lr=float(config.critic_lr), weight_decay=wd)
        c = config.cper
        if not 0.0 <= float(c.recent_fraction) < 1.0:
            raise ConfigError(f"algo.cper.recent_fraction must be in [0, 1), got {c.recent_fraction}")
        if min(float(c.td_weight), float(c.reward_weight), float(c.recency_weight)) < 0:
            raise ConfigError("algo.cper.td_weight, reward_weight and recency_weight must be >= 0")
        self.n_recent = int(round(float(c.recent_fraction) * int(config.batch_size)))
        self._inserted = 0  # joint transitions stored so far (the next step_id)
        # storage indices of the newest n_recent, oldest first
        self._newest = torch.zeros(0, dtype=torch.long)
        self._max_td = 1.0  # running max of |delta|: the TD part of a new transition's priority

    # -- data
    def _weights(self):
        c = self.config.cper
        return float(c.td_weight), float(c.reward_weight), float(c.recency_weight)

    def _priority(self, td_abs: torch.Tensor, batch: TensorDictBase) -> torch.Tensor:
        reward_abs = torch.stack([batch.get(("next", a, "reward")).abs().reshape(-1) for a in AGENTS]).mean(0)
        rec = recency(batch.get("step_id").reshape(-1), self._inserted - 1, len(self.buffer))
        return cper_priority(td_abs.reshape(-1), reward_abs, rec, *self._weights())

    def store(self, batches) -> None:
        if len(batches) != 2:
            raise ValueError(
                f"cper_maddpg pairs the forward and backward collectors' batches: it needs "
                f"algo.collectors: 2, got {len(batches)} batch(es)"
            )
        joint = joint_transitions(batches[0], batches[1])
        m = joint.shape[0]
        step_id = torch.arange(self._inserted, self._inserted + m, dtype=torch.long, device=joint.device)
        joint.set("step_id", step_id)
        index = torch.as_tensor(self.buffer.extend(joint)).reshape(-1).cpu()
        self._inserted += m
        # New transitions: TD part = the largest |delta| seen so far (so each is likely replayed),
        # reward and recency parts exact.
        td_abs = torch.full((m,), self._max_td, device=joint.device)
        self.buffer.update_priority(index, self._priority(td_abs, joint))
        if self.n_recent > 0:
            self._newest = torch.cat([self._newest, index])[-self.n_recent:]

    def sample(self) -> TensorDictBase:
        """``batch_size - n_recent`` prioritized samples followed by the ``n_recent`` newest transitions."""
        n_prior = int(self.config.batch_size) - int(self._newest.numel())
        prioritized = self.buffer.sample(n_prior)
        if self._newest.numel() == 0:
            return prioritized
        recent = self.buffer.storage.get(self._newest).clone()
        recent.set("index", self._newest.to(prioritized.get("index").dtype).to(recent.device))
        weight_dtype = prioritized.get("priority_weight").dtype
        recent.set("priority_weight", torch.ones(recent.shape[0], dtype=weight_dtype, device=recent.device))
        return torch.cat([prioritized.select(*recent.keys(True, True)), recent], 0)

    def collector_policy(self, i: int):
        return self.policy

    # -- learning
    def update(self, progress: float) -> dict[str, float]:
        batch = self.replay_sample(progress)
        losses = self.loss(batch)
        self.actor_opt.zero_grad(set_to_none=True)
        self.critic_opt.zero_grad(set_to_none=True)
        (losses["loss_actor"] + losses["loss_value"]).backward()
        metrics: dict[str, float] = {}
        max_norm = self.config.max_grad_norm
        if max_norm is not None:
            for name, opt in (("grad_norm_actor", self.actor_opt), ("grad_norm_critic", self.critic_opt)):
                metrics[name] = float(nn.utils.clip_grad_norm_(optimizer_parameters(opt), float(max_norm)))
        self.actor_opt.step()
        self.critic_opt.step()
        self.target_updater.step()

        td_abs = torch.stack([batch.get((a, PRIORITY_KEY)).reshape(-1) for a in AGENTS]).mean(0)
        self._max_td = max(self._max_td, float(td_abs.max()))
        self.buffer.update_priority(batch.get("index"), self._priority(td_abs, batch))
        metrics.update({k: float(v.detach()) for k, v in losses.items()})
        metrics["td_abs_error"] = float(td_abs.mean())
        return metrics

    # -- checkpoints
    def state_dict(self, with_buffer: bool = False) -> dict[str, Any]:
        return {
            "actor_forward": self.actors["forward"].state_dict(),
            "actor_backward": self.actors["backward"].state_dict(),
            "loss": self.loss.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "noise": self.noise.state_dict(),
            "cper": {"inserted": self._inserted, "newest": self._newest.clone(), "max_td": self._max_td},
            "buffer": self.buffer.state_dict() if with_buffer else None,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.loss.load_state_dict(state["loss"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        self.noise.load_state_dict(state["noise"])
        c = state.get("cper") or {}
        self._inserted = int(c.get("inserted", 0))
        self._newest = torch.as_tensor(c.get("newest", torch.zeros(0)), dtype=torch.long)
        self._max_td = float(c.get("max_td", 1.0))
        if state.get("buffer") is not None:
            self.buffer.load_state_dict(state["buffer"])
        else:  # the buffer was not saved: no "newest" transitions to replay until new ones arrive
            self._newest = torch.zeros(0, dtype=torch.long)

    @classmethod
    def eval_actor_from_state(cls, state, device="cpu"):
        config = cls.config_class.from_dict(state["config"]["algo"])
        sd = state["algorithm"] if "algorithm" in state else state
        actors = []
        for agent in AGENTS:
            actor = build_agent_actor(int(state["observation_dim"]), config, device)
            actor.load_state_dict(sd[f"actor_{agent}"])
            actors.append(actor)
        return DirectionalActor(*actors)

    @classmethod
    def algorithm_state_from_actor(cls, actor_state: dict[str, Any]) -> dict[str, Any]:
        """An exported ``DirectionalActor``'s weights split into the two agents' actors
        (``actor_forward``, ``actor_backward``: the layout of a training checkpoint)."""
        if "actor_forward" in actor_state:  # already in that layout
            return dict(actor_state)
        return {
            f"actor_{agent}": {k[len(f"{agent}_actor."):]: v for k, v in actor_state.items()
                               if k.startswith(f"{agent}_actor.")}
            for agent in AGENTS
        }
