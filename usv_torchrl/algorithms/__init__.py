"""Algorithm families behind one interface (``Algorithm``); ``algo.family`` picks one.

Families are imported on demand, so each lives in its own module and adds nothing to the others.
"""

from __future__ import annotations

import importlib

from usv_torchrl.algorithms.base import Algorithm
from usv_torchrl.algorithms.ddpg import DDPGAlgorithm

#: family name -> "module:class"
FAMILIES: dict[str, str] = {
    "ddpg": "usv_torchrl.algorithms.ddpg:DDPGAlgorithm",
    "dqn": "usv_torchrl.algorithms.dqn:DQNAlgorithm",
    "cper_maddpg": "usv_torchrl.algorithms.cper_maddpg:CPERMADDPGAlgorithm",
    "td3": "usv_torchrl.algorithms.td3:TD3Algorithm",
}


def algorithm_class(family: str) -> type[Algorithm]:
    if family not in FAMILIES:
        raise ValueError(f"algo.family must be one of {sorted(FAMILIES)}, got {family!r}")
    module, name = FAMILIES[family].split(":")
    return getattr(importlib.import_module(module), name)


def make_algorithm(cfg, envs) -> Algorithm:
    """Build the configured algorithm (networks, exploration policy, buffer, losses, optimizers)."""
    return algorithm_class(cfg.algo.family)(cfg, envs)


__all__ = ["Algorithm", "DDPGAlgorithm", "FAMILIES", "algorithm_class", "make_algorithm"]
