"""Planner + tracker that re-plans around the vessels' predicted tracks (``checkpoint=path_follower_replan``).

:class:`ReplanningPathFollower` is the ``path_follower`` (shortest path on the grown map, pure
pursuit) with one addition: when a vessel of the observation is on a course that brings it
within ``reach + margin`` of the boat inside ``horizon`` seconds (CPA / TCPA of the present
velocities), the boat re-plans from where it is, with that vessel added to the map as a grown
obstacle over its predicted track: the capsule swept by its hull (``reach + margin``) from its
present position to where it will be ``tcpa + slack`` seconds on (at most ``horizon``), at its
present velocity. The new plan goes round the capsule: astern of the vessel (behind where it is
now, where it will not come back) or ahead of where it will be by then. The capsule is a
*time-free* prediction, exact in space and conservative in time (it blocks the whole track, not
only where the vessel is when the boat gets there), which is what keeps the re-planning a plain
shortest-path query.

Details that make it work on cluttered maps: the stretches of a track within reach of the boat
or of its goal are left out of the capsules (``track_capsules``: a vessel crossing the goal still
blocks the water before and after it); the new plan starts from the boat's pursuit point on its
present plan (the full margin from obstacles; from the boat's own position, which may be closer,
``planned_path`` would halve the margin of the whole plan), unless a capsule covers that point;
a plan whose pursuit point lies more than ``max_turn_deg`` (90) off the heading is refused (a
U-turn the turning circle may not fit); and while the boat has a risky vessel and its last
re-plan found nothing acceptable, it keeps its plan at the lowest speed, to let the vessel pass.

Cost: a shortest-path query (``usv_torchrl.planning.route.planned_path``, shapely + networkx,
~20 ms) per boat that needs one, at most every ``replan_every`` steps per boat. The queries are
the one part not batched in torch: a graph search is sequential, and only boats with a risky
vessel make one. The tracking, the risk test and the reset logic are batched over boats; after
a step with re-plans the per-boat route tensors are rebuilt from the plans of all ``N`` boats
(``Routes``: a Python pass over ``N`` small arrays, fine for suites, not for N = 8192 training).
Re-planned maps also go through ``planned_path``'s cache (8192 entries). A boat
whose re-planning fails (the capsules close the water) keeps its plan. When an episode starts
over (``step_count == 0``) the boat goes back to its map's static plan.

What it knows: the whole map (like ``path_follower``) and the observation's vessel slots (their
relative positions and velocities; with a current, their velocity through the boat's water).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np
import shapely
import torch
from tensordict import TensorDictBase

from usv_torchrl.controllers.observation import vessel_slots
from usv_torchrl.controllers.path_follower import PathFollowerPolicy
from usv_torchrl.envs.kinematics import KinematicLimits
from usv_torchrl.planning.route import Routes, planned_path, planned_paths
from usv_torchrl.scenario import NoPathError, Polygon, Scenario

__all__ = ["ReplanningPathFollower", "vessel_capsule"]


def vessel_capsule(position: np.ndarray, velocity: np.ndarray, seconds: float, radius: float) -> Polygon:
    """The polygon swept by a disk of ``radius`` moving at ``velocity`` from ``position`` for
    ``seconds``: a convex capsule (shapely's buffer of the segment, 8 segments per quarter circle),
    grown by ``1 / cos(pi / 32)`` so that the polygon contains the true capsule."""
    end = position + velocity * seconds
    grow = radius / math.cos(math.pi / 32)  # a circumscribed polygon (16 segments per half circle)
    line = shapely.LineString([tuple(position), tuple(end)]) if seconds > 0 and np.any(velocity) \
        else shapely.Point(tuple(position))
    shape = line.buffer(grow, quad_segs=8)
    return Polygon(vertices=tuple(map(tuple, np.asarray(shape.exterior.coords)[:-1])))


def track_capsules(position: np.ndarray, velocity: np.ndarray, seconds: float, radius: float,
                   keep_clear: Sequence[np.ndarray], clearance: float, samples: int = 25) -> list[Polygon]:
    """The capsules of a vessel's predicted track over ``[0, seconds]`` less the stretches within
    ``radius + clearance`` of a point of ``keep_clear`` (the boat, its goal), sampled at
    ``samples`` instants: one capsule per remaining stretch (a track that passes over the goal
    still blocks the water before and after it)."""
    t = np.linspace(0.0, seconds, samples)
    points = position + t[:, None] * velocity
    free = np.ones(samples, dtype=bool)
    for c in keep_clear:
        free &= np.hypot(*(points - c).T) > radius + clearance
    out, i = [], 0
    while i < samples:
        if not free[i]:
            i += 1
            continue
        j = i
        while j + 1 < samples and free[j + 1]:
            j += 1
        out.append(vessel_capsule(points[i], velocity, t[j] - t[i], radius))
        i = j + 1
    return out


class ReplanningPathFollower(PathFollowerPolicy):
    """Pure pursuit of per-boat plans re-planned around risky vessels (module docstring).

    Reads ``observation``, ``position``, ``heading``, ``speed``, ``angular_velocity`` and
    ``step_count``.

    Args (beyond :class:`PathFollowerPolicy`'s):
        scenarios: the maps (``env.scenarios``).
        k, k_vessels, obs_scale: the env's observation layout (``env.k``, ``env.k_vessels``).
        horizon: how far ahead (s) a CPA counts as a risk, and the longest predicted track.
        margin: clearance beyond ``reach`` (hull + safety radius) kept from a vessel (m).
        slack: how much of the vessel's track past the CPA the capsule covers (s).
        replan_every: the fewest steps between two re-plans of a boat.
        plan_margin: the obstacle growth of the plans (that of ``path_follower``).
        max_turn_deg: the largest angle off the heading of a new plan's pursuit point.
    """

    in_keys = ["observation", "position", "heading", "speed", "angular_velocity", "step_count"]

    def __init__(self, scenarios: Sequence[Scenario], map_index, direction, limits: KinematicLimits, *,
                 k: int, k_vessels: int, obs_scale: float = 10.0, horizon: float = 12.0, margin: float = 1.0,
                 slack: float = 3.0, replan_every: int = 3, plan_margin: float = 0.4, max_turn_deg: float = 90.0,
                 **kw) -> None:
        self.scenarios = list(scenarios)
        self.plan_margin = float(plan_margin)
        paths = planned_paths(self.scenarios, self.plan_margin)
        super().__init__(paths, map_index, direction, limits, **kw)
        if not (isinstance(replan_every, int) and replan_every >= 1):
            raise ValueError(f"replan_every must be an int >= 1, got {replan_every!r}")
        for name, value in (("horizon", horizon), ("margin", margin), ("slack", slack)):
            if not value >= 0:
                raise ValueError(f"{name} must be >= 0, got {value!r}")
        self.k, self.k_vessels, self.obs_scale = int(k), int(k_vessels), float(obs_scale)
        self.horizon, self.margin, self.slack = float(horizon), float(margin), float(slack)
        self.replan_every = replan_every
        self.max_turn = math.radians(max_turn_deg)
        self._blocked: torch.Tensor | None = None  # [N] bool: its last re-plan found nothing acceptable
        self._static_paths = paths
        self._own: Routes | None = None  # per-boat plans, rebuilt when a boat re-plans
        self._own_paths: list[np.ndarray] | None = None
        self._replanned: torch.Tensor | None = None  # [N] bool: the boat follows its own plan
        self._last: torch.Tensor | None = None  # [N] the step of its last re-plan
        self.n_replans = 0  # queries made (for the docs' cost figures)

    @classmethod
    def from_env(cls, env, **kw) -> "ReplanningPathFollower":
        return cls(env.scenarios, lambda: env.map_index, lambda: env.direction, env.limits, k=env.k,
                   k_vessels=env.k_vessels, obs_scale=env.config.obs_scale, **kw)

    def _static_path(self, map_index: int, direction: int) -> np.ndarray:
        path = self._static_paths[map_index]
        return path[::-1].copy() if direction == 1 else np.array(path)

    def target_points(self, position: torch.Tensor) -> torch.Tensor:
        static = self.routes.target_points(position, self.map_index(), self.direction(), self.lookahead)
        if self._own is None:
            return static
        n = position.shape[0]
        own = self._own.target_points(position, torch.arange(n, device=position.device),
                                      torch.zeros(n, dtype=torch.long, device=position.device), self.lookahead)
        return torch.where(self._replanned.unsqueeze(-1), own, static)

    def _risky(self, td: TensorDictBase, position, heading, speed):
        """``(risky [N, K], vessel position [N, K, 2], vessel velocity [N, K, 2], reach, tcpa)`` in the world frame."""
        obs = td.get("observation").reshape(position.shape[0], -1)
        ves = vessel_slots(obs, self.k, self.k_vessels, self.obs_scale, self.limits.max_speed)
        cos, sin = heading.cos().unsqueeze(-1), heading.sin().unsqueeze(-1)

        def world(v):  # boat frame -> world
            return torch.stack((cos * v[..., 0] - sin * v[..., 1], sin * v[..., 0] + cos * v[..., 1]), -1)

        radius = ves.reach + self.margin
        risky = ves.valid & (ves.dcpa < radius) & (ves.tcpa > 0) & (ves.tcpa < self.horizon)
        return risky, position.unsqueeze(1) + world(ves.offset), world(ves.velocity(speed)), radius, ves.tcpa

    def _replan(self, i: int, position: np.ndarray, heading: float, carrot: np.ndarray,
                capsules: list[Polygon]) -> np.ndarray | None:
        """A new plan for boat ``i`` at ``position`` with ``capsules`` as obstacles (None: none found).

        The plan starts from ``carrot``, the boat's pursuit point on its present plan (which keeps
        the full margin from the obstacles), unless a capsule covers it: a plan from the boat's
        own position, where it may be closer to an obstacle than the margin, would halve the margin
        of the whole new plan (``planned_path``) and the tracker would cut its corners into the
        obstacles. A plan whose pursuit point lies more than ``max_turn_deg`` off the boat's
        heading (a U-turn the turning circle may not fit in) is refused."""
        m, d = int(self.map_index()[i]), int(self.direction()[i])
        sc = self.scenarios[m]
        goal = sc.goal if d == 0 else sc.start
        shapes = [shapely.Polygon(c.vertices).buffer(self.plan_margin) for c in capsules]
        if not capsules:  # (they keep clear of the boat and its goal: ``track_capsules``)
            return None
        on_plan = not any(shape.intersects(shapely.Point(tuple(carrot))) for shape in shapes)
        start = carrot if on_plan else position
        grown = dataclasses.replace(sc, start=tuple(map(float, start)), goal=goal, vessels=(), current=None,
                                    obstacles=sc.obstacles + tuple(capsules))
        try:
            path = planned_path(grown, self.plan_margin)
        except NoPathError:
            return None
        path = np.concatenate((position[None], path)) if on_plan else path
        aim = np.asarray(shapely.LineString(path).interpolate(self.lookahead).coords[0]) - position
        off = (math.atan2(aim[1], aim[0]) - heading + math.pi) % (2 * math.pi) - math.pi
        return path if abs(off) <= self.max_turn else None

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        position = td.get("position").reshape(-1, 2)
        n = position.shape[0]
        heading, speed = td.get("heading").reshape(n), td.get("speed").reshape(n)
        step = td.get("step_count").reshape(n)
        if self._replanned is None or self._replanned.shape[0] != n:
            self._replanned = torch.zeros(n, dtype=torch.bool, device=position.device)
            self._last = torch.full((n,), -self.replan_every, dtype=torch.long, device=position.device)
            self._own_paths = [None] * n
            self._blocked = torch.zeros(n, dtype=torch.bool, device=position.device)
        fresh = step == 0  # a new episode: back to the map's plan
        self._replanned = self._replanned & ~fresh
        self._blocked = self._blocked & ~fresh
        self._last = torch.where(fresh, -self.replan_every, self._last)
        slow = None
        if self.k_vessels:
            risky, q, v, radius, tcpa = self._risky(td, position, heading, speed)
            due = risky.any(-1) & (step - self._last >= self.replan_every)
            boats = due.nonzero().flatten().tolist()
            if boats:
                changed = False
                q, v, radius, tcpa, risky_np = (x.detach().cpu().numpy() for x in (q, v, radius, tcpa, risky))
                p = position.detach().cpu().numpy()
                carrots = self.target_points(position).detach().cpu().numpy()
                for i in boats:  # graph searches: sequential by nature, only boats at risk
                    m, d = int(self.map_index()[i]), int(self.direction()[i])
                    goal = np.asarray(self.scenarios[m].goal if d == 0 else self.scenarios[m].start)
                    capsules = [c for j in np.flatnonzero(risky_np[i]) for c in track_capsules(
                        q[i, j], v[i, j], min(tcpa[i, j] + self.slack, self.horizon), float(radius[i, j]),
                        (p[i], goal), 2 * self.plan_margin)]
                    path = self._replan(i, p[i], float(heading[i]), carrots[i], capsules)
                    self.n_replans += 1
                    self._blocked[i] = path is None
                    if path is not None:
                        self._own_paths[i] = path
                        self._replanned[i] = True
                        changed = True
                self._last[due] = step[due]
                if changed:
                    paths = [x if x is not None else self._static_path(int(self.map_index()[i]),
                                                                     int(self.direction()[i]))
                             for i, x in enumerate(self._own_paths)]
                    self._own = Routes(paths).to(position.device)
            slow = risky.any(-1) & self._blocked
        td = super().forward(td)
        if slow is not None and bool(slow.any()):
            # no acceptable plan round the vessel: keep the plan, at the lowest speed (let it pass)
            lim = self.limits
            action = td.get(self.out_keys[0])
            brake = ((lim.min_speed - speed) / (lim.max_acceleration * lim.dt)).clamp(-1.0, 1.0)
            action = action.clone()
            action[..., 1] = torch.where(slow, brake, action[..., 1])
            td.set(self.out_keys[0], action)
        return td
