"""Algorithm families behind one interface (``Algorithm``); ``algo.family`` picks the learner.

Each family module holds its learner and its config schema (an ``AlgoConfig`` subclass), imported
by name from the tables below. ``make_algorithm(cfg, envs)`` is the one entry that reads a run's
whole config: it builds the family's schema from ``cfg.algo`` and hands the learner that, the envs
and the device.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any, Sequence

from omegaconf import OmegaConf

from usv_torchrl.algorithms.base import AlgoConfig, Algorithm
from usv_torchrl.algorithms.ddpg import DDPGAlgorithm
from usv_torchrl.errors import ConfigError

#: family name (``algo.family``) -> "module:class" of its learner
FAMILIES: dict[str, str] = {
    "ddpg": "usv_torchrl.algorithms.ddpg:DDPGAlgorithm",
    "dqn": "usv_torchrl.algorithms.dqn:DQNAlgorithm",
    "cper_maddpg": "usv_torchrl.algorithms.cper_maddpg:CPERMADDPGAlgorithm",
    "td3": "usv_torchrl.algorithms.td3:TD3Algorithm",
}

#: Hydra schema in the ``algo`` group (what ``conf/algo/*.yaml`` extend) -> "module:class"
SCHEMAS: dict[str, str] = {
    "ddpg_config": "usv_torchrl.algorithms.ddpg:DDPGAlgoConfig",  # learners ddpg and td3
    "dqn_config": "usv_torchrl.algorithms.dqn:DQNAlgoConfig",
    "cper_maddpg_config": "usv_torchrl.algorithms.cper_maddpg:CPERAlgoConfig",
}


def _load(path: str) -> Any:
    module, name = path.split(":")
    return getattr(importlib.import_module(module), name)


def algorithm_class(family: str) -> type[Algorithm]:
    if family not in FAMILIES:
        raise ConfigError(f"algo.family must be one of {sorted(FAMILIES)}, got {family!r}")
    return _load(FAMILIES[family])


def algorithm_schemas() -> dict[str, type[AlgoConfig]]:
    """The ``algo`` group's schemas by name (``config.register_configs`` stores them)."""
    return {name: _load(path) for name, path in SCHEMAS.items()}


def make_algorithm(cfg, envs: Sequence) -> Algorithm:
    """Build the configured algorithm (networks, exploration policy, buffer, losses, optimizers).

    ``cfg.algo`` may be a composed config (typed by its preset's family schema) or the untyped
    config of a checkpoint being resumed, which may also hold other families' blocks (runs before
    each family had its own schema): those are dropped.
    """
    cls = algorithm_class(cfg.algo.family)
    schema = OmegaConf.get_type(cfg.algo)
    if dataclasses.is_dataclass(schema) and not issubclass(schema, cls.config_class):
        raise ConfigError(
            f"algo.family={cfg.algo.family} needs an algo preset of the {cls.config_class.__name__} schema; "
            f"this preset is a {schema.__name__}"
        )
    return cls(cls.config_class.from_dict(cfg.algo), envs, device=cfg.device)


__all__ = [
    "Algorithm", "DDPGAlgorithm", "FAMILIES", "SCHEMAS", "algorithm_class", "algorithm_schemas",
    "make_algorithm",
]
