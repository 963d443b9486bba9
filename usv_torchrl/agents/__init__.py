"""Actor/critic factories and exploration noise schedules."""

from usv_torchrl.agents.exploration import (
    NOISE_SCHEDULES,
    ConstantGaussianNoise,
    InverseStepGaussianNoise,
    OUNoise,
    ScheduledGaussianNoise,
    get_noise_module,
    make_exploration_policy,
)
from usv_torchrl.agents.networks import ACTIVATIONS, get_activation, make_ddpg_agent, unbatched_action_spec

__all__ = [
    "ACTIVATIONS",
    "NOISE_SCHEDULES",
    "ConstantGaussianNoise",
    "InverseStepGaussianNoise",
    "OUNoise",
    "ScheduledGaussianNoise",
    "get_activation",
    "get_noise_module",
    "make_ddpg_agent",
    "make_exploration_policy",
    "unbatched_action_spec",
]
