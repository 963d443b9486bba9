"""Velocity-obstacle (VO) planner: sampled commands, rejected inside the obstacles' velocity obstacles.

The velocity obstacle of a moving disk (Fiorini & Shiller, "Motion planning in dynamic
environments using velocity obstacles", IJRR 17(7), 1998) is the set of the boat's velocities
that bring it into the disk within a time horizon, the others holding theirs. Reciprocal VO
(van den Berg, Lin & Manocha, "Reciprocal velocity obstacles for real-time multi-agent
navigation", ICRA 2008) shares the avoidance between agents that all run it; our vessels do not
run it (``constant`` and ``route`` vessels ignore the boat, ``give_way`` ones keep the
COLREGs), so the boat takes the whole avoidance: plain VO. The sampling and the fallback when
no candidate is admissible (the one with the longest time to collision) follow RVO2's practice.

:class:`VelocityObstaclePolicy` reads ``USVEnv``'s observation (obstacle and vessel slots, the
edges, the goal features: with ``guidance="route"`` these point along the planned route of
``usv_torchrl.planning.route``) and, batched over boats, candidates, obstacles and vessels:

1. **Candidates** (a dynamic window, Fox, Burgard & Thrun 1997): ``n_headings`` headings in the
   boat frame spread over the heading changes reachable in one step (the angular velocity
   ``omega +- max_angular_acceleration * dt`` within ``+-max_angular_velocity``, times ``dt``,
   at most ``max_heading_change``), times ``n_speeds`` speeds spread over those reachable in one
   step (``speed +- max_acceleration * dt`` within ``[min_speed, max_speed]``). The command is
   chosen again every step, so a turn wider than one step's is taken over several.
2. **Time to collision** of each candidate velocity ``u``, held straight:

   * with each valid vessel slot: the first ``t >= 0`` with ``|r + (w_vessel - u) t| <=
     reach + vessel_margin`` (``r`` its offset, ``w_vessel`` its velocity through the boat's
     water, from the slot's relative velocity; ``reach`` is its hull plus the map's safety
     radius, recovered from the slot's CPA clearance);
   * with each valid obstacle slot and each edge of the water: the time to reach, at the
     approach rate ``u . n``, the tangent line at the nearest surface point (``n`` toward it)
     less ``static_margin``. For a convex obstacle the tangent half-plane holds it, so this
     is conservative.
3. **Selection.** A candidate is admissible when no vessel is hit within ``vessel_horizon`` and
   nothing static within ``static_horizon``; the admissible one closest to the preferred
   velocity (``max_speed`` toward the goal features) wins. With none admissible, the one with
   the one clear of the static obstacles with the longest time to collision with a vessel (an
   obstacle ahead is a certain hit, a vessel's is predicted at constant velocities), and failing
   that the one with the smallest ``vessel_horizon / t_v + static_horizon / t_s``.
   ``colregs_weight > 0`` (``checkpoint=vo_colregs``) adds ``colregs_weight * turn / window``
   to turns to port (``turn > 0``; ``window`` is one step's largest turn) while a vessel of a
   head-on (rule 14) or crossing (rule 15, either role; rule 17(c) forbids the stand-on vessel a
   port turn too) encounter, classified from the slot (``usv_torchrl.envs.colregs``), has its
   CPA ahead within ``vessel_horizon`` and inside ``reach + vessel_margin + colregs_band``: the
   boat prefers the starboard side of its velocity obstacle and, the band being wider than the
   velocity obstacle, does not turn back to port before the CPA.
4. **Control.** The dead-beat PD of the other baselines turns to the chosen heading (the action
   sets the angular acceleration) and a dead-beat throttle sets the chosen speed.

What it knows: the observation only (the ``k`` nearest obstacles as nearest points, the
``k_vessels`` nearest vessels as relative position and velocity, like an AIS / radar picture),
so a vessel outside the slots is unseen and the velocity obstacle of a turning vessel is that of
its present velocity.
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from usv_torchrl.controllers.observation import flow_sensor, observation_size, vessel_slots
from usv_torchrl.envs.colregs import Encounter
from usv_torchrl.envs.geometry import dot2
from usv_torchrl.envs.kinematics import KinematicLimits
from usv_torchrl.envs.usv_env import OBSERVATION_FIELDS, OBSTACLE_FIELDS, USVEnv, USVEnvConfig

__all__ = ["VelocityObstaclePolicy", "disk_time_to_collision", "plane_time_to_collision"]

_N_OWN, _N_OBS = len(OBSERVATION_FIELDS), len(OBSTACLE_FIELDS)
_EPS = 1e-9


def disk_time_to_collision(offset: torch.Tensor, relative_velocity: torch.Tensor, radius: torch.Tensor) -> torch.Tensor:
    """First ``t >= 0`` with ``|offset + relative_velocity t| <= radius`` (inf: never), broadcast.

    Already inside: 0 if closing in (``offset . relative_velocity < 0``), else inf (moving out is
    what the boat should do, so it does not count as a collision).
    """
    a = dot2(relative_velocity, relative_velocity)
    b = dot2(offset, relative_velocity)
    c = dot2(offset, offset) - radius * radius
    disc = b * b - a * c
    t = (-b - disc.clamp_min(0.0).sqrt()) / a.clamp_min(_EPS)
    hit = (disc >= 0) & (b < 0) & (a > _EPS)
    t = torch.where(hit, t.clamp_min(0.0), math.inf)
    return torch.where(c <= 0, torch.where(b < 0, 0.0, math.inf), t)


def plane_time_to_collision(offset: torch.Tensor, distance: torch.Tensor, velocity: torch.Tensor,
                             margin: float) -> torch.Tensor:
    """Time for ``velocity [*B, C, 2]`` to reach the tangent line through the nearest surface point
    ``offset [*B, R, 2]`` (``distance [*B, R]`` away) less ``margin``: ``[*B, C, R]`` (inf: never)."""
    normal = offset / offset.norm(dim=-1, keepdim=True).clamp_min(_EPS)
    rate = dot2(velocity.unsqueeze(-2), normal.unsqueeze(-3))  # [*B, C, R]
    gap = (distance - margin).unsqueeze(-2)
    return torch.where(rate > _EPS, (gap / rate.clamp_min(_EPS)).clamp_min(0.0), math.inf)


class VelocityObstaclePolicy(TensorDictModuleBase):
    """Batched VO planner: ``"observation"`` -> ``"action" [*B, 2]`` in ``[-1, 1]`` (module docstring).

    Args:
        k, k_vessels: the env's obstacle and vessel slots (``env.k``, ``env.k_vessels``).
        obs_scale: the env's ``obs_scale``.
        limits: the env's kinematic limits.
        observe_current: whether the observation ends with the flow sensor.
        current_aware: judge each candidate by its velocity over ground, the candidate's through the
            water plus the flow sensor's current (needs ``observe_current``): its time to the
            static obstacles and its distance to the preferred velocity over ground, so the boat
            crabs against a cross-current. False (``vo``): the water velocity, the current ignored.
        n_headings, n_speeds: the candidate grid.
        vessel_horizon, static_horizon: how far ahead (s) a candidate must be free of vessels /
            of obstacles and edges.
        vessel_margin: clearance kept from a vessel's hull beyond the map's safety radius (m); the
            COLREG metrics count a near miss below 1 m (``EncounterRules.safety_domain``).
        static_margin: clearance kept from obstacles and edges (m).
        colregs_weight: the port-turn cost in head-on and crossing encounters (0: plain VO).
        colregs_band: how far beyond ``reach + vessel_margin`` a CPA still forbids port turns (m).
    """

    in_keys = ["observation"]
    out_keys = ["action"]

    def __init__(
        self, k: int, k_vessels: int, obs_scale: float = 10.0, limits: KinematicLimits | None = None, *,
        observe_current: bool = False, n_headings: int = 21, n_speeds: int = 4,
        vessel_horizon: float = 8.0, static_horizon: float = 4.0, vessel_margin: float = 1.0,
        static_margin: float = 0.1, colregs_weight: float = 0.0, colregs_band: float = 2.0,
        current_aware: bool = False,
    ) -> None:
        super().__init__()
        if not isinstance(current_aware, bool):
            raise ValueError(f"current_aware must be true or false, got {current_aware!r}")
        if current_aware and not observe_current:
            raise ValueError("current_aware needs the flow sensor in the observation (env.observe_current=true)")
        self.current_aware = current_aware
        for name, value in (("k", k), ("k_vessels", k_vessels)):
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= 0):
                raise ValueError(f"{name} must be a non-negative int, got {value!r}")
        if not (isinstance(n_headings, int) and n_headings >= 1 and isinstance(n_speeds, int) and n_speeds >= 1):
            raise ValueError(f"n_headings and n_speeds must be ints >= 1, got {n_headings!r}, {n_speeds!r}")
        for name, value in (("obs_scale", obs_scale), ("vessel_horizon", vessel_horizon),
                            ("static_horizon", static_horizon)):
            if not value > 0:
                raise ValueError(f"{name} must be > 0, got {value!r}")
        for name, value in (("vessel_margin", vessel_margin), ("static_margin", static_margin),
                            ("colregs_weight", colregs_weight), ("colregs_band", colregs_band)):
            if not value >= 0:
                raise ValueError(f"{name} must be >= 0, got {value!r}")
        self.k, self.k_vessels, self.obs_scale = k, k_vessels, float(obs_scale)
        self.limits = limits if limits is not None else USVEnvConfig().kinematics
        self.observation_dim = observation_size(k, k_vessels, observe_current)
        self.n_headings, self.n_speeds = n_headings, n_speeds
        self.vessel_horizon, self.static_horizon = float(vessel_horizon), float(static_horizon)
        self.vessel_margin, self.static_margin = float(vessel_margin), float(static_margin)
        self.colregs_weight, self.colregs_band = float(colregs_weight), float(colregs_band)
        lim = self.limits
        #: the largest heading change of one step (the COLREG cost's unit)
        self.window = min(lim.max_angular_velocity * lim.dt, lim.max_heading_change)

    @classmethod
    def from_env(cls, env: USVEnv, **params) -> "VelocityObstaclePolicy":
        """A planner for ``env``'s observation layout and limits."""
        return cls(env.k, env.k_vessels, env.config.obs_scale, env.limits,
                   observe_current=env.config.observe_current, **params).to(env.device)

    def candidates(self, speed: torch.Tensor, omega: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(heading [*B, C], speed [*B, C], velocity [*B, C, 2])`` of the candidates (boat frame)
        for boats at ``speed`` and angular velocity ``omega`` (``[*B]``): the dynamic window."""
        lim = self.limits

        def spread(lo, hi, n):  # n values from lo to hi, [*B, n]
            frac = torch.linspace(0.0, 1.0, n, device=lo.device, dtype=lo.dtype) if n > 1 \
                else torch.full((1,), 0.5, device=lo.device, dtype=lo.dtype)
            return lo.unsqueeze(-1) + (hi - lo).unsqueeze(-1) * frac

        v_lo = (speed - lim.max_acceleration * lim.dt).clamp(lim.min_speed, lim.max_speed)
        v_hi = (speed + lim.max_acceleration * lim.dt).clamp(lim.min_speed, lim.max_speed)
        w, turn = lim.max_angular_velocity, lim.max_angular_acceleration * lim.dt
        h_lo = ((omega - turn).clamp(-w, w) * lim.dt).clamp(-lim.max_heading_change, lim.max_heading_change)
        h_hi = ((omega + turn).clamp(-w, w) * lim.dt).clamp(-lim.max_heading_change, lim.max_heading_change)
        speeds = spread(v_lo, v_hi, self.n_speeds)  # [*B, S]
        headings = spread(h_lo, h_hi, self.n_headings)  # [*B, H]
        heading = headings.repeat_interleave(self.n_speeds, dim=-1)  # [*B, C] (C = H S), speeds inner
        cand_speed = speeds.repeat(*([1] * (speeds.dim() - 1)), self.n_headings)
        velocity = cand_speed.unsqueeze(-1) * torch.stack((heading.cos(), heading.sin()), -1)
        return heading, cand_speed, velocity

    def evaluate(self, obs: torch.Tensor) -> dict[str, torch.Tensor]:
        """The candidates and what the planner knows of them (the pieces :meth:`choose` combines):
        ``heading``, ``speed``, ``velocity`` (boat frame, ``[*B, C]`` / ``[*B, C, 2]``), ``t_static``
        ``[*B, C]``, ``t_vessel_slots [*B, C, K]`` (inf for an empty slot), ``cost`` (distance to the
        preferred velocity over ``max_speed``), ``own_speed [*B]``, the ``slots`` (``VesselSlots``;
        ``None`` without vessel slots) and the static ``planes`` (nearest points ``[*B, R, 2]``, their
        distances and validity ``[*B, R]``)."""
        if obs.shape[-1] != self.observation_dim:
            raise ValueError(f"observation has {obs.shape[-1]} features, expected {self.observation_dim} "
                             f"(k={self.k}, k_vessels={self.k_vessels})")
        s, lim = self.obs_scale, self.limits
        speed = obs[..., 0] * lim.max_speed
        goal = obs[..., 2:4] * s
        heading, cand_speed, velocity = self.candidates(speed, obs[..., 1] * lim.max_angular_velocity)
        # the obstacles and the goal see the velocity over ground; the vessels' test needs no change
        # (VesselSlots.velocity is through the boat's water, so the current cancels in w - u)
        ground = velocity + flow_sensor(obs, lim.max_speed).unsqueeze(-2) if self.current_aware else velocity

        # static: obstacle slots and the four edges, as tangent half-planes
        edges = obs[..., 7:15].unflatten(-1, (4, 2)) * s
        slots = obs[..., _N_OWN: _N_OWN + _N_OBS * self.k].unflatten(-1, (self.k, _N_OBS))
        off = torch.cat((slots[..., :2] * s, edges), -2)
        dist = torch.cat((slots[..., 2] * s, edges.norm(dim=-1)), -1)
        valid = torch.cat((slots[..., 3] > 0.5, torch.ones_like(edges[..., 0], dtype=torch.bool)), -1)
        t_static = plane_time_to_collision(off, dist, ground, self.static_margin)
        t_static = torch.where(valid.unsqueeze(-2), t_static, math.inf).amin(-1)  # [*B, C]

        ves = None
        t_slots = cand_speed.new_full((*cand_speed.shape, 0), math.inf)
        if self.k_vessels:
            ves = vessel_slots(obs, self.k, self.k_vessels, s, lim.max_speed)
            w = ves.velocity(speed)  # [*B, K, 2]
            radius = ves.reach + self.vessel_margin
            rel = w.unsqueeze(-3) - velocity.unsqueeze(-2)  # [*B, C, K, 2]
            t_slots = disk_time_to_collision(ves.offset.unsqueeze(-3), rel, radius.unsqueeze(-2))
            t_slots = torch.where(ves.valid.unsqueeze(-2), t_slots, math.inf)

        preferred = lim.max_speed * goal / goal.norm(dim=-1, keepdim=True).clamp_min(_EPS)
        cost = (ground - preferred.unsqueeze(-2)).norm(dim=-1) / lim.max_speed
        return dict(heading=heading, speed=cand_speed, velocity=velocity, t_static=t_static,
                    t_vessel_slots=t_slots, cost=cost, own_speed=speed, slots=ves, planes=(off, dist, valid))

    def select(self, cost: torch.Tensor, t_vessel: torch.Tensor, t_static: torch.Tensor,
               preferred_ok: torch.Tensor | None = None, other_cost: torch.Tensor | None = None,
               ) -> tuple[torch.Tensor, torch.Tensor]:
        """``(best [*B, 1], admissible [*B, C])``: the candidate the tiers choose (see the module
        docstring). ``preferred_ok [*B, C]`` (optional) puts the admissible candidates it marks
        ahead of the other admissible ones, which are ranked by ``other_cost`` (default ``cost``)."""
        static_ok = t_static >= self.static_horizon
        admissible = (t_vessel >= self.vessel_horizon) & static_ok
        vessel_urgency = self.vessel_horizon / t_vessel.clamp_min(_EPS)
        # Tiers: admissible by cost; then clear of the static obstacles, by the vessels' time to
        # collision (an obstacle ahead is a certain hit, a vessel's is predicted at constant
        # velocities); then the rest by both times to collision.
        other = cost if other_cost is None else other_cost
        first = cost if preferred_ok is None else torch.where(preferred_ok, cost, 1e2 + other)
        score = torch.where(admissible, first, torch.where(
            static_ok, 1e3 + vessel_urgency + 1e-3 * cost,
            1e6 + vessel_urgency + self.static_horizon / t_static.clamp_min(_EPS) + 1e-3 * cost))
        return score.argmin(-1, keepdim=True), admissible

    def choose(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(heading [*B], speed [*B], admissible [*B])``: the chosen command (boat frame) and
        whether any candidate was admissible."""
        e = self.evaluate(obs)
        heading, cand_speed = e["heading"], e["speed"]
        penalty = torch.zeros_like(cand_speed)
        ves = e["slots"]
        if ves is not None and self.colregs_weight:
            radius = ves.reach + self.vessel_margin
            roles = ves.roles(e["own_speed"])
            # (a band wider than the VO's: once the boat has turned clear, the CPA it made must not
            # be undone by a turn back to port before the vessel has passed)
            closing = (ves.valid & (ves.tcpa > 0) & (ves.tcpa < self.vessel_horizon)
                       & (ves.dcpa < radius + self.colregs_band))
            # rules 14, 15, 17(c): no alteration to port for a vessel ahead or crossing, until its CPA
            no_port = closing & ((roles == int(Encounter.HEAD_ON)) | (roles == int(Encounter.CROSSING_GIVE_WAY))
                                 | (roles == int(Encounter.CROSSING_STAND_ON)))
            penalty = torch.where(no_port.any(-1, keepdim=True),
                                  self.colregs_weight * heading.clamp_min(0.0) / self.window, 0.0)
        t_vessel = e["t_vessel_slots"].amin(-1) if self.k_vessels else torch.full_like(cand_speed, math.inf)
        best, admissible = self.select(e["cost"] + penalty, t_vessel, e["t_static"])
        chosen_heading = heading.gather(-1, best).squeeze(-1)
        return chosen_heading, cand_speed.gather(-1, best).squeeze(-1), admissible.any(-1)

    def command(self, obs: torch.Tensor, heading: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
        """The action ``[*B, 2]`` that turns to ``heading`` (boat frame, within one step's window)
        and sets ``speed``: the dead-beat PD and throttle."""
        lim = self.limits
        omega = obs[..., 1] * lim.max_angular_velocity
        wanted = heading / lim.dt  # within the window: reached in one step
        steer = (wanted - omega) / (lim.max_angular_acceleration * lim.dt)
        throttle = (speed - obs[..., 0] * lim.max_speed) / (lim.max_acceleration * lim.dt)
        return torch.stack((steer, throttle), -1).clamp(-1.0, 1.0)

    def actions(self, obs: torch.Tensor) -> torch.Tensor:
        """The action ``[*B, 2]`` for observations ``[*B, D]``."""
        heading, speed, _ = self.choose(obs)
        return self.command(obs, heading, speed)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict.set("action", self.actions(tensordict.get("observation")))
        return tensordict
