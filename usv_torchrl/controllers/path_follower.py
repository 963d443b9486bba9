"""Global planner + tracker: the shortest path on a grown map, followed by pure pursuit.

What a classical USV stack does (plan with the whole map, then track the plan under the boat's
kinematics), used two ways: as a baseline on the evaluation suite, and as the demonstrator whose
transitions seed the generalist's replay buffer and behaviour-cloning warm start.

Plans are the routes of ``usv_torchrl.planning.route`` (the shortest path on the map with every
obstacle grown by a margin, so that cutting corners while tracking does not touch the real
obstacle). Tracking is batched torch over boats: each boat finds the point of its plan nearest
to it, aims at the point ``lookahead`` metres further along the plan, and steers with the same
dead-beat PD law on the heading error as the potential-field baseline (the action sets the
angular *acceleration*), while slowing down for large heading errors so that the turning radius
``v / omega`` shrinks.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from usv_torchrl.envs.kinematics import KinematicLimits, wrap_angle
from usv_torchrl.planning.route import Routes, planned_paths

__all__ = ["PathFollowerPolicy"]


class PathFollowerPolicy(TensorDictModuleBase):
    """Pure pursuit of precomputed plans: reads ``position``, ``heading``, ``speed``, ``angular_velocity``.

    Args:
        paths: one start-to-goal plan per map (``[P_i, 2]`` arrays, e.g. from :func:`planned_paths`).
        map_index: callable returning the ``[N]`` map index of every boat (``lambda: env.map_index``).
        direction: callable returning the ``[N]`` direction (0 forward, 1 backward: follow the plan reversed).
        limits: the kinematic limits the actions are scaled to.
        out_key: where the action goes (``"expert_action"`` labels a batch without acting).
    """

    in_keys = ["position", "heading", "speed", "angular_velocity"]
    out_keys = ["action"]

    def __init__(self, paths: Sequence[np.ndarray], map_index, direction, limits: KinematicLimits, *,
                 lookahead: float = 1.5, turn_slowdown_deg: float = 45.0, min_speed_fraction: float = 0.2,
                 out_key: str = "action") -> None:
        super().__init__()
        self.out_keys = [out_key]
        if lookahead <= 0:
            raise ValueError(f"lookahead must be > 0, got {lookahead!r}")
        self.routes = Routes(paths)
        self.map_index, self.direction, self.limits = map_index, direction, limits
        self.lookahead = float(lookahead)
        self.turn_slowdown = math.radians(turn_slowdown_deg)
        self.min_speed_fraction = float(min_speed_fraction)

    @classmethod
    def from_env(cls, env, paths: Sequence[np.ndarray] | None = None, **kw) -> "PathFollowerPolicy":
        """A follower for every map of ``env`` (planned now unless ``paths`` are given)."""
        paths = planned_paths(env.scenarios) if paths is None else paths
        return cls(paths, lambda: env.map_index, lambda: env.direction, env.limits, **kw)

    def target_points(self, position: torch.Tensor) -> torch.Tensor:
        """``[N, 2]``: the point ``lookahead`` metres along each boat's plan past its nearest point."""
        return self.routes.target_points(position, self.map_index(), self.direction(), self.lookahead)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        lim = self.limits
        position = td.get("position")
        batch = position.shape[:-1]
        position = position.reshape(-1, 2)
        heading = td.get("heading").reshape(-1)
        speed = td.get("speed").reshape(-1)
        omega = td.get("angular_velocity").reshape(-1)
        aim = self.target_points(position) - position
        error = wrap_angle(torch.atan2(aim[:, 1], aim[:, 0]) - heading)
        # Dead-beat PD: the angular velocity that turns the whole error in one step, as an acceleration.
        wanted_omega = (error / lim.dt).clamp(-lim.max_angular_velocity, lim.max_angular_velocity)
        steer = (wanted_omega - omega) / (lim.max_angular_acceleration * lim.dt)
        # Slow down for sharp turns (smaller turning radius), full speed when on course.
        frac = (1.0 - error.abs() / self.turn_slowdown).clamp(self.min_speed_fraction, 1.0)
        throttle = (frac * lim.max_speed - speed) / (lim.max_acceleration * lim.dt)
        action = torch.stack((steer, throttle), -1).clamp(-1.0, 1.0)
        td.set(self.out_keys[0], action.reshape(*batch, 2))
        return td
