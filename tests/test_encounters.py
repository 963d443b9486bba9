"""COLREG episode metrics on scripted manoeuvres: a starboard turn passes, a port turn fails.

The boat sails east from (0, 0) at 1 m/s, one step per second, turning (and changing speed) by a
script; each vessel keeps its course (the simulator's ``constant`` behaviour), set so that both
would meet at (20, 0) at t = 20 s. On that collision course the TCPA at step t is ``20 - t``, so
with the default rules (``risk_horizon`` 15 s, ``stand_on_action_time`` 10 s) every encounter
begins at step 5 and a stand-on boat may act from step 10.
"""

from __future__ import annotations

import math

import pytest
import torch
from tensordict.nn import TensorDictModule

from usv_torchrl.evaluation.encounters import EncounterRules, episode_encounters
from usv_torchrl.evaluation.suite import (
    AGGREGATE_KEYS,
    PER_MAP_KEYS,
    TRAFFIC_AGGREGATE_KEYS,
    TRAFFIC_PER_MAP_KEYS,
    suite_evaluation,
)
from usv_torchrl.scenario import Scenario, Vessel

T = 35


def boat(turns: dict[int, float], speeds: dict[int, float] | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Positions and headings over T steps; ``turns`` {step: degrees} (+ port, - starboard) and
    ``speeds`` {step: m/s from that step on} act on the step's displacement (state ``step + 1``)."""
    heading, speed, pos, xs, hs = 0.0, 1.0, torch.zeros(2, dtype=torch.float64), [], []
    for t in range(T):
        xs.append(pos.clone())
        hs.append(heading)
        heading += math.radians(turns.get(t, 0.0))
        speed = (speeds or {}).get(t, speed)
        pos = pos + speed * torch.tensor([math.cos(heading), math.sin(heading)], dtype=torch.float64)
    return torch.stack(xs), torch.tensor(hs, dtype=torch.float64)


def vessel(course_deg: float, speed: float = 1.0, meet=(20.0, 0.0), at: float = 20.0) -> torch.Tensor:
    c = math.radians(course_deg)
    v = speed * torch.tensor([math.cos(c), math.sin(c)], dtype=torch.float64)
    start = torch.tensor(meet, dtype=torch.float64) - at * v
    return start + torch.arange(T, dtype=torch.float64)[:, None] * v


def encounters(turns, courses, speeds=None, **rules):
    p, h = boat(turns, speeds)
    q = torch.stack([vessel(c) for c in courses], 1)
    return episode_encounters(p, h, q, torch.full((len(courses),), 0.3), rules=EncounterRules(**rules))


def judge(turns, course_deg, speed=1.0, speeds=None, **rules):
    """The encounter of the scripted boat with one vessel."""
    p, h = boat(turns, speeds)
    q = vessel(course_deg, speed)[:, None]
    (e,) = episode_encounters(p, h, q, torch.tensor([0.3]), rules=EncounterRules(**rules))
    return e


STARBOARD, PORT = {6: -30.0, 7: -30.0}, {6: 30.0, 7: 30.0}


def test_crossing_from_starboard_gives_way_by_turning_to_starboard():
    e = judge(STARBOARD, 90.0)  # the vessel comes from the south (the boat's starboard), heading north
    assert (e["encounter"], e["begin_step"]) == ("crossing_give_way", 5)
    assert e["compliant"] and e["failures"] == [] and not e["near_miss"]
    e = judge(PORT, 90.0)
    assert e["encounter"] == "crossing_give_way" and not e["compliant"]
    assert "port alteration" in e["failures"] and "no starboard alteration" in e["failures"]
    e = judge({}, 90.0)  # stands on: collision course
    assert not e["compliant"] and e["near_miss"] and e["min_clearance"] < 0


def test_an_encounter_begins_at_the_risk_horizon_before_an_early_alteration():
    # straight on, the CPA is 0 and the TCPA 20 - t: the risk begins at TCPA <= 15 s (step 5),
    # <= 12 s (step 8); within 10 m of hull clearance, sqrt(2) (20 - t) - 0.3 <= 10, from step 13
    assert judge({}, 90.0)["begin_step"] == 5
    assert judge({}, 90.0, risk_horizon=12.0)["begin_step"] == 8
    assert judge({}, 90.0, detection_range=10.0)["begin_step"] == 13
    # The early starboard alteration of steps 6-7 removes the risk before the vessel is 10 m off:
    # judged from 10 m it would be no encounter at all (the range the metric had before).
    p, h = boat(STARBOARD)
    assert episode_encounters(p, h, vessel(90.0)[:, None], torch.tensor([0.3]),
                              rules=EncounterRules(detection_range=10.0)) == []


EARLY_STARBOARD, EARLY_PORT = {1: -30.0, 2: -30.0}, {1: 30.0, 2: 30.0}


def test_an_escape_before_the_risk_horizon_is_judged_from_the_collision_course():
    # Turning 60 deg at steps 1-2 (TCPA 19-18 s) removes the collision course before the risk
    # horizon (15 s): no risk ever exists. The vessel was within 30 m from step 0 (hull clearance
    # sqrt(2) 20 - 0.3 = 27.98 m) with TCPA 20 <= escape_horizon 30 s: the encounter begins there.
    e = judge(EARLY_PORT, 90.0)
    assert (e["encounter"], e["escaped"], e["begin_step"]) == ("crossing_give_way", True, 0)
    assert e["failures"] == ["no starboard alteration", "port alteration", "passed ahead"], e
    e = judge(EARLY_STARBOARD, 90.0)
    assert (e["encounter"], e["escaped"], e["compliant"]) == ("crossing_give_way", True, True), e
    # head-on, closing at 2 m/s, the vessel comes within 30 m only at TCPA 15 s: nothing to escape
    # before the risk, and a turn before that range is no encounter
    p, h = boat(EARLY_PORT)
    assert episode_encounters(p, h, vessel(180.0)[:, None], torch.tensor([0.3])) == []
    # a stand-on boat that leaves early breaks 17(a)(i)
    e = judge(EARLY_STARBOARD, -90.0)
    assert (e["encounter"], e["escaped"], e["failures"]) == ("crossing_stand_on", True, ["course not kept"])
    # a collision course that comes into range only inside the risk horizon is no escape
    assert judge(STARBOARD, 90.0)["escaped"] is False
    # with escape_horizon = risk_horizon the early turn goes unjudged (the metric before this rule)
    p, h = boat(EARLY_PORT)
    assert episode_encounters(p, h, vessel(90.0)[:, None], torch.tensor([0.3]),
                              rules=EncounterRules(escape_horizon=15.0)) == []


def test_a_vessel_that_removes_the_collision_course_itself_is_no_escape():
    # the vessel (crossing from starboard) turns away at step 2: the boat did nothing to escape
    p, h = boat({})
    q = vessel(90.0)
    turn = math.radians(-60.0)
    for t in range(3, T):  # from state 3 on it sails at 30 deg instead of 90 deg
        q[t] = q[t - 1] + torch.tensor([math.cos(math.radians(90.0) + turn), math.sin(math.radians(90.0) + turn)],
                                       dtype=torch.float64)
    assert episode_encounters(p, h, q[:, None], torch.tensor([0.3])) == []
    # it is the vessel's course change that rules it out: with tolerances that accept the turn, the
    # same trajectories read as the boat's escape
    loose = EncounterRules(stand_on_tolerance_deg=90.0, stand_on_speed_tolerance=5.0)
    (e,) = episode_encounters(p, h, q[:, None], torch.tensor([0.3]), rules=loose)
    assert (e["escaped"], e["begin_step"]) == (True, 0)


def test_the_pass_is_the_first_closest_approach():
    # straight on: the clearance sqrt(2) |20 - t| - 0.3 falls to the contact at t = 20, then grows
    e = judge({}, 90.0)
    assert (e["pass_step"], e["cpa_step"]) == (20, 20)
    assert e["min_clearance"] == pytest.approx(-0.3)


def test_head_on_passes_port_to_port_after_a_starboard_turn():
    e = judge(STARBOARD, 180.0)
    assert e["encounter"] == "head_on" and e["compliant"], e
    e = judge(PORT, 180.0)
    assert not e["compliant"] and "passed starboard to starboard" in e["failures"], e


def test_stand_on_keeps_course_and_speed_until_action_is_permitted():
    # the vessel comes from the north (the boat's port side) heading south: the boat stands on;
    # the risk is left with TCPA 10 s at step 10, so a turn made at step 10 (state 11) is permitted
    late = {10: -45.0, 11: -45.0}
    e = judge(late, -90.0)
    assert (e["encounter"], e["begin_step"]) == ("crossing_stand_on", 5)
    assert e["compliant"] and e["failures"] == [], e
    e = judge({9: -45.0, 10: -45.0}, -90.0)  # one step early: state 10 is still to be held
    assert e["failures"] == ["course not kept"], e
    e = judge({10: 45.0, 11: 45.0}, -90.0)  # a late turn to port: 17(c)
    assert e["failures"] == ["port alteration"], e
    e = judge({}, -90.0, speeds={7: 0.5})  # slowed down while it should stand on
    assert e["failures"] == ["speed not kept"], e
    # with a smaller horizon (8 s: step 12) the turn at step 10 comes too early
    assert judge(late, -90.0, stand_on_action_time=8.0)["failures"] == ["course not kept"]


def test_a_stand_on_duty_gives_way_to_a_duty_to_keep_out_of_the_way():
    # the same starboard alteration breaks the stand-on duty to the vessel from the north alone,
    # but not while the boat keeps out of the way of a vessel from the south (rules 15-16 first)
    (alone,) = encounters(STARBOARD, [-90.0])
    assert alone["encounter"] == "crossing_stand_on" and alone["failures"] == ["course not kept"]
    give_way, stand_on = encounters(STARBOARD, [90.0, -90.0])
    assert (give_way["encounter"], give_way["compliant"]) == ("crossing_give_way", True)
    assert (stand_on["encounter"], stand_on["compliant"]) == ("crossing_stand_on", True), stand_on
    # the course to keep afterwards is the one the alteration left: a turn back to port breaks it
    _, back = encounters({**STARBOARD, 22: 30.0}, [90.0, -90.0])
    assert back["failures"] == ["course not kept"], back


def test_overtaking_keeps_clear():
    # a slow vessel ahead on the same course (0.4 m/s from (12, 0)): pass it 2 m to port
    e = judge({8: 20.0, 14: -20.0}, 0.0, speed=0.4)
    assert e["encounter"] == "overtaking" and e["compliant"], e
    e = judge({}, 0.0, speed=0.4)
    assert e["encounter"] == "overtaking" and not e["compliant"] and e["failures"] == ["near miss"]


def test_no_encounter_without_a_risk_of_collision():
    p, h = boat({})
    far = vessel(90.0, meet=(20.0, -6.0))[:, None]  # crosses 6 m astern: CPA clearance over the domain
    assert episode_encounters(p, h, far, torch.tensor([0.3])) == []


@pytest.mark.parametrize("course, role", [(90.0, "crossing_give_way"), (-90.0, "crossing_stand_on"),
                                          (180.0, "head_on")])
def test_classification_is_fixed_when_the_encounter_begins(course, role):
    # begins once within a 5 m detection range, not before
    e = judge({}, course, detection_range=5.0)
    assert e["encounter"] == role and e["begin_step"] > 5


def test_rules_must_be_positive():
    with pytest.raises(ValueError, match=r"EncounterRules.risk_horizon must be a number > 0, got 0"):
        EncounterRules(risk_horizon=0)
    with pytest.raises(ValueError, match=r"^EncounterRules.escape_horizon must be >= risk_horizon \(15.0\), got 10.0$"):
        EncounterRules(escape_horizon=10.0)


# --------------------------------------------------------------------------------------
# in the held-out suite
# --------------------------------------------------------------------------------------

def test_suite_reports_encounters_on_maps_with_vessels():
    class Straight(torch.nn.Module):
        def forward(self, obs):
            return torch.tensor([0.0, 1.0]).expand(*obs.shape[:-1], 2)

    lane = dict(size=(20, 20), start=(2, 10), goal=(18, 10))
    maps = [
        Scenario(**lane, vessels=(Vessel((16, 10), 180, 0.5, 0.5),), name="head_on").validate(),
        Scenario(**lane, vessels=(Vessel((2, 18), 0, 0.5, 0.5),), name="far").validate(),  # never a risk
        Scenario(**lane, name="empty").validate(),
    ]
    policy = TensorDictModule(Straight(), in_keys=["observation"], out_keys=["action"])
    result = suite_evaluation(policy, maps, {"k_nearest": 5, "max_steps": 60}, policy_name="straight")
    head_on, far, empty = result.per_map
    assert set(head_on) == set(PER_MAP_KEYS) | set(TRAFFIC_PER_MAP_KEYS)
    assert head_on["outcome"] == "collision" and head_on["vessel_collision"]
    assert head_on["n_encounters"] == 1 and head_on["compliant_encounters"] == 0 and head_on["near_misses"] == 1
    (e,) = head_on["encounters"]
    assert e["encounter"] == "head_on" and "no starboard alteration" in e["failures"]
    assert far["outcome"] == "success" and far["n_encounters"] == 0 and not far["vessel_collision"]
    assert empty["outcome"] == "success" and empty["encounters"] == []
    agg = result.aggregate
    assert set(agg) == set(AGGREGATE_KEYS) | set(TRAFFIC_AGGREGATE_KEYS) | {"max_steps"}
    assert (agg["vessel_collision_rate"], agg["encounters"], agg["colregs_compliance_rate"], agg["near_miss_rate"]) \
        == (pytest.approx(1 / 3), 1, 0.0, 1.0)
