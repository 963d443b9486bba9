"""``vo_colregs``: the velocity-obstacle planner keeping rules 8 and 13-17, batched over boats and vessels.

:class:`ColregsVelocityObstaclePolicy` is :class:`~usv_torchrl.controllers.velocity_obstacle.VelocityObstaclePolicy`
(the same candidates, times to collision, tiers and control) with the boat's role in each
encounter on top, kept from the step the encounter begins until the vessel has passed. With no
encounter under way it is the plain VO, step for step.

* **Tracks.** The vessel slots are sorted by distance, so a slot is not a vessel. The planner
  keeps one track per slot in world coordinates (from the env's ``position`` and ``heading``) and
  matches each new slot to the track whose constant-velocity prediction lies within
  ``match_radius``; a matched slot inherits the track's role and the heading and speed the boat
  had when the encounter began. ``step_count == 0`` (a new episode) forgets the boat's tracks.
* **Beginning.** An encounter begins when a vessel without a role poses a risk of collision
  (rule 7): its CPA at the present velocities inside ``reach + vessel_margin`` with
  ``0 < TCPA <= risk_horizon``. Its role is ``usv_torchrl.envs.colregs.classify_encounter`` at
  that step. It lasts while the range closes (``0 < TCPA <= 2 risk_horizon``) with the CPA
  inside ``reach + vessel_margin + engage_band``; then the role is dropped and the route resumes.
* **Give way** (rule 14 head-on, rule 15 crossing with the vessel to starboard; rules 8 and 16):
  candidates that turn to port of the heading the encounter began with, or that would let the
  vessel pass on the wrong side (its relative motion must go round the boat counter-clockwise:
  ahead of it from starboard to port in a crossing, down its port side head-on), are ranked
  behind every compliant one. Among the compliant ones a heading short of
  ``min_alteration_deg`` to starboard of that heading costs ``alteration_weight`` per window
  (one step's largest turn) of shortfall, and a speed below the top speed its fraction: the boat
  makes one early, substantial alteration at full speed and holds it until the vessel has passed,
  rather than a succession of small ones.
* **Stand on** (rule 17, crossing with the vessel to port, or being overtaken): the boat holds
  the heading and speed it had when the encounter began (its own velocity obstacle for that
  vessel is not a reason to move) until action is permitted, when the risk remains with
  ``TCPA <= stand_on_action_time`` (17(a)(ii): the give-way vessel has not acted) or the vessel
  is within ``action_distance`` (17(b)). Then, in a crossing, it acts as a give-way vessel would
  (to starboard, never to port: 17(c)); overtaken, it keeps clear either way. While the boat
  keeps out of the way of another vessel (give way, head-on, overtaking) the hold is suspended,
  and the heading and speed it is left with are the ones to keep afterwards (the metrics read a
  multi-vessel conflict the same way, ``usv_torchrl.evaluation.encounters``).
* **Overtaking** (rule 13): plain VO, to either side.

Static obstacles keep precedence over every rule. In an encounter a candidate is compliant only if
its direction is clear of obstacles for ``static_horizon`` at full speed (a slow candidate looks
clear in any direction). With no compliant admissible candidate the others are ranked by the plain
VO's route cost, a turn to port of an encounter's heading adding one per window, and below them the
plain VO's tiers decide. Everything is one set of tensor operations over boats, slots and
candidates: no Python loop per boat or vessel.
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase

from usv_torchrl.controllers.velocity_obstacle import VelocityObstaclePolicy, plane_time_to_collision
from usv_torchrl.envs.colregs import Encounter, classify_encounter

__all__ = ["ColregsVelocityObstaclePolicy"]

_GIVE_WAY = (int(Encounter.HEAD_ON), int(Encounter.CROSSING_GIVE_WAY))
_STAND_ON = (int(Encounter.CROSSING_STAND_ON), int(Encounter.OVERTAKEN))


def _wrap(angle: torch.Tensor) -> torch.Tensor:
    return torch.remainder(angle + math.pi, 2 * math.pi) - math.pi


def _rotate(vec: torch.Tensor, cos: torch.Tensor, sin: torch.Tensor) -> torch.Tensor:
    """Boat frame -> world: ``vec [N, K, 2]`` by the headings' ``cos, sin [N]``."""
    c, s = cos[:, None], sin[:, None]
    return torch.stack((c * vec[..., 0] - s * vec[..., 1], s * vec[..., 0] + c * vec[..., 1]), -1)


class ColregsVelocityObstaclePolicy(VelocityObstaclePolicy):
    """The COLREG velocity-obstacle planner (module docstring); reads ``observation``, ``position``,
    ``heading`` and ``step_count``, writes ``action``. Batch ``[N]`` (one track table per boat).

    Args (beyond :class:`VelocityObstaclePolicy`'s):
        risk_horizon: the TCPA (s) within which a CPA inside the margin begins an encounter.
        engage_band: how far beyond ``reach + vessel_margin`` the CPA may lie while the encounter
            lasts (m): the give-way alteration opens the CPA, and must be held until the vessel passes.
        min_alteration_deg: the give-way alteration to starboard (rule 8(b): readily apparent).
        alteration_weight: the cost of one window (one step's largest turn) short of it.
        stand_on_action_time: the TCPA (s) from which a stand-on boat acts while the risk remains.
        action_distance: the hull clearance (m) from which a stand-on boat acts in any case.
        match_radius: how far a slot may lie from a track's prediction and still be that vessel (m).
    """

    in_keys = ["observation", "position", "heading", "step_count"]
    out_keys = ["action"]

    def __init__(
        self, k: int, k_vessels: int, obs_scale: float = 10.0, limits=None, *, observe_current: bool = False,
        vessel_margin: float = 1.3, risk_horizon: float = 15.0, engage_band: float = 8.0,
        min_alteration_deg: float = 30.0, alteration_weight: float = 4.0, stand_on_action_time: float = 9.0,
        action_distance: float = 2.5, match_radius: float = 0.6, **params,
    ) -> None:
        super().__init__(k, k_vessels, obs_scale, limits, observe_current=observe_current,
                         vessel_margin=vessel_margin, **params)
        for name, value in (("risk_horizon", risk_horizon), ("engage_band", engage_band),
                            ("min_alteration_deg", min_alteration_deg), ("alteration_weight", alteration_weight),
                            ("stand_on_action_time", stand_on_action_time), ("action_distance", action_distance),
                            ("match_radius", match_radius)):
            if not value > 0:
                raise ValueError(f"{name} must be > 0, got {value!r}")
        if not k_vessels:
            raise ValueError("ColregsVelocityObstaclePolicy needs vessel slots (k_vessels > 0)")
        self.risk_horizon, self.engage_band = float(risk_horizon), float(engage_band)
        self.min_alteration = math.radians(min_alteration_deg)
        self.alteration_weight = float(alteration_weight)
        self.stand_on_action_time, self.action_distance = float(stand_on_action_time), float(action_distance)
        self.match_radius = float(match_radius)
        self._tracks: dict[str, torch.Tensor] | None = None

    def _match(self, n: int, position_w: torch.Tensor, valid: torch.Tensor, new_episode: torch.Tensor):
        """``(matched [N, K], index [N, K])``: each slot's track from the last step, if any."""
        tr = self._tracks
        if tr is None or tr["position"].shape[0] != n:
            return torch.zeros_like(valid), torch.zeros_like(valid, dtype=torch.long)
        predicted = tr["position"] + tr["velocity"] * self.limits.dt  # [N, M, 2]
        gap = (position_w.unsqueeze(-2) - predicted.unsqueeze(-3)).norm(dim=-1)  # [N, K, M]
        gap = torch.where(tr["role"].unsqueeze(-2) > 0, gap, math.inf)
        best, index = gap.min(-1)
        return valid & (best < self.match_radius) & ~new_episode[:, None], index

    def plan(self, obs: torch.Tensor, position: torch.Tensor, heading: torch.Tensor,
             step_count: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(heading [N], speed [N])``: the chosen command (boat frame); updates the tracks."""
        if obs.dim() != 2:
            raise ValueError("ColregsVelocityObstaclePolicy runs on a batch [N, D], got observations "
                             f"{tuple(obs.shape)}")
        lim = self.limits
        e = self.evaluate(obs)
        ves, cand_heading, cand_speed, velocity = e["slots"], e["heading"], e["speed"], e["velocity"]
        n = obs.shape[0]
        psi, speed = heading.reshape(n), e["own_speed"]
        cos, sin = psi.cos(), psi.sin()
        w = ves.velocity(speed)  # [N, K, 2] through the water, boat frame
        position_w = position.reshape(n, 1, 2) + _rotate(ves.offset, cos, sin)
        velocity_w = _rotate(w, cos, sin)
        clearance = ves.offset.norm(dim=-1) - ves.reach

        # roles carried over from the matching track, or begun now
        matched, index = self._match(n, position_w, ves.valid, step_count.reshape(n) == 0)
        tr = self._tracks if self._tracks is not None and self._tracks["role"].shape == matched.shape else dict(
            role=torch.zeros_like(index), ref=psi[:, None].expand_as(clearance),
            speed=speed[:, None].expand_as(clearance), acting=torch.zeros_like(matched))

        def inherit(key, fresh):
            return torch.where(matched, tr[key].gather(1, index), fresh)

        role = inherit("role", torch.zeros_like(index))
        ref = inherit("ref", psi[:, None].expand_as(clearance))
        v0 = inherit("speed", speed[:, None].expand_as(clearance))
        acting = inherit("acting", torch.zeros_like(matched))
        margin = ves.reach + self.vessel_margin
        risk = ves.valid & (ves.dcpa < margin) & (ves.tcpa > 0) & (ves.tcpa <= self.risk_horizon)
        begins = risk & (role == 0)
        bearing = torch.rad2deg(torch.atan2(ves.offset[..., 1], ves.offset[..., 0]))
        course = torch.rad2deg(torch.atan2(w[..., 1], w[..., 0]))  # own course is 0 in the boat frame
        now_role = classify_encounter(bearing, course)
        role = torch.where(begins, now_role, role)
        ref = torch.where(begins, psi[:, None], ref)
        # (a boat getting under way holds the speed it is making for, not the rest it starts from)
        under_way = torch.where(step_count.reshape(n) < 2, lim.max_speed, speed)
        v0 = torch.where(begins, under_way[:, None], v0)
        lasts = (ves.valid & (ves.tcpa > 0) & (ves.tcpa <= 2 * self.risk_horizon)
                 & (ves.dcpa < margin + self.engage_band))
        role = torch.where(lasts, role, 0)
        give_way = (role == _GIVE_WAY[0]) | (role == _GIVE_WAY[1])
        stand_on = (role == _STAND_ON[0]) | (role == _STAND_ON[1])
        # 17(a)(ii) / 17(b): the stand-on boat may act (and then keeps acting until the vessel passes)
        acting = stand_on & (acting | (risk & (ves.tcpa <= self.stand_on_action_time))
                             | (clearance <= self.action_distance))
        holding = stand_on & ~acting
        # to starboard and round the right side: give way, and a crossing's stand-on boat once it acts
        sided = give_way | (acting & (role == int(Encounter.CROSSING_STAND_ON)))

        # each candidate against each slot (boat frame): the turn from the encounter's heading and
        # the sense in which the vessel's relative motion goes round the boat (> 0: counter-clockwise)
        turn = _wrap(psi[:, None, None] + cand_heading.unsqueeze(-1) - ref.unsqueeze(-2))  # [N, C, K]
        rel = w.unsqueeze(-3) - velocity.unsqueeze(-2)
        sense = ves.offset[..., 0].unsqueeze(-2) * rel[..., 1] - ves.offset[..., 1].unsqueeze(-2) * rel[..., 0]
        compliant = ~sided.unsqueeze(-2) | ((turn <= 0.0) & (sense > 0.0))
        compliant = compliant.all(-1)  # [N, C]
        # a rule's preference never steers toward an obstacle: in an encounter, the candidate's
        # direction must be clear for static_horizon at full speed (slowing down makes any
        # direction look clear)
        off, dist, valid = e["planes"]
        direction = velocity / cand_speed.clamp_min(1e-6).unsqueeze(-1) * lim.max_speed
        t_dir = plane_time_to_collision(off, dist, direction, self.static_margin)
        t_dir = torch.where(valid.unsqueeze(-2), t_dir, math.inf).amin(-1)
        engaged = (role > 0).any(-1, keepdim=True)  # with no encounter the planner is the plain VO
        compliant = compliant & ((t_dir >= self.static_horizon) | ~engaged)
        shortfall = (turn + self.min_alteration).clamp_min(0.0) / self.window
        cost = e["cost"] + self.alteration_weight * torch.where(give_way.unsqueeze(-2), shortfall, 0.0).amax(-1)
        # and at full speed: the alteration, not a slow-down, is the action the others can see
        cost = cost + torch.where(give_way.any(-1, keepdim=True), (lim.max_speed - cand_speed) / lim.max_speed, 0.0)

        # holding: the heading and speed of the beginning (the nearest such vessel's), not the route
        hold_any = holding.any(-1)
        nearest = torch.where(holding, ves.tcpa, math.inf).argmin(-1, keepdim=True)
        hold_ref, hold_speed = ref.gather(1, nearest), v0.gather(1, nearest)
        # (a change of speed costs as much as a turn of a window per 0.1 m/s: where an obstacle makes
        # the boat give up its heading it turns rather than crawls on, its speed kept)
        hold_cost = (_wrap(psi[:, None] + cand_heading - hold_ref).abs() / self.window
                     + (cand_speed - hold_speed).abs() / (0.1 * lim.max_speed))
        cost = torch.where((hold_any & ~give_way.any(-1) & ~acting.any(-1))[:, None], hold_cost, cost)
        # a vessel the boat stands on for is the give-way vessel's to avoid, until action is permitted
        t_vessel = torch.where(holding.unsqueeze(-2), math.inf, e["t_vessel_slots"]).amin(-1)
        # No compliant candidate clear of the obstacles: the rules' preferences (hold, alteration)
        # would steer into them, so the rest are ranked by the plain VO's route cost, with a turn to
        # port of an encounter's heading costing one per window
        fallback = e["cost"] + torch.where(sided.unsqueeze(-2), turn.clamp_min(0.0) / self.window, 0.0).amax(-1)
        best, _ = self.select(cost, t_vessel, e["t_static"], preferred_ok=compliant, other_cost=fallback)

        chosen_heading = cand_heading.gather(-1, best).squeeze(-1)
        chosen_speed = cand_speed.gather(-1, best).squeeze(-1)
        # while the boat keeps out of the way of one vessel its stand-on duty to another is
        # suspended; the course and speed to keep afterwards are those this step leaves it with
        busy = (give_way | (role == int(Encounter.OVERTAKING))).any(-1, keepdim=True) & holding
        ref = torch.where(busy, _wrap(psi + chosen_heading)[:, None], ref)
        v0 = torch.where(busy, chosen_speed[:, None], v0)
        self._tracks = dict(position=position_w, velocity=velocity_w, role=role, ref=ref, speed=v0,
                            acting=acting)
        return chosen_heading, chosen_speed

    def get_tracks(self) -> dict[str, torch.Tensor] | None:
        """The planner's state: each boat's tracks (``[N, K, ...]`` tensors), None before its first step."""
        return self._tracks

    def set_tracks(self, tracks: dict[str, torch.Tensor] | None) -> None:
        """Restore a state from :meth:`get_tracks` (of these boats, or rows indexed from it)."""
        self._tracks = tracks

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        obs = tensordict.get("observation")
        heading, speed = self.plan(obs, tensordict.get("position"), tensordict.get("heading"),
                                   tensordict.get("step_count"))
        tensordict.set("action", self.command(obs, heading, speed))
        return tensordict
