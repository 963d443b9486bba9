"""``vo_colregs`` (``ColregsVelocityObstaclePolicy``) on three scripted encounters in open water.

The boat starts at (2, 20) heading east for (38, 20); one constant vessel per map, all three
maps in one batched env: head-on (from 30 m ahead at 1 m/s), crossing from starboard and crossing
from port (each at 1 m/s, on a course that meets the boat's straight line at x = 18 after 16 s).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from usv_torchrl.controllers import ColregsVelocityObstaclePolicy
from usv_torchrl.evaluate import evaluate_suite
from usv_torchrl.scenario import Scenario, Vessel

LANE = dict(size=(40.0, 40.0), start=(2.0, 20.0), goal=(38.0, 20.0), goal_radius=0.5)
MAPS = [
    Scenario(**LANE, vessels=(Vessel((32.0, 20.0), 180.0, 1.0, 0.5),), name="head_on").validate(),
    Scenario(**LANE, vessels=(Vessel((18.0, 4.0), 90.0, 1.0, 0.5),), name="give_way").validate(),
    Scenario(**LANE, vessels=(Vessel((18.0, 36.0), -90.0, 1.0, 0.5),), name="stand_on").validate(),
]


@pytest.fixture(scope="module")
def result():
    torch.manual_seed(0)
    return evaluate_suite("vo_colregs", MAPS)


def _headings(traj: np.ndarray) -> np.ndarray:
    step = np.diff(traj, axis=0)
    return np.degrees(np.arctan2(step[:, 1], step[:, 0]))


def test_every_encounter_is_compliant_and_reaches_the_goal(result):
    roles = {m["scenario"]: [(e["encounter"], e["compliant"], e["failures"]) for e in m["encounters"]]
             for m in result.per_map}
    assert roles == {"head_on": [("head_on", True, [])], "give_way": [("crossing_give_way", True, [])],
                     "stand_on": [("crossing_stand_on", True, [])]}
    assert [m["outcome"] for m in result.per_map] == ["success"] * 3
    assert all(not m["near_misses"] for m in result.per_map)


def test_give_way_alteration_is_substantial_and_never_to_port(result):
    for m, traj in zip(result.per_map[:2], result.trajectories[:2]):
        (e,) = m["encounters"]
        course = _headings(traj)[: e["pass_step"]]  # the course over ground up to the pass
        assert course.min() <= -30.0, m["scenario"]  # min_alteration_deg to starboard
        assert course.max() <= 1e-6, m["scenario"]  # never to port of the initial course (east)


def test_stand_on_holds_course_and_speed_until_action_is_permitted(result):
    # the crossing vessel from port meets the line at t = 16 s; the boat holds course (east, along
    # y = 20) at full speed until the TCPA falls to stand_on_action_time (9 s) with the risk left
    traj = result.trajectories[2]
    (e,) = result.per_map[2]["encounters"]
    held = traj[: e["begin_step"] + 6]
    assert np.abs(held[:, 1] - 20.0).max() < 1e-5
    assert np.abs(np.diff(held[2:, 0]) - 1.0).max() < 1e-5  # 1 m per step once under way
    assert _headings(traj)[: e["pass_step"]].max() <= 1e-6  # then to starboard, never to port (17(c))


def test_needs_vessel_slots_and_a_flat_batch():
    with pytest.raises(ValueError, match=r"needs vessel slots \(k_vessels > 0\)"):
        ColregsVelocityObstaclePolicy(5, 0)
    vo = ColregsVelocityObstaclePolicy(0, 1)
    obs = torch.zeros(2, 3, vo.observation_dim)
    with pytest.raises(ValueError, match=r"runs on a batch \[N, D\], got observations \(2, 3, 22\)"):
        vo.plan(obs, torch.zeros(2, 3, 2), torch.zeros(2, 3, 1), torch.zeros(2, 3, 1, dtype=torch.long))
    with pytest.raises(ValueError, match=r"match_radius must be > 0, got 0"):
        ColregsVelocityObstaclePolicy(0, 1, match_radius=0)
    assert math.isclose(vo.min_alteration, math.radians(30.0))
