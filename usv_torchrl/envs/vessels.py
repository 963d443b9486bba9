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
(their autopilots hold course over ground) and do not see obstacles.

A ``give_way`` vessel keeps the COLREGs itself with respect to the boat (``give_way_course``):
each step it first turns toward its wanted course by at most ``GIVE_WAY_TURN_RATE_DEG`` per
second, then moves along its new heading (one straight segment, as above). Its wanted course is
its base course (``heading_deg``) less ``GIVE_WAY_ALTERATION_DEG`` (a turn to starboard) while
giving way is required, else the base course (it stands on, or returns to its course once clear).
Giving way is required when, were it to sail its base course from where it is now, the boat at
its present velocity would come within ``radius + GIVE_WAY_DOMAIN`` of it (CPA) within
``GIVE_WAY_HORIZON`` seconds while within ``GIVE_WAY_RANGE`` (hull clearance), and the encounter
(``usv_torchrl.envs.colregs``, the boat seen from the vessel's bow at its base course) makes the
vessel the give-way vessel of a crossing (the boat on its starboard side) or one of a head-on
pair. Judging the risk on the base course rather than the present one makes the rule stateless
(no hysteresis state per vessel): the vessel keeps its alteration until its own course would be
safe again. Other encounters (the boat on its port side, overtaking, overtaken) leave it on its
course: it stands on, and does not take rule 17(b)'s last-moment action.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import torch

from usv_torchrl.envs.colregs import Encounter, classify_encounter, encounter_angles
from usv_torchrl.envs.geometry import dot2
from usv_torchrl.scenario import Scenario

#: A give-way vessel's alteration to starboard from its base course (rule 16: "substantial action").
GIVE_WAY_ALTERATION_DEG = 45.0
#: How fast a give-way vessel turns (deg/s): a ship turns slower than the boat's 20 deg/s.
GIVE_WAY_TURN_RATE_DEG = 10.0
#: CPA clearance (m, beyond its hull) below which a give-way vessel sees a risk of collision
#: (the safety domain of the COLREG metrics, ``EncounterRules.safety_domain``).
GIVE_WAY_DOMAIN = 1.0
#: How far ahead in time (s) and in hull clearance (m) a give-way vessel looks.
GIVE_WAY_HORIZON = 15.0
GIVE_WAY_RANGE = 10.0


@dataclass
class VesselTensors:
    """The vessels of every map (pool rows ``M``), padded to ``V`` vessels and ``W`` waypoints."""

    start: torch.Tensor  # [M, V, 2]
    heading: torch.Tensor  # [M, V] initial course (rad); a route vessel's is set from its first waypoint
    speed: torch.Tensor  # [M, V]
    radius: torch.Tensor  # [M, V]
    is_route: torch.Tensor  # [M, V] bool
    is_give_way: torch.Tensor  # [M, V] bool
    waypoints: torch.Tensor  # [M, V, W, 2]
    n_waypoints: torch.Tensor  # [M, V] long
    valid: torch.Tensor  # [M, V] bool
    has_routes: bool = True  # whether any vessel is a route vessel (False: the route logic is skipped)
    has_give_way: bool = True  # whether any vessel is a give_way vessel (False: that logic is skipped)

    _TENSORS = ("start", "heading", "speed", "radius", "is_route", "is_give_way", "waypoints", "n_waypoints",
                "valid")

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
            is_route=torch.zeros(m, v, dtype=torch.bool), is_give_way=torch.zeros(m, v, dtype=torch.bool),
            waypoints=torch.zeros(m, v, w, 2),
            n_waypoints=torch.zeros(m, v, dtype=torch.long), valid=torch.zeros(m, v, dtype=torch.bool),
        )
        for i, s in enumerate(scenarios):
            for j, x in enumerate(s.vessels):
                t.start[i, j] = torch.tensor(x.start)
                t.heading[i, j] = math.radians(x.heading_deg) if x.heading_deg is not None else 0.0
                t.speed[i, j], t.radius[i, j] = x.speed, x.radius
                t.is_route[i, j] = x.behaviour == "route"
                t.is_give_way[i, j] = x.behaviour == "give_way"
                if x.waypoints:
                    t.waypoints[i, j, : len(x.waypoints)] = torch.tensor(x.waypoints)
                t.n_waypoints[i, j] = len(x.waypoints)
                t.valid[i, j] = True
        return cls(**{k: getattr(t, k).to(device) for k in cls._TENSORS}, has_routes=bool(t.is_route.any()),
                   has_give_way=bool(t.is_give_way.any()))

    def select(self, index: torch.Tensor) -> VesselTensors:
        """Rows ``index`` of the leading dimension: ``pool.select(map_index)`` gives one row per boat,
        and selecting from that, a subset of boats."""
        return VesselTensors(**{k: getattr(self, k)[index] for k in self._TENSORS}, has_routes=self.has_routes,
                             has_give_way=self.has_give_way)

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


def give_way_course(
    tables: VesselTensors, position: torch.Tensor, boat: tuple[torch.Tensor, torch.Tensor, torch.Tensor]
) -> tuple[torch.Tensor, torch.Tensor]:
    """The course ``[N, V]`` each vessel would steer by the give-way rule (module docstring), and
    whether it gives way ``[N, V]`` (only meaningful for ``give_way`` vessels).

    ``boat`` is ``(position [N, 2], heading [N], velocity over ground [N, 2])`` at the start of
    the step; ``position`` the vessels' ``[N, V, 2]``.
    """
    boat_position, boat_heading, boat_velocity = boat
    base = tables.heading
    base_velocity = tables.speed.unsqueeze(-1) * torch.stack((base.cos(), base.sin()), dim=-1)
    gives = give_way_duty(position, base, base_velocity, boat_position.unsqueeze(-2), boat_heading.unsqueeze(-1),
                          boat_velocity.unsqueeze(-2), tables.radius)
    return torch.where(gives, base - math.radians(GIVE_WAY_ALTERATION_DEG), base), gives


def give_way_duty(
    own_position: torch.Tensor, own_course: torch.Tensor, own_velocity: torch.Tensor,
    other_position: torch.Tensor, other_course: torch.Tensor, other_velocity: torch.Tensor, reach: torch.Tensor,
    domain: float = GIVE_WAY_DOMAIN, horizon: float = GIVE_WAY_HORIZON, detection_range: float = GIVE_WAY_RANGE,
) -> torch.Tensor:
    """Whether one must give way to the other (broadcast ``[...]``): a risk of collision (the CPA at
    the present velocities within ``reach + domain``, ahead within ``horizon``, the other within
    ``detection_range`` of hull clearance ``|offset| - reach``) in a rule 15 crossing with the other
    on one's starboard side, or a rule 14 head-on. Positions and velocities ``[..., 2]``, courses
    (rad) ``[...]``."""
    offset = other_position - own_position
    dcpa, tcpa = closest_approach(offset, other_velocity - own_velocity)
    risk = ((offset.norm(dim=-1) - reach <= detection_range) & (dcpa < reach + domain)
            & (tcpa > 0) & (tcpa <= horizon))
    role = classify_encounter(*encounter_angles(own_position, own_course, other_position, other_course))
    return risk & ((role == int(Encounter.CROSSING_GIVE_WAY)) | (role == int(Encounter.HEAD_ON)))


def advance(
    tables: VesselTensors, position: torch.Tensor, heading: torch.Tensor, waypoint: torch.Tensor, dt: float,
    boat: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """One step of every vessel: ``(position, heading, waypoint)`` after it (see the module docstring).

    ``boat`` (``(position [N, 2], heading [N], velocity over ground [N, 2])`` at the start of the
    step) is what ``give_way`` vessels react to; required when the tables have any.
    """
    if tables.has_give_way:
        if boat is None:
            raise ValueError("give_way vessels need the boat's state: pass boat=(position, heading, velocity)")
        wanted, _ = give_way_course(tables, position, boat)
        turn = math.radians(GIVE_WAY_TURN_RATE_DEG) * dt
        error = torch.remainder(wanted - heading + math.pi, 2 * math.pi) - math.pi
        turned = torch.remainder(heading + error.clamp(-turn, turn) + math.pi, 2 * math.pi) - math.pi
        heading = torch.where(tables.is_give_way, turned, heading)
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
    t = (-dot2(r0, d) / dot2(d, d).clamp_min(1e-12)).clamp(0.0, 1.0)
    nearest = r0 + t.unsqueeze(-1) * d
    return dot2(nearest, nearest) <= reach * reach


def closest_approach(relative_position: torch.Tensor, relative_velocity: torch.Tensor):
    """Distance at the closest point of approach (CPA) and the time to it (TCPA), ``[...]`` each.

    ``relative_position`` is the other ship's position minus one's own, ``relative_velocity`` its
    velocity minus one's own (both ``[..., 2]``), held constant. ``TCPA = -r.w / |w|^2``, clamped to
    >= 0 (a ship already past its CPA has it now: TCPA 0, CPA the present distance; so has one with
    no relative motion), and ``CPA = |r + w TCPA|``.
    """
    r, w = relative_position, relative_velocity
    w2 = dot2(w, w)
    tcpa = torch.where(w2 > 0, -dot2(r, w) / w2.clamp_min(1e-12), 0.0).clamp_min(0.0)
    dcpa = (r + tcpa.unsqueeze(-1) * w).norm(dim=-1)
    return dcpa, tcpa
