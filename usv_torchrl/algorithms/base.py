"""What the training loop needs from an algorithm, whatever its family.

``train.py`` collects batches with ``policy``, hands them to ``store``, calls ``update`` the
configured number of times, evaluates ``actor`` greedily and checkpoints ``state_dict()``.
An algorithm family (DDPG, DQN, CPER-MADDPG) is one subclass in this folder.
"""

from __future__ import annotations

from typing import Any, Sequence

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from usv_torchrl.envs.usv_env import USVEnv


class Algorithm:
    """Base class. Subclasses set ``policy``, ``actor`` and ``buffer`` in ``__init__``."""

    #: Keys of a collector batch the replay buffer keeps (the rest is bookkeeping for the logs).
    buffer_keys: Sequence = (
        "observation", "action", "direction", ("next", "observation"), ("next", "reward"),
        ("next", "done"), ("next", "terminated"),
    )

    policy: TensorDictModuleBase  # exploration policy the collectors run
    actor: TensorDictModuleBase  # deterministic policy: "observation" -> continuous "action"

    def __init__(self, cfg: DictConfig, envs: Sequence[USVEnv]) -> None:
        self.cfg = cfg
        self.envs = list(envs)

    # -- data
    def store(self, batches: Sequence[TensorDictBase]) -> None:
        """Write the collectors' ``[N, T]`` batches (one per collector) into the buffer."""
        for batch in batches:
            self.buffer.extend(batch.select(*self.buffer_keys).reshape(-1))

    def ready(self) -> bool:
        return len(self.buffer) >= int(self.cfg.algo.batch_size)

    def collector_policy(self, i: int) -> TensorDictModuleBase:
        """The policy collector ``i`` runs (default: the shared exploration ``policy``)."""
        return self.policy

    def pretrain(self) -> dict[str, float]:
        """Work before the first collected batch (e.g. learning from demonstrations); metrics."""
        return {}

    # -- learning
    def exploration_step(self, env_steps: int) -> None:
        """Advance the exploration schedule by ``env_steps`` vectorized steps."""

    def exploration_scale(self) -> float:
        """A scalar for the logs (noise sigma, epsilon)."""
        return float("nan")

    def update(self, progress: float) -> dict[str, float]:
        """One gradient step; ``progress`` in [0, 1] is the fraction of the run done."""
        raise NotImplementedError

    # -- checkpoints
    def state_dict(self, with_buffer: bool = False) -> dict[str, Any]:
        raise NotImplementedError

    def load_state_dict(self, state: dict[str, Any]) -> None:
        raise NotImplementedError

    @classmethod
    def eval_actor_from_state(cls, state: dict[str, Any], device: str | torch.device = "cpu") -> TensorDictModuleBase:
        """Rebuild the deterministic ``actor`` from a training checkpoint (see ``evaluate.py``)."""
        raise NotImplementedError
