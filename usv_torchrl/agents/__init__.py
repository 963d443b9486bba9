"""Actor/critic builders, the residual actor and exploration noise schedules.

The ``build_*`` functions here take plain arguments; ``usv_torchrl.training.factories`` has the
``make_*`` ones that read them from a run's config.
"""

from usv_torchrl.agents.exploration import (
    NOISE_SCHEDULES,
    ConstantGaussianNoise,
    InverseStepGaussianNoise,
    OUNoise,
    ScheduledGaussianNoise,
    build_exploration_policy,
    get_noise_module,
)
from usv_torchrl.agents.networks import (
    ACTIVATIONS,
    FINAL_LAYER_INIT,
    build_ddpg_agent,
    build_mlp,
    get_activation,
    unbatched_action_spec,
)

__all__ = [
    "ACTIVATIONS",
    "FINAL_LAYER_INIT",
    "NOISE_SCHEDULES",
    "ConstantGaussianNoise",
    "InverseStepGaussianNoise",
    "OUNoise",
    "ScheduledGaussianNoise",
    "build_ddpg_agent",
    "build_exploration_policy",
    "build_mlp",
    "get_activation",
    "get_noise_module",
    "unbatched_action_spec",
]
