"""What the training loop needs from an algorithm, whatever its family.

The loop collects batches with ``collector_policy(i)``, hands them to ``store``, calls ``update``
the configured number of times, evaluates ``evaluated_actor`` greedily and checkpoints ``state_dict()``;
``evaluate.py`` rebuilds the actor of a checkpoint with ``eval_actor_from_state``. A family (DDPG
and TD3, DQN, CPER-MADDPG) is one subclass of :class:`Algorithm` with its config schema, a subclass
of :class:`AlgoConfig`, in the same module. This module holds what the families share: the contract,
the ``algo`` schema's base (and the rule its presets follow), and the action-noise exploration.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar, Optional, Sequence

import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.data import TensorDictPrioritizedReplayBuffer

from usv_torchrl.agents.exploration import build_exploration_policy, get_noise_module
from usv_torchrl.algorithms.replay import anneal_beta
from usv_torchrl.envs.usv_env import USVEnv
from usv_torchrl.errors import ConfigError

__all__ = ["ActionNoiseMixin", "ActorCriticAlgoConfig", "AlgoConfig", "Algorithm", "NoiseConfig", "PERConfig"]


# ----------------------------------------------------------------------------------------- schema
@dataclass
class NoiseConfig:
    """Exploration noise (paper Eq. 12): variance ``max(scale^2 d / (d + t), floor^2)`` at step t."""

    schedule: str = "inverse_step"  # inverse_step | constant | ou
    scale: float = 0.5
    floor: float = 0.1
    decay_steps: float = 2000.0  # t counts vectorized env steps (one per boat-batch step)
    ou_theta: float = 0.15
    ou_sigma: float = 0.2
    # A factor on a search direction's sigma while its greedy boat arrived alone at the latest
    # periodic evaluation (1: off; Gaussian schedules; a generated-map run: while its held-out suite
    # is solved): explore less where the policy already drives, as the schedule says where it lost it.
    arrived_scale: float = 1.0


@dataclass
class PERConfig:
    """Prioritized replay (paper Eq. 10-11). ``alpha = 0`` is uniform replay."""

    alpha: float = 0.6
    beta: float = 0.4
    beta_end: float = 1.0  # beta is annealed linearly to this over the run
    eps: float = 1e-6


@dataclass
class AlgoConfig:
    """The ``algo`` node: what every learner family reads (``usv_torchrl/algorithms/``).

    Each family extends it next to its learner: ``DDPGAlgoConfig`` (``algorithms/ddpg.py``, the
    learners ``ddpg`` and ``td3``), ``DQNAlgoConfig`` (``dqn.py``), ``CPERAlgoConfig``
    (``cper_maddpg.py``). ``usv_torchrl.config.register_configs`` stores them in the ``algo`` group as
    ``ddpg_config``, ``dqn_config`` and ``cper_maddpg_config``; every ``conf/algo/*.yaml`` extends
    one in its ``defaults`` (directly or through another preset), so Hydra validates a run against
    its own family's keys and a run carries no other family's blocks.

    The rule for ``conf/algo/*.yaml``: a preset states only what differs from its family schema,
    whose defaults are the paper's method (``improved_ddpg``), and it lives in the ``algo`` package.
    Settings of the environment or the run (generated maps, route guidance, more boats, rewards)
    belong in ``conf/experiment/`` or ``conf/ablation/``. One exception, kept so that ``algo=ddpg``
    and ``algo=dqn`` mean what the paper's Table 4 means: the original baselines are defined with
    the sparse reward of Eq. 4 and every obstacle observed, so ``conf/algo/ddpg.yaml`` and
    ``dqn.yaml`` are ``@package _global_`` and set ``env.reward`` and ``env.k_nearest`` too.
    """

    name: str = "improved_ddpg"
    label: str = "Improved DDPG"
    family: str = "ddpg"  # ddpg | td3 | dqn | cper_maddpg: which learner (usv_torchrl/algorithms/)
    collectors: int = 2  # 2: bidirectional search (start->goal and goal->start); 1: start only
    critic_hidden: list[int] = field(default_factory=lambda: [128, 128])  # the Q network(s)
    activation: str = "relu"
    gamma: float = 0.99
    tau: float = 0.005
    batch_size: int = 256
    buffer_size: int = 200_000
    warmup_frames: int = 2_000  # random-policy frames before the first update
    updates_per_frame: float = 1.0  # gradient updates per collected frame (UTD ratio)
    max_grad_norm: Optional[float] = None
    per: PERConfig = field(default_factory=PERConfig)

    #: Keys added to the schema after checkpoints were first written, with the value every run
    #: made before them had: a saved config without the key ran with that value, not the default.
    ADDED_LATER: ClassVar[dict[str, Any]] = {}

    @classmethod
    def from_dict(cls, algo: Any) -> AlgoConfig:
        """This schema filled from an ``algo`` mapping: a composed ``DictConfig`` or the dict a checkpoint
        saved. Keys the schema lacks are dropped (checkpoints written before each family had its own
        schema hold every family's blocks), keys of ``ADDED_LATER`` it lacks take their old value,
        other missing keys their defaults, and types are checked."""
        data = algo if isinstance(algo, dict) else OmegaConf.to_container(algo, resolve=True)
        data = _with_old_values(cls.ADDED_LATER, data)
        schema = OmegaConf.structured(cls)
        return OmegaConf.to_object(OmegaConf.merge(schema, _schema_keys(schema, data)))


def _with_old_values(added_later: dict, data: dict) -> dict:
    """``data`` with the keys of ``added_later`` it lacks, in nested blocks too (``noise.arrived_scale``)."""
    out = dict(data)
    for key, old in added_later.items():
        if key not in out:
            out[key] = old
        elif isinstance(old, dict) and isinstance(out[key], dict):
            out[key] = _with_old_values(old, out[key])
    return out


def _schema_keys(schema: DictConfig, data: dict) -> dict:
    """``data`` without the keys that ``schema`` lacks, in nested blocks too (free-form dicts stay whole)."""
    out = {}
    for key, value in data.items():
        if key not in schema:
            continue
        node = schema[key]
        if isinstance(node, DictConfig) and OmegaConf.get_type(node) is not dict and isinstance(value, dict):
            value = _schema_keys(node, value)
        out[key] = value
    return out


@dataclass
class ActorCriticAlgoConfig(AlgoConfig):
    """What the actor-critic families add (DDPG, TD3, CPER-MADDPG): deterministic actors, their
    optimizers and the exploration noise on their actions."""

    actor_hidden: list[int] = field(default_factory=lambda: [128, 128])
    actor_lr: float = 1e-4
    critic_lr: float = 1e-3
    weight_decay: float = 0.0
    noise: NoiseConfig = field(default_factory=NoiseConfig)


# --------------------------------------------------------------------------------------- contract
class Algorithm(ABC):
    """One learner family. Subclasses set ``policy``, ``actor`` and ``buffer`` in ``__init__``.

    Abstract: :meth:`collector_policy`, :meth:`update`, :meth:`state_dict`, :meth:`load_state_dict`
    and :meth:`eval_actor_from_state`. The rest has defaults: ``store`` extends the buffer,
    ``sample`` draws from it, ``replay_sample`` anneals the importance-sampling exponent first,
    ``pretrain`` does nothing, and there is no exploration schedule to advance.
    """

    #: The family's schema of the ``algo`` node; ``make_algorithm`` builds it from the run's config.
    config_class: ClassVar[type[AlgoConfig]]
    #: Keys of a collector batch the replay buffer keeps (the rest is bookkeeping for the logs).
    buffer_keys: Sequence = (
        "observation", "action", "direction", ("next", "observation"), ("next", "reward"),
        ("next", "done"), ("next", "terminated"),
    )

    policy: TensorDictModuleBase  # exploration policy the collectors run
    actor: TensorDictModuleBase  # deterministic policy: "observation" -> continuous "action"
    buffer: TensorDictPrioritizedReplayBuffer  # what ``store`` fills and ``update`` samples

    def __init__(self, config: AlgoConfig, envs: Sequence[USVEnv],
                 device: str | torch.device = "cpu") -> None:
        self.config = config
        self.envs = list(envs)
        self.device = device

    # -- data
    def store(self, batches: Sequence[TensorDictBase]) -> None:
        """Write the collectors' ``[N, T]`` batches (one per collector) into the buffer."""
        for batch in batches:
            self.buffer.extend(batch.select(*self.buffer_keys).reshape(-1))

    def ready(self) -> bool:
        return len(self.buffer) >= int(self.config.batch_size)

    def sample(self) -> TensorDictBase:
        """One training batch from the buffer."""
        return self.buffer.sample()

    def replay_sample(self, progress: float) -> TensorDictBase:
        """The head of every update: beta annealed to ``progress`` (``algo.per``), then :meth:`sample`."""
        per = self.config.per
        anneal_beta(self.buffer, per.beta, per.beta_end, progress)
        return self.sample()

    @abstractmethod
    def collector_policy(self, i: int) -> TensorDictModuleBase:
        """The policy collector ``i`` runs (usually the shared exploration ``policy``)."""

    def pretrain(self) -> dict[str, float]:
        """Work before the first collected batch (e.g. learning from demonstrations); metrics."""
        return {}

    # -- learning
    def exploration_step(self, env_steps: int) -> None:
        """Advance the exploration schedule by ``env_steps`` vectorized steps."""

    def exploration_scale(self) -> float:
        """A scalar for the logs (noise sigma, epsilon)."""
        return float("nan")

    def adapt_to_evaluation(self, metrics: dict[str, Any]) -> None:
        """Hear a periodic greedy evaluation's metrics (e.g. to scale exploration); default: nothing."""

    @abstractmethod
    def update(self, progress: float) -> dict[str, float]:
        """One gradient step; ``progress`` in [0, 1] is the fraction of the run done. Returns metrics."""

    @property
    def evaluated_actor(self) -> TensorDictModuleBase:
        """The deterministic policy the greedy evaluations sail and the checkpoints export (default:
        ``actor``, the one the collectors explore with)."""
        return self.actor

    # -- checkpoints
    @abstractmethod
    def state_dict(self, with_buffer: bool = False) -> dict[str, Any]:
        """Everything ``load_state_dict`` needs to continue training (the buffer only if asked)."""

    @abstractmethod
    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""

    @classmethod
    @abstractmethod
    def eval_actor_from_state(cls, state: dict[str, Any],
                              device: str | torch.device = "cpu") -> TensorDictModuleBase:
        """Rebuild the deterministic ``actor`` from a training checkpoint (its ``config``,
        ``observation_dim``, ``env_options`` and ``algorithm`` entries; see ``evaluate.py``)."""

    @classmethod
    def algorithm_state_from_actor(cls, actor_state: dict[str, Any]) -> dict[str, Any]:
        """The ``algorithm`` entry of a checkpoint that holds only the actor's weights (an exported
        actor file), in the layout :meth:`eval_actor_from_state` reads."""
        return {"actor": actor_state}


#: The evaluation metric that says whether collector ``i``'s greedy boat arrived alone (collector order).
ARRIVED_KEYS = ("forward_outcome", "backward_outcome")


class ActionNoiseMixin:
    """Exploration by noise added to a deterministic action: ``noise`` is the policy's noise module
    (``usv_torchrl.agents.exploration``), stepped once per vectorized env step.

    With ``algo.noise.arrived_scale`` != 1 each search direction has its own noise module on the
    shared actor (``policies[i]``, ``noises[i]``; the same schedule, drawn from the same generator in
    the same order), whose sigma :meth:`adapt_to_evaluation` scales by ``arrived_scale`` while that
    direction's greedy boat arrived at the latest evaluation (a generated-map run: while the held-out
    suite is solved). Otherwise one module serves both.
    """

    noise: TensorDictModuleBase
    noises: list[TensorDictModuleBase]
    policies: list[TensorDictModuleBase]

    def add_noise(self, actor: TensorDictModuleBase, action_spec, noise: NoiseConfig,
                  directions: int = 1) -> None:
        """Set ``policy`` (``actor`` plus the configured noise, paper Eq. 12) and ``noise`` (its module);
        ``policies`` / ``noises``: one per search direction when ``noise.arrived_scale`` gates them."""
        self.arrived_scale = float(noise.arrived_scale)
        if not self.arrived_scale >= 0:
            raise ConfigError(f"algo.noise.arrived_scale must be >= 0, got {noise.arrived_scale}")
        gated = self.arrived_scale != 1.0
        if gated and noise.schedule == "ou":
            raise ConfigError("algo.noise.arrived_scale scales a Gaussian sigma: it needs "
                              "algo.noise.schedule inverse_step or constant, got ou")
        self.policies = [
            build_exploration_policy(
                actor, action_spec, schedule=noise.schedule, scale=noise.scale, floor=noise.floor,
                decay_steps=noise.decay_steps, ou_theta=noise.ou_theta, ou_sigma=noise.ou_sigma,
            )
            for _ in range(max(int(directions), 1) if gated else 1)
        ]
        self.policy = self.policies[0]
        self.noises = [get_noise_module(p) for p in self.policies]
        self.noise = self.noises[0]

    def direction_policy(self, i: int) -> TensorDictModuleBase:
        """The exploration policy of collector ``i`` (the shared one unless gated per direction)."""
        return self.policies[i] if len(self.policies) > 1 else self.policy

    def direction_noise(self, i: int):
        """The noise module of collector ``i``'s policy (the shared one unless gated per direction)."""
        return self.noises[i] if len(self.noises) > 1 else self.noise

    def exploration_step(self, env_steps: int) -> None:
        for noise in self.noises:
            noise.step(int(env_steps))

    def exploration_scale(self) -> float:
        return float(self.noise.sigma.reshape(-1)[0])

    def adapt_to_evaluation(self, metrics: dict[str, Any]) -> None:
        if self.arrived_scale == 1.0:
            return
        for key, noise in zip(ARRIVED_KEYS, self.noises):
            # A generated-map run's evaluation has no boat per direction: its one greedy verdict,
            # the held-out suite reaching eval.suite_success_target, stands for both.
            arrived = metrics[key] == "success" if key in metrics else metrics.get("success") is True
            noise.set_gain(self.arrived_scale if arrived else 1.0)

    def noise_state_dict(self) -> dict[str, Any]:
        """The checkpoint entries of the noise: ``noise`` (the first module, where every checkpoint
        has it) and, gated per direction, ``other_noises`` (the modules after it)."""
        state = {"noise": self.noise.state_dict()}
        if len(self.noises) > 1:
            state["other_noises"] = [n.state_dict() for n in self.noises[1:]]
        return state

    def load_noise_state_dict(self, state: dict[str, Any]) -> None:
        saved = [state["noise"], *state.get("other_noises", ())]
        if len(saved) != len(self.noises):
            raise ConfigError(f"the checkpoint has {len(saved)} exploration noise module(s), this run "
                              f"{len(self.noises)}: algo.noise.arrived_scale differs from the checkpoint's")
        for noise, sd in zip(self.noises, saved):
            noise.load_state_dict(sd)
