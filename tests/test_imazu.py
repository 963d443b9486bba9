"""The Imazu suite (conf/suites/imazu/): 22 files that load, cite their source, match the courses
TUD_RL lists for each case, put every target on a collision course with the own ship, and make the
encounter the case is (``usv_torchrl.envs.colregs`` at t = 0); the committed script writes them."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest
import torch

from usv_torchrl.envs.colregs import Encounter, classify_encounter, encounter_angles
from usv_torchrl.envs.vessels import closest_approach
from usv_torchrl.resources import conf_dir
from usv_torchrl.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
FOLDER = conf_dir() / "suites" / "imazu"

# TUD_RL (tud_rl/envs/_envs/Imazu.py): the targets' courses, deg clockwise from north, own ship 0;
# the first target of the overtaking cases is the slow one. Written out here, not read from the script.
COURSES = {
    1: (180,), 2: (270,), 3: (0,), 4: (45,),
    5: (180, -90), 6: (-10, -45), 7: (0, -45), 8: (180, -90), 9: (-30, -90), 10: (-90, 15), 11: (90, -30),
    12: (-45, -10),
    13: (180, 10, 45), 14: (-10, -45, -90), 15: (0, -45, -90), 16: (45, 90, -90), 17: (0, 10, -45),
    18: (-135, -15, -30), 19: (15, -15, -135), 20: (0, -15, -90), 21: (-15, 15, -90), 22: (0, -45, -90),
}
SLOW = {3, 7, 15, 17, 20, 22}
H, G, S, V = Encounter.HEAD_ON, Encounter.CROSSING_GIVE_WAY, Encounter.CROSSING_STAND_ON, Encounter.OVERTAKING
# The own ship's role per target, by hand from the rules (colregs.py): a reciprocal course is head-on;
# a target on the starboard side (courses -135..-10 clockwise, i.e. it comes from starboard) makes
# the own ship give way; one from port (10..90) lets it stand on; the slow one ahead is overtaken.
ROLES = {
    1: (H,), 2: (G,), 3: (V,), 4: (S,),
    5: (H, G), 6: (G, G), 7: (V, G), 8: (H, G), 9: (G, G), 10: (G, S), 11: (S, G), 12: (G, G),
    13: (H, S, S), 14: (G, G, G), 15: (V, G, G), 16: (S, S, G), 17: (V, S, G), 18: (G, G, G), 19: (S, G, G),
    20: (V, G, G), 21: (G, S, G), 22: (V, G, G),
}
TCPA, MEET = 15.0, (18.0, 18.0)


def _load(n: int) -> Scenario:
    return Scenario.from_yaml(FOLDER / f"imazu_{n:02d}.yaml")


def _wrap(deg: float) -> float:
    return (deg + 180.0) % 360.0 - 180.0


def test_the_folder_holds_the_22_cases_and_each_cites_its_source():
    assert sorted(p.name for p in FOLDER.iterdir()) == [f"imazu_{n:02d}.yaml" for n in range(1, 23)]
    for n in range(1, 23):
        text = (FOLDER / f"imazu_{n:02d}.yaml").read_text()
        assert f"Imazu (1987) encounter case {n}," in text and "tud_rl/envs/_envs/Imazu.py" in text
        s = _load(n)
        assert s.name == f"imazu_{n:02d}" and s.obstacles == () and s.current is None
        assert len(s.vessels) == (1 if n <= 4 else 2 if n <= 12 else 3)
        assert s.start == (3.0, 18.0) and s.goal == (38.0, 18.0)  # own ship east, 15 m to the meeting point


@pytest.mark.parametrize("n", range(1, 23))
def test_geometry_matches_the_listed_courses_and_bearings(n):
    s = _load(n)
    own = torch.tensor(s.start, dtype=torch.float64)
    for k, (v, psi, role) in enumerate(zip(s.vessels, COURSES[n], ROLES[n])):
        slow = k == 0 and n in SLOW
        assert v.behaviour == "constant" and v.radius == 0.5 and v.speed == (0.6 if slow else 1.0)
        # course: clockwise from north with the own ship at 0 -> counter-clockwise from the own course (+x)
        assert v.heading_deg == pytest.approx(_wrap(-psi), abs=1e-9)
        bearing, difference = encounter_angles(own, torch.tensor(0.0, dtype=torch.float64),
                                               torch.tensor(v.start, dtype=torch.float64),
                                               torch.tensor(math.radians(v.heading_deg), dtype=torch.float64))
        # both reach the meeting point together: a same-speed target's bearing is half its course minus 90
        # deg (an isosceles triangle); the slow target is dead ahead
        expected = 0.0 if slow else _wrap((-psi % 360.0) / 2.0 - 90.0)
        assert float(bearing) == pytest.approx(expected, abs=0.01), (n, k)
        assert float(difference) == pytest.approx(_wrap(-psi), abs=1e-6)
        assert Encounter(int(classify_encounter(bearing, difference))) == role, (n, k)


@pytest.mark.parametrize("n", range(1, 23))
def test_every_target_is_on_a_collision_course_at_the_meeting_point(n):
    s = _load(n)
    for v in s.vessels:
        c = math.radians(v.heading_deg)
        at = (v.start[0] + v.speed * TCPA * math.cos(c), v.start[1] + v.speed * TCPA * math.sin(c))
        assert math.dist(at, MEET) < 2e-3
        # with the own ship at 1 m/s east: CPA 0 (to the 1 mm rounding) after 15 s
        rel = torch.tensor(v.start, dtype=torch.float64) - torch.tensor(s.start, dtype=torch.float64)
        w = torch.tensor([v.speed * math.cos(c) - 1.0, v.speed * math.sin(c)], dtype=torch.float64)
        dcpa, tcpa = closest_approach(rel, w)
        assert float(dcpa) < 2e-3 and float(tcpa) == pytest.approx(TCPA, abs=0.01)


def test_the_committed_script_writes_these_files():
    spec = importlib.util.spec_from_file_location("make_imazu", ROOT / "scripts" / "make_imazu.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.CASES == COURSES and set(module.SLOW_FIRST) == SLOW
    for n in range(1, 23):
        assert module.case(n) == _load(n)
        lines = (FOLDER / f"imazu_{n:02d}.yaml").read_text().splitlines()
        assert [line[2:] for line in lines if line.startswith("# ")] == module.header(n).splitlines()
