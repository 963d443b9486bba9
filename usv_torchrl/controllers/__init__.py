"""Classical controllers as TorchRL policies: they read the env's observation or boat state and
write an ``"action"``, so they run wherever a trained actor runs (baselines, the residual actor's
prior, the demonstrator).

``PotentialFieldPolicy`` (APF) reads the observation layout of ``USVEnv`` (``OBSERVATION_FIELDS``);
``PathFollowerPolicy`` tracks the planned routes of ``usv_torchrl.planning.route`` by pure pursuit.
Both scale their actions to the env's ``KinematicLimits``.
"""

from usv_torchrl.controllers.path_follower import PathFollowerPolicy
from usv_torchrl.controllers.potential_field import ROUTE_GUIDED_GAINS, PotentialFieldPolicy

__all__ = ["PathFollowerPolicy", "PotentialFieldPolicy", "ROUTE_GUIDED_GAINS"]
