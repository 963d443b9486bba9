"""COLREG encounter classification (rules 13-15): each rule's boundary angles, both sides of them.

Angles in degrees, counter-clockwise positive (a positive bearing is to port). ``role(b, a)``
classifies the encounter where the other vessel bears ``b`` from one's bow and one bears ``a``
from the other's bow (the aspect), through the course difference ``b + 180 - a``.
"""

from __future__ import annotations

import math

import pytest
import torch

from usv_torchrl.envs.colregs import (
    ABAFT_BEAM,
    HEAD_ON_TOLERANCE,
    Encounter,
    classify_encounter,
    encounter_angles,
    wrap_degrees,
)

E = Encounter
EPS = 1e-3


def role(bearing: float, aspect: float) -> Encounter:
    b = torch.tensor(bearing, dtype=torch.float64)
    return Encounter(int(classify_encounter(b, wrap_degrees(b + 180.0 - aspect))))


CASES = {
    # rule 14: head-on, each sees the other within 6 deg of ahead
    "reciprocal, dead ahead": (0.0, 0.0, E.HEAD_ON),
    "head-on edge, port": (HEAD_ON_TOLERANCE, HEAD_ON_TOLERANCE, E.HEAD_ON),
    "head-on edge, starboard": (-HEAD_ON_TOLERANCE, -HEAD_ON_TOLERANCE, E.HEAD_ON),
    "past the edge to starboard: crossing, give way": (-HEAD_ON_TOLERANCE - EPS, 0.0, E.CROSSING_GIVE_WAY),
    "past the edge to port: crossing, stand on": (HEAD_ON_TOLERANCE + EPS, 0.0, E.CROSSING_STAND_ON),
    "ahead but not reciprocal: dead ahead gives way": (0.0, HEAD_ON_TOLERANCE + EPS, E.CROSSING_GIVE_WAY),
    # rule 15: crossing, by side, to 22.5 deg abaft the beam
    "starboard bow": (-45.0, 60.0, E.CROSSING_GIVE_WAY),
    "starboard, at 22.5 abaft the beam": (-ABAFT_BEAM, 60.0, E.CROSSING_GIVE_WAY),
    "port bow": (45.0, -60.0, E.CROSSING_STAND_ON),
    "port, at 22.5 abaft the beam": (ABAFT_BEAM, -60.0, E.CROSSING_STAND_ON),
    # rule 13: overtaking, from more than 22.5 deg abaft the other's beam
    "overtaking from dead astern": (0.0, 180.0 - EPS, E.OVERTAKING),
    "overtaking, just abaft the sector's edge": (10.0, ABAFT_BEAM + EPS, E.OVERTAKING),
    "on the sector's edge: crossing, not overtaking": (10.0, ABAFT_BEAM, E.CROSSING_STAND_ON),
    "overtaking on the other's port quarter": (-30.0, -ABAFT_BEAM - EPS, E.OVERTAKING),
    "overtaking, other just forward of one's beam": (-(90.0 - EPS), 150.0, E.OVERTAKING),
    "other on one's beam: crossing, not overtaking": (-90.0, 150.0, E.CROSSING_GIVE_WAY),
    # rule 13 from the other side: one is overtaken (stand on)
    "overtaken from dead astern": (-180.0, 0.0, E.OVERTAKEN),
    "overtaken, just inside the stern sector": (ABAFT_BEAM + EPS, 20.0, E.OVERTAKEN),
    "overtaken from the starboard quarter": (-ABAFT_BEAM - EPS, -80.0, E.OVERTAKEN),
    "abaft the beam, drawing apart": (150.0, 90.0, E.NONE),
    "abaft the beam, the other going away": (-150.0, 170.0, E.NONE),
}


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_boundary_angles(case):
    bearing, aspect, want = CASES[case]
    assert role(bearing, aspect) == want


def test_the_two_ships_of_an_encounter_get_matching_roles():
    # own ship at the origin going east (course 0); the other ahead or on the bow; each classifies the other
    meetings = {
        "head-on": ((10.0, 0.0), 180.0, E.HEAD_ON, E.HEAD_ON),
        "crossing from starboard": ((10.0, -10.0), 90.0, E.CROSSING_GIVE_WAY, E.CROSSING_STAND_ON),
        "overtaking": ((10.0, 0.5), 0.0, E.OVERTAKING, E.OVERTAKEN),
    }
    for name, (pos, course_deg, mine, theirs) in meetings.items():
        own, other = torch.zeros(2), torch.tensor(pos)
        own_course, other_course = torch.tensor(0.0), torch.tensor(math.radians(course_deg))
        got_mine = classify_encounter(*encounter_angles(own, own_course, other, other_course))
        got_theirs = classify_encounter(*encounter_angles(other, other_course, own, own_course))
        assert (Encounter(int(got_mine)), Encounter(int(got_theirs))) == (mine, theirs), name


def test_encounter_angles_and_batching():
    own = torch.tensor([[0.0, 0.0], [5.0, 5.0]])
    other = torch.tensor([[0.0, 10.0], [5.0, 0.0]])
    bearing, diff = encounter_angles(own, torch.tensor([0.0, math.pi / 2]), other, torch.tensor([-math.pi / 2, 0.0]))
    # north of an eastbound ship: 90 deg to port; south of a northbound one: dead astern (-180)
    assert torch.allclose(bearing, torch.tensor([90.0, -180.0])) and torch.allclose(diff, torch.tensor([-90.0, -90.0]))
    roles = classify_encounter(torch.tensor([[0.0], [45.0]]), torch.tensor([180.0, 0.0]))
    assert roles.shape == (2, 2) and roles.dtype == torch.long
