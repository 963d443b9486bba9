"""COLREG episode metrics on scripted manoeuvres: a starboard turn passes, a port turn fails.

The boat sails east from (0, 0) at 1 m/s, one step per second, turning by a script; each vessel
keeps its course (the simulator's ``constant`` behaviour), set so that both would meet at
(10, 0) at t = 10 s.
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

T = 25


def boat(turns: dict[int, float]) -> tuple[torch.Tensor, torch.Tensor]:
    """Positions and headings over T steps at 1 m/s; ``turns`` {step: degrees} (+ port, - starboard)."""
    heading, pos, xs, hs = 0.0, torch.zeros(2, dtype=torch.float64), [], []
    for t in range(T):
        xs.append(pos.clone())
        hs.append(heading)
        heading += math.radians(turns.get(t, 0.0))
        pos = pos + torch.tensor([math.cos(heading), math.sin(heading)], dtype=torch.float64)
    return torch.stack(xs), torch.tensor(hs, dtype=torch.float64)


def vessel(course_deg: float, speed: float = 1.0, meet=(10.0, 0.0), at: float = 10.0) -> torch.Tensor:
    c = math.radians(course_deg)
    v = speed * torch.tensor([math.cos(c), math.sin(c)], dtype=torch.float64)
    start = torch.tensor(meet, dtype=torch.float64) - at * v
    return start + torch.arange(T, dtype=torch.float64)[:, None] * v


def judge(turns, course_deg, speed=1.0, detection_range=15.0, **rules):
    """The encounter of the scripted boat with one vessel (detected from 15 m: before the turns)."""
    p, h = boat(turns)
    rules["detection_range"] = detection_range
    q = vessel(course_deg, speed)[:, None]
    (e,) = episode_encounters(p, h, q, torch.tensor([0.3]), rules=EncounterRules(**rules))
    return e


STARBOARD, PORT = {3: -30.0, 4: -30.0}, {3: 30.0, 4: 30.0}


def test_crossing_from_starboard_gives_way_by_turning_to_starboard():
    e = judge(STARBOARD, 90.0)  # the vessel comes from the south (the boat's starboard), heading north
    assert (e["encounter"], e["begin_step"]) == ("crossing_give_way", 0)
    assert e["compliant"] and e["failures"] == [] and not e["near_miss"]
    e = judge(PORT, 90.0)
    assert e["encounter"] == "crossing_give_way" and not e["compliant"]
    assert "port alteration" in e["failures"] and "no starboard alteration" in e["failures"]
    e = judge({}, 90.0)  # stands on: collision course
    assert not e["compliant"] and e["near_miss"] and e["min_clearance"] < 0


def test_head_on_passes_port_to_port_after_a_starboard_turn():
    e = judge(STARBOARD, 180.0)
    assert e["encounter"] == "head_on" and e["compliant"], e
    e = judge(PORT, 180.0)
    assert not e["compliant"] and "passed starboard to starboard" in e["failures"], e


def test_stand_on_keeps_its_course_until_action_is_required():
    # the vessel comes from the north (the boat's port side) heading south: the boat stands on
    late = {7: -45.0, 8: -45.0}  # keeps course until 3.3 m from the hull, then turns hard to starboard
    e = judge(late, -90.0, action_distance=3.5)
    assert e["encounter"] == "crossing_stand_on" and e["compliant"], e
    e = judge(STARBOARD, -90.0, action_distance=3.5)  # an early turn: course not kept
    assert not e["compliant"] and e["failures"] == ["course not kept"], e
    e = judge({7: 45.0, 8: 45.0}, -90.0, action_distance=3.5)  # a late turn to port: 17(c)
    assert not e["compliant"] and "port alteration" in e["failures"], e


def test_overtaking_keeps_clear():
    e = judge({3: 20.0, 9: -20.0}, 0.0, speed=0.4)  # a slow vessel ahead on the same course; pass it to port
    assert e["encounter"] == "overtaking" and e["compliant"], e
    e = judge({}, 0.0, speed=0.4)
    assert e["encounter"] == "overtaking" and not e["compliant"] and e["failures"] == ["near miss"]


def test_no_encounter_without_a_risk_of_collision():
    p, h = boat({})
    far = vessel(90.0, meet=(10.0, -6.0))[:, None]  # crosses 6 m astern: CPA clearance over the domain
    assert episode_encounters(p, h, far, torch.tensor([0.3])) == []


@pytest.mark.parametrize("course, role", [(90.0, "crossing_give_way"), (-90.0, "crossing_stand_on"),
                                          (180.0, "head_on")])
def test_classification_is_fixed_when_the_encounter_begins(course, role):
    # begins once within a 5 m detection range, not before
    e = judge({}, course, detection_range=5.0)
    assert e["encounter"] == role and e["begin_step"] > 0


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
