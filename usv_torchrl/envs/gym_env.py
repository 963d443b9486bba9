"""A single-boat gymnasium view of ``USVEnv`` (id ``usv_torchrl/USV-v0``).

It runs the very same batched code with ``N = 1``, calling ``USVEnv._step``/``_reset`` directly
so a gymnasium user (Stable-Baselines3 and friends) pays no TensorDict bookkeeping per step.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict

from usv_torchrl.envs.usv_env import USVEnv
from usv_torchrl.resources import preset_dir
from usv_torchrl.scenario import Scenario

GYM_ID = "usv_torchrl/USV-v0"
PRESET_DIR = preset_dir()


def resolve_scenario(scenario: Scenario | str | Path) -> Scenario:
    """A ``Scenario`` from a Scenario, a YAML path, or a preset name under ``conf/scenario``."""
    if isinstance(scenario, Scenario):
        return scenario
    path = Path(scenario)
    if not path.suffix and not path.exists():
        path = PRESET_DIR / f"{scenario}.yaml"
    return Scenario.from_yaml(path)


class USVGymEnv(gym.Env):
    """One boat, Box observation ``(15 + 4K,)`` float32 and Box action ``[-1, 1]^2``.

    ``info`` carries ``success``, ``collision``, ``position``, ``min_clearance`` and the
    ``reward_terms`` of the step.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: Scenario | str | Path = "paper_20x20", **options: Any) -> None:
        self.scenario = resolve_scenario(scenario)
        self._env = USVEnv(self.scenario, batch_size=[1], device="cpu", **options)
        d = self._env.observation_dim
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(d,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._env._set_seed(seed)
        out = self._env._reset(None)
        return out["observation"][0].numpy().astype(np.float32), self._info(out)

    def step(self, action):
        a = torch.as_tensor(np.asarray(action, dtype=np.float32)).reshape(1, 2)
        out = self._env._step(TensorDict({"action": a}, batch_size=[1]))
        obs = out["observation"][0].numpy().astype(np.float32)
        terminated, truncated = bool(out["terminated"][0, 0]), bool(out["truncated"][0, 0])
        return obs, float(out["reward"][0, 0]), terminated, truncated, self._info(out)

    @staticmethod
    def _info(out) -> dict[str, Any]:
        return {
            "success": bool(out["success"][0, 0]),
            "collision": bool(out["collision"][0, 0]),
            "position": out["position"][0].numpy().copy(),
            "min_clearance": float(out["min_clearance"][0, 0]),
            "reward_terms": {k: float(v[0, 0]) for k, v in out["reward_terms"].items()},
        }


def register_gym() -> None:
    """Register ``usv_torchrl/USV-v0`` (idempotent)."""
    if GYM_ID not in gym.registry:
        gym.register(id=GYM_ID, entry_point="usv_torchrl.envs.gym_env:USVGymEnv")
