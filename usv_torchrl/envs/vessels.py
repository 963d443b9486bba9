"""Other ships, batched: per-map vessel tables, their motion, the swept collision, CPA / TCPA.

Every boat of ``USVEnv`` sails among its own copy of its map's vessels (they start over when the
boat's episode does), so vessel states are ``[N, V, ...]`` tensors and one step moves all of them
with no Python loop over boats or vessels. Maps with fewer vessels than ``V`` are padded with
vessels that are never valid (masked out of collisions and observations).

Motion (``advance``): a vessel moves ``speed * dt`` along its course each step. A ``constant``
vessel keeps its course. A ``route`` vessel's course points at its next waypoint; a step that
would reach the waypoint ends on it (the step is shorter: motion within a step stays one straight
segment, which the swept collision test assumes), the next waypoint becomes the target, and after
the last one the vessel keeps the course of its last leg. Vessels are not carried by the current
(their autopilots hold course over ground) and do not see obstacles or the boat.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import torch

from usv_torchrl.scenario import Scenario


@dataclass
class VesselTensors:
    """The vessels of every map (pool rows ``M``), padded to ``V`` vessels and ``W`` waypoints."""

    start: torch.Tensor  # [M, V, 2]
    heading: torch.Tensor  # [M, V] initial course (rad); a route vessel's is set from its first waypoint
    speed: torch.Tensor  # [M, V]
    radius: torch.Tensor  # [M, V]
    is_route: torch.Tensor  # [M, V] bool
    waypoints: torch.Tensor  # [M, V, W, 2]
    n_waypoints: torch.Tensor  # [M, V] long
    valid: torch.Tensor  # [M, V] bool
    has_routes: bool = True  # whether any vessel is a route vessel (False: the route logic is skipped)

    _TENSORS = ("start", "heading", "speed", "radius", "is_route", "waypoints", "n_waypoints", "valid")

    @property
    def n_vessels(self) -> int:
        return self.start.shape[1]

    @classmethod
    def from_scenarios(cls, scenarios: Sequence[Scenario], device: torch.device | str = "cpu") -> VesselTensors:
        m = len(scenarios)
        v = max((len(s.vessels) for s in scenarios), default=0)
        w = max((len(x.waypoints) for s in scenarios for x in s.vessels), default=0)
        w = max(w, 1)  # a gather needs one slot
        t = cls(
            start=torch.zeros(m, v, 2), heading=torch.zeros(m, v), speed=torch.zeros(m, v), radius=torch.zeros(m, v),
            is_route=torch.zeros(m, v, dtype=torch.bool), waypoints=torch.zeros(m, v, w, 2),
            n_waypoints=torch.zeros(m, v, dtype=torch.long), valid=torch.zeros(m, v, dtype=torch.bool),
        )
        for i, s in enumerate(scenarios):
            for j, x in enumerate(s.vessels):
                t.start[i, j] = torch.tensor(x.start)
                t.heading[i, j] = math.radians(x.heading_deg) if x.heading_deg is not None else 0.0
                t.speed[i, j], t.radius[i, j] = x.speed, x.radius
                t.is_route[i, j] = x.behaviour == "route"
                if x.waypoints:
                    t.waypoints[i, j, : len(x.waypoints)] = torch.tensor(x.waypoints)
                t.n_waypoints[i, j] = len(x.waypoints)
                t.valid[i, j] = True
        return cls(**{k: getattr(t, k).to(device) for k in cls._TENSORS}, has_routes=bool(t.is_route.any()))

    def select(self, index: torch.Tensor) -> VesselTensors:
        """Rows ``index`` of the leading dimension: ``pool.select(map_index)`` gives one row per boat,
        and selecting from that, a subset of boats."""
        return VesselTensors(**{k: getattr(self, k)[index] for k in self._TENSORS}, has_routes=self.has_routes)

    def initial_state(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(position, heading, waypoint index)`` at the start of an episode."""
        waypoint = torch.zeros_like(self.n_waypoints)
        return self.start.clone(), aim(self, self.start, self.heading, waypoint), waypoint

    def velocity(self, heading: torch.Tensor) -> torch.Tensor:
        """Velocity over ground ``[..., V, 2]`` (padding: 0)."""
        speed = torch.where(self.valid, self.speed, 0.0)
        return speed.unsqueeze(-1) * torch.stack((heading.cos(), heading.sin()), dim=-1)


def _target(tables: VesselTensors, waypoint: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The next waypoint ``[..., V, 2]`` and whether the vessel has one ``[..., V]``."""
    has_target = tables.is_route & (waypoint < tables.n_waypoints)
    w = tables.waypoints.shape[-2]
    idx = waypoint.clamp(max=w - 1)[..., None, None].expand(*waypoint.shape, 1, 2)
    return tables.waypoints.gather(-2, idx).squeeze(-2), has_target


def aim(tables: VesselTensors, position: torch.Tensor, heading: torch.Tensor, waypoint: torch.Tensor) -> torch.Tensor:
    """The course of each vessel: at its next waypoint (route vessels with one left), else ``heading``."""
    if not tables.has_routes:
        return heading
    target, has_target = _target(tables, waypoint)
    to_target = target - position
    bearing = torch.atan2(to_target[..., 1], to_target[..., 0])
    return torch.where(has_target, bearing, heading)


def advance(
    tables: VesselTensors, position: torch.Tensor, heading: torch.Tensor, waypoint: torch.Tensor, dt: float
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """One step of every vessel: ``(position, heading, waypoint)`` after it (see the module docstring)."""
    step = tables.speed * dt
    moved = position + step.unsqueeze(-1) * torch.stack((heading.cos(), heading.sin()), dim=-1)
    if not tables.has_routes:
        return moved, heading, waypoint
    target, has_target = _target(tables, waypoint)
    arrive = has_target & ((target - position).norm(dim=-1) <= step)
    position = torch.where(arrive.unsqueeze(-1), target, moved)
    waypoint = waypoint + arrive.long()
    return position, aim(tables, position, heading, waypoint), waypoint


def swept_vessel_hits(
    p0: torch.Tensor, p1: torch.Tensor, q0: torch.Tensor, q1: torch.Tensor, reach: torch.Tensor
) -> torch.Tensor:
    """Whether each boat comes within ``reach [N, V]`` of a vessel during the step: ``[N, V]`` bool.

    Both move on straight segments over the step (boat ``p0 -> p1 [N, 2]``, vessels ``q0 -> q1
    [N, V, 2]``), so in the vessel's frame the boat moves on the straight segment from ``p0 - q0``
    to ``p1 - q1``: the closest approach over the step is that segment's distance to the origin.
    A head-on pass that crosses between two steps is caught (both end points are far apart).
    """
    r0 = p0.unsqueeze(-2) - q0
    d = (p1.unsqueeze(-2) - q1) - r0
    # the segment's point nearest the origin, r0 + t d, compared squared (no square root)
    t = (-(r0 * d).sum(-1) / (d * d).sum(-1).clamp_min(1e-12)).clamp(0.0, 1.0)
    nearest = r0 + t.unsqueeze(-1) * d
    return (nearest * nearest).sum(-1) <= reach * reach


def closest_approach(relative_position: torch.Tensor, relative_velocity: torch.Tensor):
    """Distance at the closest point of approach (CPA) and the time to it (TCPA), ``[...]`` each.

    ``relative_position`` is the other ship's position minus one's own, ``relative_velocity`` its
    velocity minus one's own (both ``[..., 2]``), held constant. ``TCPA = -r.w / |w|^2``, clamped to
    >= 0 (a ship already past its CPA has it now: TCPA 0, CPA the present distance; so has one with
    no relative motion), and ``CPA = |r + w TCPA|``.
    """
    r, w = relative_position, relative_velocity
    w2 = (w * w).sum(-1)
    tcpa = torch.where(w2 > 0, -(r * w).sum(-1) / w2.clamp_min(1e-12), 0.0).clamp_min(0.0)
    dcpa = (r + tcpa.unsqueeze(-1) * w).norm(dim=-1)
    return dcpa, tcpa
