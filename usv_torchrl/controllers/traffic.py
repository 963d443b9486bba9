"""The traffic baselines as ``checkpoint=`` names: each one's env options and its policy.

=========================  ======================================================  ==============
name                       policy                                                  observation
=========================  ======================================================  ==============
``vo``                     :class:`VelocityObstaclePolicy`                          route-guided
``vo_colregs``             :class:`ColregsVelocityObstaclePolicy` (rules 8, 13-17)   route-guided
``vo_current``             :class:`VelocityObstaclePolicy`, ``current_aware``        route-guided,
                                                                                   flow sensor
``apf_moving``             :class:`MovingPotentialFieldPolicy`, ``apf_route`` gains  route-guided
``path_follower_replan``   :class:`ReplanningPathFollower`                          plain
``vo_rollout``             :class:`RolloutPlanner` over ``vo_current``              as vo_current
``vo_colregs_rollout``     :class:`RolloutPlanner` over ``vo_colregs``, keeping     as vo_current
                           the rules' duties (stand-on, no port turn, side)
=========================  ======================================================  ==============

All see ``TRAFFIC_K_VESSELS`` vessel slots (the random traffic suites have up to 8 vessels per
map). ``vo_current`` is ``vo`` judging its candidates by their velocity over ground (the flow
sensor's current added): on maps without a current it is ``vo``. ``vo_rollout`` is ``vo_current``
improved by look-ahead in a model of the env (``usv_torchrl.controllers.rollout``). See
``docs/baselines.md``.
"""

from __future__ import annotations

from typing import Any

from usv_torchrl.controllers.colregs_vo import ColregsVelocityObstaclePolicy
from usv_torchrl.controllers.moving_potential_field import MovingPotentialFieldPolicy
from usv_torchrl.controllers.potential_field import ROUTE_GUIDED_GAINS
from usv_torchrl.controllers.replanning import ReplanningPathFollower
from usv_torchrl.controllers.rollout import RolloutPlanner
from usv_torchrl.controllers.velocity_obstacle import VelocityObstaclePolicy

__all__ = ["TRAFFIC_BUILTINS", "TRAFFIC_K_VESSELS", "VO_COLREGS_ROLLOUT", "traffic_env_options", "traffic_policy"]

TRAFFIC_BUILTINS = ("vo", "vo_colregs", "vo_current", "apf_moving", "path_follower_replan", "vo_rollout",
                    "vo_colregs_rollout")
#: vessel slots the traffic baselines observe
TRAFFIC_K_VESSELS = 8
#: ``vo_colregs_rollout``'s look-ahead settings: the rules' duties kept as the metrics judge them
#: (the stand-on hold, no port turn of an encounter's course until its pass, the side it is passed
#: on), port turns while giving way and near misses costed. Chosen on the traffic maps of seed
#: 7002 (``benchmarks/rollout_settings.py``; docs/baselines.md, "Keeping the rules' duties").
VO_COLREGS_ROLLOUT = dict(port_turn_cost=20.0, stand_on=True, no_port_cost=20.0, near_miss_cost=5.0,
                          pass_side_cost=100.0)


def traffic_env_options(name: str, options: dict[str, Any]) -> dict[str, Any]:
    """``options`` (``USVEnv`` options) as baseline ``name`` needs them."""
    if name not in TRAFFIC_BUILTINS:
        raise ValueError(f"unknown traffic baseline {name!r} (known: {', '.join(TRAFFIC_BUILTINS)})")
    options = dict(options, k_vessels=TRAFFIC_K_VESSELS)
    if name != "path_follower_replan":  # the tracker has its own plans; the others steer along the route
        options["guidance"] = "route"
    if name in ("vo_current", "vo_rollout", "vo_colregs_rollout"):
        options["observe_current"] = True
    return options


def traffic_policy(name: str, env):
    """The policy of baseline ``name`` for ``env`` (built with :func:`traffic_env_options`)."""
    if name == "vo":
        return VelocityObstaclePolicy.from_env(env)
    if name == "vo_colregs":
        return ColregsVelocityObstaclePolicy.from_env(env)
    if name == "vo_current":
        return VelocityObstaclePolicy.from_env(env, current_aware=True)
    if name == "apf_moving":
        return MovingPotentialFieldPolicy.from_env(env, **ROUTE_GUIDED_GAINS)
    if name == "path_follower_replan":
        return ReplanningPathFollower.from_env(env)
    if name == "vo_rollout":
        return RolloutPlanner(env, VelocityObstaclePolicy.from_env(env, current_aware=True))
    if name == "vo_colregs_rollout":
        return RolloutPlanner(env, ColregsVelocityObstaclePolicy.from_env(env, current_aware=True),
                              **VO_COLREGS_ROLLOUT)
    raise ValueError(f"unknown traffic baseline {name!r} (known: {', '.join(TRAFFIC_BUILTINS)})")
