"""The duties of rules 14, 15 and 17, tracked online as the COLREG metrics judge them afterwards.

A planner that keeps the rules must know, at every step, which duties it has and against which
course: whether it must keep its course and speed (rule 17(a)(i)) and which ones, and from which
course it must not turn to port (rules 14, 15, 17(c)). The metrics
(``usv_torchrl.evaluation.encounters``, ``docs/metrics.md``) judge a whole episode afterwards,
and the COLREG planner's own encounter tracks (``usv_torchrl.controllers.colregs_vo``) begin,
end and suspend with thresholds of their own.
:class:`ColregsDuties` follows the metrics' definitions step by step, batched over boats and
vessels, from the state of the env it watches (the boat's and the vessels' positions and headings;
velocities are each state's last displacement over ``dt``, as the metrics take them; an episode's
first state, the boat at rest, takes the first step's, so it is judged with the boat full ahead on
its heading and judged again, in place, with the step it sailed once the next state is seen):

* an encounter with a vessel **begins** at the first step of a collision course (hull clearance
  at the CPA below ``safety_domain``, the vessel within ``detection_range``) with
  ``0 < TCPA <= escape_horizon``: where the metrics begin an escape (judged if no risk follows),
  at or before the risk (``TCPA <= risk_horizon``) where they begin it otherwise. Its role is
  fixed then (``usv_torchrl.envs.colregs.classify_encounter``), and so are the course and speed to
  keep, unless the role classified where the risk comes (the metrics' class) differs: that one is
  taken then, with that state's course and speed (the metrics take those of the risk's first step
  whatever the role; begun again there every time, the look-ahead planner kept fewer encounters
  compliant: 80.9 against 84.2% on the traffic maps its costs were chosen on, ``docs/baselines.md``);
* it is **passed** at the first step after which the clearance grows;
* a stand-on role (``crossing_stand_on``, ``overtaken``) must **hold** from the beginning until
  action is **permitted**, at the first step with the hull clearance within ``action_distance`` or a
  risk of collision (TCPA within ``risk_horizon``) with ``TCPA <= stand_on_action_time``;
* a step with a duty to keep out of the way (an encounter under way as ``head_on``,
  ``crossing_give_way`` or ``overtaking`` whose risk of collision has come: where the metrics begin
  it unless it is an escape) **suspends** the hold, and the course and speed to keep after it are
  those of the next step;
* from the beginning to the pass, a ``head_on``, ``crossing_give_way`` or ``crossing_stand_on``
  boat must **not turn to port** of the course it had at the beginning by 10 deg or more (the
  metrics' ``min_alteration_deg``; their ``port alteration``).

:meth:`ColregsDuties.passing` gives these courses per vessel; :meth:`ColregsDuties.hold` gives,
per boat, whether a hold is required now, the course and speed to keep, and for how many more
steps at most, predicted along the held line at constant velocities (the number of steps the boat
would sail before the first state at which action is permitted).
"""

from __future__ import annotations

import torch

from usv_torchrl.envs.colregs import Encounter, classify_encounter, encounter_angles
from usv_torchrl.envs.vessels import closest_approach

__all__ = ["ColregsDuties"]

_STAND_ON = (int(Encounter.CROSSING_STAND_ON), int(Encounter.OVERTAKEN))
_KEEP_OUT = (int(Encounter.HEAD_ON), int(Encounter.CROSSING_GIVE_WAY), int(Encounter.OVERTAKING))
_NO_PORT = (int(Encounter.HEAD_ON), int(Encounter.CROSSING_GIVE_WAY), int(Encounter.CROSSING_STAND_ON))


def _isin(role: torch.Tensor, roles: tuple[int, ...]) -> torch.Tensor:
    return torch.stack([role == r for r in roles]).any(0)


class ColregsDuties:
    """Each boat's duties in ``env`` (module docstring); call :meth:`update` once per step,
    with the env's state, before reading :meth:`hold`.

    The thresholds are the metrics' (``usv_torchrl.evaluation.encounters.EncounterRules``; a test
    keeps them equal). ``horizon``: the most steps :meth:`hold` predicts ahead.
    """

    def __init__(self, env, *, horizon: int = 20, detection_range: float = 30.0, risk_horizon: float = 15.0,
                 escape_horizon: float = 30.0, safety_domain: float = 1.0, action_distance: float = 2.0,
                 stand_on_action_time: float = 10.0) -> None:
        if not (isinstance(horizon, int) and horizon >= 1):
            raise ValueError(f"horizon must be an int >= 1, got {horizon!r}")
        self.env, self.horizon, self.dt = env, horizon, float(env.limits.dt)
        self.detection_range, self.risk_horizon, self.escape_horizon = detection_range, risk_horizon, escape_horizon
        self.safety_domain, self.action_distance = safety_domain, action_distance
        self.stand_on_action_time = stand_on_action_time
        dev = env.device
        v = max((len(s.vessels) for s in env.scenarios), default=0)
        if v == 0:
            raise ValueError("ColregsDuties needs maps with vessels")
        # per map: each vessel's hull radius and speed, and which slots hold one
        self.radius = torch.zeros(len(env.scenarios), v, device=dev)
        self.speed = torch.zeros_like(self.radius)
        self.present = torch.zeros_like(self.radius, dtype=torch.bool)
        for i, s in enumerate(env.scenarios):
            for j, vessel in enumerate(s.vessels):
                self.radius[i, j], self.speed[i, j], self.present[i, j] = vessel.radius, vessel.speed, True
        self.state: dict[str, torch.Tensor] | None = None

    def _kinematics(self, sim: dict) -> dict:
        """Positions, velocities (the last step's displacement; at an episode's first state the
        present heading and speed) and courses of the boats and the vessels."""
        p, q, heading = sim["_position"], sim["_vessel_position"][:, : self.radius.shape[1]], sim["_heading"]
        maps = sim["_map_index"]
        fresh = sim["_steps"] == 0
        # at an episode's first state (at rest) the metrics' velocity is the first step's: taken
        # here as full ahead, and judged again with the step sailed at the next state (_step)
        limits = self.env.limits
        speed = sim["_speed"] + torch.where(fresh, limits.max_acceleration * limits.dt, 0.0)
        speed = speed.clamp(limits.min_speed, limits.max_speed)
        v_now = speed.unsqueeze(-1) * torch.stack((heading.cos(), heading.sin()), -1)
        vh = sim["_vessel_heading"][:, : self.radius.shape[1]]
        w_now = self.speed[maps].unsqueeze(-1) * torch.stack((vh.cos(), vh.sin()), -1)
        prev = self.state
        if prev is None or prev["p"].shape != p.shape:
            v, w = v_now, w_now
        else:
            v = torch.where(fresh.unsqueeze(-1), v_now, (p - prev["p"]) / self.dt)
            w = torch.where(fresh.view(-1, 1, 1), w_now, (q - prev["q"]) / self.dt)
        return dict(p=p, q=q, v=v, w=w, heading=heading, maps=maps, fresh=fresh)

    def _collision_course(self, p, v, q, w, radius, present):
        """``(collision_course, risk, tcpa, clearance)`` ``[..., V]`` of boats at ``p``, ``v`` ``[..., 2]``
        and vessels at ``q``, ``w`` ``[..., V, 2]`` (the metrics' definitions; broadcast)."""
        offset = q - p.unsqueeze(-2)
        clearance = offset.norm(dim=-1) - radius
        dcpa, tcpa = closest_approach(offset, w - v.unsqueeze(-2))
        course = (clearance <= self.detection_range) & (dcpa - radius < self.safety_domain) & (tcpa > 0) & present
        return course, course & (tcpa <= self.risk_horizon), tcpa, clearance

    def _roles(self, p, heading, q, w):
        """Each vessel's role ``[N, V]`` for boats at ``p [N, 2]`` heading ``heading [N]``."""
        bearing, difference = encounter_angles(p.unsqueeze(1), heading.unsqueeze(1), q,
                                               torch.atan2(w[..., 1], w[..., 0]))
        return classify_encounter(bearing, difference)

    def update(self, sim: dict) -> None:
        """Advance the duties to the env's present state (``env.get_sim_state()``)."""
        k = self._kinematics(sim)
        maps = k["maps"]
        prev = self.state
        if prev is not None and prev["role"].shape != (k["q"].shape[0], k["q"].shape[1]):
            prev = None
        self.state = self._step(prev, k["p"], k["heading"], k["v"], k["q"], k["w"], self.radius[maps],
                                self.present[maps], k["fresh"])

    def _step(self, prev: dict | None, p, heading, v, q, w, radius, present, fresh) -> dict[str, torch.Tensor]:
        """The duties at a state from those of the state before (``prev``; None: none yet): boats at
        ``p``, ``v`` ``[N, 2]`` heading ``heading [N]``, vessels at ``q``, ``w`` ``[N, V, 2]`` of hull
        ``radius [N, V]`` (``present``: the slots that hold one), ``fresh [N]``: a new episode."""
        if prev is not None and bool(prev["first"].any()):
            # the episode's first state judged again with the velocities of the step sailed from it
            # (the metrics'), in place of the estimate it was judged with
            again = self._step(None, prev["p"], prev["heading"], v, prev["q"], w, radius, present, prev["first"])
            first = prev["first"]
            prev = {k: torch.where(first.view(-1, *(1,) * (x.dim() - 1)), again[k], x) for k, x in prev.items()}
        course, risk, tcpa, clearance = self._collision_course(p, v, q, w, radius, present)
        speed = v.norm(dim=-1)
        n, nv = clearance.shape
        if prev is None:
            zeros = torch.zeros(n, nv, device=p.device)
            prev = dict(role=zeros.long(), begun=zeros.bool(), passed=zeros.bool(), permitted=zeros.bool(),
                        pending=zeros.bool(), ref_heading=zeros, ref_speed=zeros, clearance=clearance,
                        begin_heading=zeros, at_risk=zeros.bool())
        new = fresh.unsqueeze(-1)
        begun = prev["begun"] & ~new
        # the pass: the range opened since the last state
        passed = (prev["passed"] & ~new) | (begun & (clearance > prev["clearance"]))
        # (kept from the first collision course on, not begun again where the risk comes as the
        # metrics do: docs/baselines.md, "the rules' duties")
        begins = ~begun & course & (tcpa <= self.escape_horizon)
        begun = begun | begins
        role = torch.where(begins, self._roles(p, heading, q, w), torch.where(new, 0, prev["role"]))
        headings = heading.unsqueeze(1).expand(n, nv)
        speeds = speed.unsqueeze(1).expand(n, nv)
        ref_heading = torch.where(begins, headings, prev["ref_heading"])
        begin_heading = torch.where(begins, headings, prev["begin_heading"])
        ref_speed = torch.where(begins, speeds, prev["ref_speed"])
        # a duty to keep out of the way suspends a hold once a risk of collision has come (where
        # the metrics begin such an encounter; before it, the boat stands on)
        at_risk = (prev["at_risk"] & ~new & begun) | (begun & risk)
        # where the risk comes, the metrics classify the encounter: a role that differs then is
        # taken, with the references of that state
        risk_begins = at_risk & ~(prev["at_risk"] & ~new) & ~begins
        if bool(risk_begins.any()):
            role_now = self._roles(p, heading, q, w)
            changed = risk_begins & (role_now != role)
            role = torch.where(changed, role_now, role)
            ref_heading = torch.where(changed, headings, ref_heading)
            begin_heading = torch.where(changed, headings, begin_heading)
            ref_speed = torch.where(changed, speeds, ref_speed)
        under_way = begun & ~passed
        keep_out = (under_way & at_risk & _isin(role, _KEEP_OUT)).any(-1, keepdim=True)
        stand_on = under_way & _isin(role, _STAND_ON)
        permitted = (prev["permitted"] & ~new) | (stand_on & ((clearance <= self.action_distance)
                                                              | (risk & (tcpa <= self.stand_on_action_time))))
        # a suspended hold keeps the course and speed of the first state after the suspension
        pending = torch.where(new, False, prev["pending"])
        resume = pending & ~keep_out
        ref_heading = torch.where(resume, headings, ref_heading)
        ref_speed = torch.where(resume, speeds, ref_speed)
        pending = (pending & keep_out) | (stand_on & keep_out)
        return dict(p=p, q=q, v=v, w=w, heading=heading, radius=radius, present=present, role=role, begun=begun,
                    passed=passed, first=fresh, at_risk=at_risk,
                    permitted=permitted, pending=pending, ref_heading=ref_heading, ref_speed=ref_speed,
                    clearance=clearance, holding=stand_on & ~permitted & ~keep_out & ~pending,
                    begin_heading=begin_heading, no_port=under_way & _isin(role, _NO_PORT))

    def passing(self) -> dict[str, torch.Tensor]:
        """The duties of the present state, ``[N, ...]`` tensors, to follow into a model's future
        with :meth:`advance`: among them ``no_port`` ``[N, V]`` (under way as ``head_on``,
        ``crossing_give_way`` or ``crossing_stand_on``: the boat must not turn to port by
        10 deg or more of ``begin_heading``, world rad, its course at the beginning)
        and ``holding`` (a stand-on duty to keep ``ref_heading`` and ``ref_speed``)."""
        if self.state is None:
            raise RuntimeError("ColregsDuties.passing() before update()")
        return dict(self.state)

    def advance(self, d: dict[str, torch.Tensor], p: torch.Tensor, heading: torch.Tensor,
                q: torch.Tensor) -> dict[str, torch.Tensor]:
        """:meth:`passing`'s ``d`` one step on, to boats at ``p [R, 2]`` heading ``heading [R]``
        among vessels at ``q [R, V, 2]`` (a model's next state, its vessels at constant velocities
        ``d["w"]``), as :meth:`update` advances the env's."""
        return self._step(d, p, heading, (p - d["p"]) / self.dt, q, d["w"], d["radius"], d["present"],
                          torch.zeros(p.shape[0], dtype=torch.bool, device=p.device))

    def hold(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(required [N], heading [N], speed [N], steps [N])``: whether a boat must keep its course
        and speed now, the course (world, rad) and speed (m/s) to keep (those of the first vessel it
        holds for, in the map's order), and the steps the held line sails before the first
        state at which action is permitted for every one of them (at most ``horizon``)."""
        s = self.state
        if s is None:
            raise RuntimeError("ColregsDuties.hold() before update()")
        holding = s["holding"]
        required = holding.any(-1)
        # the course and speed of the first vessel held for, in the map's order (several held at
        # once began with the boat on one course, unless a suspension moved one)
        pick = holding.int().argmax(-1, keepdim=True)
        heading = s["ref_heading"].gather(1, pick).squeeze(1)
        speed = s["ref_speed"].gather(1, pick).squeeze(1)
        # the held line at constant velocities, t = 1 .. horizon steps ahead: the first permitted state
        t = torch.arange(1, self.horizon + 1, device=holding.device, dtype=speed.dtype) * self.dt  # [H]
        v = speed.unsqueeze(-1) * torch.stack((heading.cos(), heading.sin()), -1)  # [N, 2]
        p = s["p"].unsqueeze(1) + t.view(1, -1, 1) * v.unsqueeze(1)  # [N, H, 2]
        q = s["q"].unsqueeze(1) + t.view(1, -1, 1, 1) * s["w"].unsqueeze(1)  # [N, H, V, 2]
        _, risk, tcpa, clearance = self._collision_course(p, v.unsqueeze(1).expand_as(p), q, s["w"].unsqueeze(1),
                                                          s["radius"].unsqueeze(1), s["present"].unsqueeze(1))
        before = torch.cat((s["clearance"].unsqueeze(1), clearance[:, :-1]), 1)
        done = (clearance <= self.action_distance) | (risk & (tcpa <= self.stand_on_action_time)) | (clearance > before)
        done = done | ~holding.unsqueeze(1)  # only the vessels held for
        # steps until every held vessel has a permitted (or passed) state: the actions before it hold
        ends = torch.where(done, torch.arange(1, self.horizon + 1, device=holding.device).view(1, -1, 1),
                           self.horizon + 1).amin(1)  # [N, V]: the first such state, per vessel
        steps = torch.where(holding, ends, 0).amax(-1).clamp_max(self.horizon)
        return required, heading, speed, torch.where(required, steps, 0)
