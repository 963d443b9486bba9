"""Algorithm families behind one interface (``Algorithm``); ``algo.family`` picks one."""

from __future__ import annotations

from usv_torchrl.algorithms.base import Algorithm
from usv_torchrl.algorithms.ddpg import DDPGAlgorithm

FAMILIES: dict[str, type[Algorithm]] = {"ddpg": DDPGAlgorithm}


def algorithm_class(family: str) -> type[Algorithm]:
    if family not in FAMILIES:
        raise ValueError(f"algo.family must be one of {sorted(FAMILIES)}, got {family!r}")
    return FAMILIES[family]


def make_algorithm(cfg, envs) -> Algorithm:
    """Build the configured algorithm (networks, exploration policy, buffer, losses, optimizers)."""
    return algorithm_class(cfg.algo.family)(cfg, envs)


__all__ = ["Algorithm", "DDPGAlgorithm", "FAMILIES", "algorithm_class", "make_algorithm"]
