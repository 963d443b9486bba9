"""The simulator: batched geometry, kinematics, rewards, ``USVEnv`` and its gymnasium view."""

from usv_torchrl.envs.geometry import ObstacleTensors
from usv_torchrl.envs.gym_env import GYM_ID, USVGymEnv, register_gym, resolve_scenario
from usv_torchrl.envs.kinematics import KinematicLimits
from usv_torchrl.envs.rewards import REWARD_TERMS, REWARDS, RewardConfig
from usv_torchrl.envs.usv_env import (
    CURRENT_FIELDS,
    OBSERVATION_FIELDS,
    OBSTACLE_FIELDS,
    VESSEL_FIELDS,
    USVEnv,
    USVEnvConfig,
)

register_gym()

__all__ = [
    "CURRENT_FIELDS", "GYM_ID", "KinematicLimits", "OBSERVATION_FIELDS", "OBSTACLE_FIELDS", "ObstacleTensors",
    "REWARDS", "REWARD_TERMS", "RewardConfig", "USVEnv", "USVEnvConfig", "USVGymEnv", "VESSEL_FIELDS",
    "register_gym", "resolve_scenario",
]
