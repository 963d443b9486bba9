"""usv-torchrl: improved-DDPG path planning for unmanned surface vehicles on TorchRL.

The public names are imported lazily, so that light tools (``python -m usv_torchrl.scenario``)
start without importing torch. Importing the package registers the gymnasium id
``usv_torchrl/USV-v0`` by its entry-point string (gymnasium's convention), which imports gymnasium
but neither torch nor the env itself: ``gymnasium.make("usv_torchrl/USV-v0")`` loads it.
"""

from __future__ import annotations

import importlib

import gymnasium as _gymnasium

__version__ = "0.1.0"

#: The gymnasium id of ``USVGymEnv`` (``usv_torchrl.envs.GYM_ID``) and its entry point.
_GYM_ID, _GYM_ENTRY_POINT = "usv_torchrl/USV-v0", "usv_torchrl.envs.gym_env:USVGymEnv"
if _GYM_ID not in _gymnasium.registry:  # idempotent, like usv_torchrl.envs.register_gym()
    _gymnasium.register(id=_GYM_ID, entry_point=_GYM_ENTRY_POINT)

_EXPORTS = {
    "Scenario": "usv_torchrl.scenario",
    "ScenarioError": "usv_torchrl.scenario",
    "random_scenario": "usv_torchrl.scenario",
    "shortest_path": "usv_torchrl.planning",
    "NoPathError": "usv_torchrl.scenario",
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
