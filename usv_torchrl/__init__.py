"""usv-torchrl: improved-DDPG path planning for unmanned surface vehicles on TorchRL.

The public names are imported lazily, so that light tools (``python -m usv_torchrl.scenario``)
start without importing torch.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    "Scenario": "usv_torchrl.scenario",
    "ScenarioError": "usv_torchrl.scenario",
    "random_scenario": "usv_torchrl.scenario",
    "shortest_path": "usv_torchrl.planning",
    "NoPathError": "usv_torchrl.planning",
    "USVEnv": "usv_torchrl.envs",
    "USVEnvConfig": "usv_torchrl.envs",
    "USVGymEnv": "usv_torchrl.envs",
    "load_config": "usv_torchrl.training.factories",
    "load_scenario": "usv_torchrl.training.factories",
    "make_environment": "usv_torchrl.training.factories",
    "make_ddpg_agent": "usv_torchrl.training.factories",
    "make_exploration": "usv_torchrl.training.factories",
    "make_collectors": "usv_torchrl.training.factories",
    "make_replay_buffer": "usv_torchrl.training.factories",
    "make_loss_module": "usv_torchrl.training.factories",
    "make_optimizer": "usv_torchrl.training.factories",
    "make_logger": "usv_torchrl.training.factories",
    "train": "usv_torchrl.train",
    "evaluate_checkpoint": "usv_torchrl.evaluate",
    "greedy_evaluation": "usv_torchrl.evaluation.greedy",
    "bidirectional_path": "usv_torchrl.evaluation",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        # Importing usv_torchrl.envs also registers the gymnasium id usv_torchrl/USV-v0.
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'usv_torchrl' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_EXPORTS))
