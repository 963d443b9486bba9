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
