"""COLREG metrics of one episode: each encounter classified when it begins, its closest
approach, near misses and compliance with rules 13-17 (``docs/metrics.md``, "Encounters").

Input: one boat's trajectory and its vessels' (the env's ``position``, ``heading`` and
``vessel_position`` over an episode, the reset state first). Velocities (for the CPA) and the
vessels' courses are those of the last step's displacements. All angles of the rules are those
of ``usv_torchrl.envs.colregs``.

An encounter **begins** at the first step at which a risk of collision exists (rule 7): the vessel
within ``detection_range`` (hull clearance) and on a course that brings it within
``safety_domain`` of the boat (the CPA clearance, at constant velocities, is below it) within
``risk_horizon`` seconds (``0 < TCPA <= risk_horizon``); its class is ``classify_encounter`` at
that step and never changes. The vessel **passes** at ``pass_step``, the first step from the
beginning after which the clearance grows (the first closest approach). The **closest approach**
is the smallest hull clearance from the beginning to the end of the episode (at step
``cpa_step``); a **near miss** is one below ``safety_domain``. **Compliance** (the manoeuvres
judged from the beginning up to the pass, the heading change being the boat's from the
beginning; near misses and contact over the whole episode):

* ``crossing_give_way`` (rule 15 with 16): an alteration to starboard of at least
  ``min_alteration_deg``, none to port of as much, the boat passing astern of the vessel (behind
  it, in the vessel's frame, at the pass), and no near miss;
* ``head_on`` (rule 14): the same alterations, and passing port to port (the vessel on the boat's
  port side at the pass), no near miss;
* ``overtaking`` (rule 13): keeping clear, no near miss;
* ``crossing_stand_on`` and ``overtaken`` (rule 17): course kept within ``stand_on_tolerance_deg``
  and speed within ``stand_on_speed_tolerance`` until action is permitted, i.e. up to and
  including the first step at which the vessel's clearance is at most ``action_distance``
  (17(b): so close that the boat must act) or the risk of collision still exists with
  ``TCPA <= stand_on_action_time`` (17(a)(ii): the give-way vessel has apparently not acted);
  a step at which the boat keeps out of the way of another vessel (between the beginning and
  the pass of a give-way, head-on or overtaking encounter) is not judged, and the course and speed
  to keep after it are those the boat then has (a multi-vessel conflict: the duty to keep out of
  the way prevails); for a crossing, no alteration to port up to the pass (17(c)); and no contact.

An **escape** is an encounter too (``escaped`` True): a vessel that never poses a risk but was,
within ``detection_range``, on a collision course (CPA clearance below ``safety_domain``) with
``risk_horizon < TCPA <= escape_horizon``, holding its course and speed (within the stand-on
tolerances) from then to the pass, so that the boat's alteration removed it. It begins at that
first step and is judged like the others (an early turn to port fails as a late one does).

How early a give-way alteration came is judged by the beginning: at most ``risk_horizon`` seconds
before the closest approach (``escape_horizon`` for an escape), the alteration must come after
it. ``docs/metrics.md`` says why each definition is what it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import torch

from usv_torchrl.envs.colregs import Encounter, classify_encounter, encounter_angles, wrap_degrees
from usv_torchrl.envs.vessels import closest_approach

__all__ = ["EncounterRules", "episode_encounters", "ENCOUNTER_NAMES"]

ENCOUNTER_NAMES = {e: e.name.lower() for e in Encounter}
#: the roles in which the boat must keep out of the way (rules 13-16)
_KEEP_OUT = (Encounter.CROSSING_GIVE_WAY, Encounter.HEAD_ON, Encounter.OVERTAKING)


@dataclass(frozen=True)
class EncounterRules:
    """The distances (m, hull clearances) and angles (deg) the judgement uses."""

    #: far enough that the judgement begins before an early (rule 16) alteration: at 2 m/s of
    #: closing speed, ``risk_horizon`` seconds away
    detection_range: float = 30.0
    #: the TCPA within which a CPA inside the domain is a risk of collision: the look-ahead of the
    #: simulator's own rule-keeping vessels (``usv_torchrl.envs.vessels.GIVE_WAY_HORIZON``)
    risk_horizon: float = 15.0
    #: a collision course this far ahead (TCPA, s) that the boat's own alteration removed before it
    #: became a risk is an encounter too (an escape; otherwise any early turn, to port included,
    #: would go unjudged)
    escape_horizon: float = 30.0
    safety_domain: float = 1.0
    action_distance: float = 2.0
    #: a risk left this close in time (s) shows that the give-way vessel is not acting: a give-way
    #: vessel of the simulator alters 45 deg at 10 deg/s from TCPA 15 s, done by 10.5 s
    stand_on_action_time: float = 10.0
    min_alteration_deg: float = 10.0
    stand_on_tolerance_deg: float = 10.0
    stand_on_speed_tolerance: float = 0.25  # m/s: a quarter of the top speed

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0):
                raise ValueError(f"EncounterRules.{f.name} must be a number > 0, got {value!r}")
        if self.escape_horizon < self.risk_horizon:
            raise ValueError(f"EncounterRules.escape_horizon must be >= risk_horizon ({self.risk_horizon!r}), "
                             f"got {self.escape_horizon!r}")


def _step_velocity(position: torch.Tensor, dt: float) -> torch.Tensor:
    """Velocity of each state: the displacement that led to it over ``dt`` (what was seen by then;
    the first state takes the first step's)."""
    v = (position[1:] - position[:-1]) / dt
    return torch.cat((v[:1], v), 0)


def episode_encounters(
    boat_position: torch.Tensor,
    boat_heading: torch.Tensor,
    vessel_position: torch.Tensor,
    vessel_radius: torch.Tensor,
    dt: float = 1.0,
    rules: EncounterRules = EncounterRules(),
) -> list[dict]:
    """One dict per vessel that the boat encountered (in vessel order), JSON-friendly.

    Shapes: ``boat_position [T, 2]``, ``boat_heading [T]`` (rad), ``vessel_position [T, V, 2]``,
    ``vessel_radius [V]``, with ``T >= 2`` states one step ``dt`` apart. Keys: ``vessel``,
    ``encounter`` (a name of ``Encounter``, lower case), ``begin_step``, ``pass_step`` (the first
    closest approach), ``cpa_step`` (the smallest clearance from the beginning to the end),
    ``min_clearance`` (m), ``near_miss``, ``compliant``, ``failures`` (why not, e.g.
    ``"port alteration"``), ``escaped`` (begun as an escape, see the module docstring).
    """
    p = boat_position.double()
    q = vessel_position.double()
    own_velocity = _step_velocity(p, dt)  # [T, 2]
    vessel_velocity = _step_velocity(q, dt)  # [T, V, 2]
    vessel_course = torch.atan2(vessel_velocity[..., 1], vessel_velocity[..., 0])  # [T, V]; at rest: 0
    radius = vessel_radius.double()
    offset = q - p[:, None]  # [T, V, 2]
    clearance = offset.norm(dim=-1) - radius  # [T, V]
    dcpa, tcpa = closest_approach(offset, vessel_velocity - own_velocity[:, None])
    collision_course = (clearance <= rules.detection_range) & (dcpa - radius < rules.safety_domain) & (tcpa > 0)
    risk = collision_course & (tcpa <= rules.risk_horizon)
    ahead = collision_course & (tcpa <= rules.escape_horizon)
    vessel_speed = vessel_velocity.norm(dim=-1)  # [T, V]
    speed = own_velocity.norm(dim=-1)  # [T]
    bearing, course_difference = encounter_angles(p[:, None], boat_heading.double()[:, None], q, vessel_course)
    roles = classify_encounter(bearing, course_difference)  # [T, V]
    heading_deg = torch.rad2deg(boat_heading.double())
    begun = []  # (vessel, begin, role, pass, escaped): every encounter, before any is judged
    for j in range(q.shape[1]):
        steps, escaped = risk[:, j].nonzero(), False
        if len(steps) == 0:
            # no risk ever: an escape if a collision course within escape_horizon was removed while
            # the vessel held its course and speed (so the boat's alteration removed it)
            steps, escaped = ahead[:, j].nonzero(), True
            if len(steps) == 0:
                continue
        b = int(steps[0])
        # the pass: the first closest approach, where the range stops closing; the manoeuvres of
        # this encounter are judged up to it (rule 8(d): until the vessel is past and clear),
        # safety (near miss, contact) over the rest of the episode
        opening = (clearance[b + 1 :, j] > clearance[b:-1, j]).nonzero()
        c = b + int(opening[0]) if len(opening) else len(p) - 1
        if escaped:
            course_held = wrap_degrees(torch.rad2deg(vessel_course[b : c + 1, j] - vessel_course[b, j])).abs()
            speed_held = (vessel_speed[b : c + 1, j] - vessel_speed[b, j]).abs()
            if bool((course_held > rules.stand_on_tolerance_deg).any()
                    | (speed_held > rules.stand_on_speed_tolerance).any()):
                continue  # the vessel manoeuvred: not the boat's escape
        begun.append((j, b, Encounter(int(roles[b, j])), c, escaped))
    # the steps at which the boat must keep out of the way of each vessel (rules 13-16)
    keep_out = torch.zeros(len(begun), len(p), dtype=torch.bool)
    for i, (_, b, role, c, _) in enumerate(begun):
        if role in _KEEP_OUT:
            keep_out[i, b : c + 1] = True
    out = []
    for i, (j, b, role, c, escaped) in enumerate(begun):
        m = b + int(clearance[b:, j].argmin())
        min_clear = float(clearance[m, j])
        turn = wrap_degrees(heading_deg[b : c + 1] - heading_deg[b])  # + port, - starboard
        starboard = bool((turn <= -rules.min_alteration_deg).any())
        port = bool((turn >= rules.min_alteration_deg).any())
        near_miss = min_clear < rules.safety_domain
        failures = []
        if role in (Encounter.CROSSING_GIVE_WAY, Encounter.HEAD_ON):
            if not starboard:
                failures.append("no starboard alteration")
            if port:
                failures.append("port alteration")
            if role == Encounter.CROSSING_GIVE_WAY:
                # behind the vessel: the boat's offset from it points against its course
                course = vessel_course[c, j]
                along = -(offset[c, j, 0] * torch.cos(course) + offset[c, j, 1] * torch.sin(course))
                if along >= 0:
                    failures.append("passed ahead")
            elif bearing[c, j] <= 0:
                failures.append("passed starboard to starboard")
            if near_miss:
                failures.append("near miss")
        elif role == Encounter.OVERTAKING:
            if near_miss:
                failures.append("near miss")
        elif role in (Encounter.CROSSING_STAND_ON, Encounter.OVERTAKEN):
            # rule 17(a)(i) holds up to the first step at which action is permitted (that step's
            # state included: the boat acts on what it sees then), or to the pass
            permitted = ((clearance[b : c + 1, j] <= rules.action_distance)
                         | (risk[b : c + 1, j] & (tcpa[b : c + 1, j] <= rules.stand_on_action_time)))
            hold = int(permitted.int().argmax()) + 1 if bool(permitted.any()) else c - b + 1
            # a step at which the boat must keep out of the way of another vessel suspends it (a
            # multi-vessel conflict: the duty to keep out of the way prevails); afterwards the
            # course and speed to keep are those the boat then has
            busy = (keep_out[:i].any(0) | keep_out[i + 1 :].any(0))[b : b + hold].tolist()
            ref, course_kept, speed_kept = b, True, True
            for k, suspended in enumerate(busy):
                t = b + k
                if suspended:
                    ref = t + 1
                    continue
                kept = abs(float(wrap_degrees(heading_deg[t] - heading_deg[ref])))
                course_kept &= kept <= rules.stand_on_tolerance_deg
                speed_kept &= abs(float(speed[t] - speed[ref])) <= rules.stand_on_speed_tolerance
            if not course_kept:
                failures.append("course not kept")
            if not speed_kept:
                failures.append("speed not kept")
            if role == Encounter.CROSSING_STAND_ON and port:
                failures.append("port alteration")
            if min_clear <= 0:
                failures.append("contact")
        out.append({
            "vessel": j, "encounter": ENCOUNTER_NAMES[role], "escaped": escaped, "begin_step": b, "pass_step": c,
            "cpa_step": m,
            "min_clearance": min_clear if math.isfinite(min_clear) else None, "near_miss": near_miss,
            "compliant": not failures if role != Encounter.NONE else None, "failures": failures,
        })
    return out
