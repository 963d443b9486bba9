"""Classical controllers as TorchRL policies: they read the env's observation or boat state and
write an ``"action"``, so they run wherever a trained actor runs (baselines, the residual actor's
prior, the demonstrator).

``PotentialFieldPolicy`` (APF) reads the observation layout of ``USVEnv`` (``OBSERVATION_FIELDS``);
``PathFollowerPolicy`` tracks the planned routes of ``usv_torchrl.planning.route`` by pure pursuit.
For water with moving vessels (``usv_torchrl.controllers.traffic``, ``docs/baselines.md``):
``VelocityObstaclePolicy`` (velocity obstacles over the dynamic window; ``ColregsVelocityObstaclePolicy``
adds the rules), ``MovingPotentialFieldPolicy``
(the APF with vessels as predicted repulsors) and ``ReplanningPathFollower`` (the tracker,
re-planning round the vessels' predicted tracks). All scale their actions to the env's
``KinematicLimits``.
"""

from usv_torchrl.controllers.colregs_vo import ColregsVelocityObstaclePolicy
from usv_torchrl.controllers.moving_potential_field import MovingPotentialFieldPolicy
from usv_torchrl.controllers.path_follower import PathFollowerPolicy
from usv_torchrl.controllers.potential_field import ROUTE_GUIDED_GAINS, PotentialFieldPolicy
from usv_torchrl.controllers.replanning import ReplanningPathFollower
from usv_torchrl.controllers.traffic import TRAFFIC_BUILTINS
from usv_torchrl.controllers.velocity_obstacle import VelocityObstaclePolicy

__all__ = [
    "ColregsVelocityObstaclePolicy", "MovingPotentialFieldPolicy", "PathFollowerPolicy", "PotentialFieldPolicy",
    "ROUTE_GUIDED_GAINS", "ReplanningPathFollower", "TRAFFIC_BUILTINS", "VelocityObstaclePolicy",
]
