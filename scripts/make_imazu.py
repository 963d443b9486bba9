"""Write the 22 Imazu encounter cases as scenario files, conf/suites/imazu/imazu_<NN>.yaml.

    .venv/bin/python scripts/make_imazu.py            # rewrite conf/suites/imazu/*.yaml
    .venv/bin/python scripts/make_imazu.py --check    # fail if a file differs from what it would write

Source: the 22 situations of Imazu (1987) as TUD_RL sets them up (github.com/MarWaltz/TUD_RL,
tud_rl/envs/_envs/Imazu.py, after Sawada et al. 2021, JMST): the own ship heads north (course 0),
every target ship keeps a constant course and speed, and all of them reach one meeting point at the
same time TCPA (80 s there). Targets sail at the own ship's speed, except the one being overtaken
(TS1 of cases 3, 7, 15, 17, 20, 22), which TUD_RL drives with a third of the thrust (tau_u 1 N
instead of 3 N); our estimate from CyberShip II's surge damping (Skjetne et al. 2004: 0.43 against
0.69 m/s) is about 0.6 x the speed, the factor used here.

Scaled to this boat (top speed 1 m/s, turning radius about 2.9 m at 20 deg/s): speed 1 m/s, the
meeting ``TCPA`` = 15 s ahead (15 m, five turning radii), target hulls of radius 0.5 m, open water
41 x 36 m with the meeting point 15 m from the start; the goal lies 20 m beyond the meeting point
(TUD_RL puts it as far beyond as the start is before, 15 m: where the head-on target starts, and a
scenario refuses a hull on its goal). TUD_RL's courses are clockwise from north with the own ship at
0; here the own ship sails +x, so a target's course is ``-psi`` (counter-clockwise from +x).

TUD_RL's case 8 has the same courses as its case 5, and case 22 the same as case 15 (there all
targets meet at one point, so the courses alone make a case): those files are alike but for their
names. The boat of ``USVEnv`` starts at rest and reaches 1 m/s after its second step, 0.2 m behind
the nominal own ship, so it meets the targets 0.2 s late: still within every hull.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import torch

from usv_torchrl.envs.colregs import Encounter, classify_encounter, encounter_angles
from usv_torchrl.scenario import Scenario, Vessel

OUT = Path(__file__).resolve().parents[1] / "conf" / "suites" / "imazu"

#: case -> the target ships' courses (deg, clockwise from north, own ship 0), TUD_RL's Imazu.py
CASES: dict[int, tuple[float, ...]] = {
    1: (180,), 2: (270,), 3: (0,), 4: (45,),
    5: (180, -90), 6: (-10, -45), 7: (0, -45), 8: (180, -90), 9: (-30, -90), 10: (-90, 15), 11: (90, -30),
    12: (-45, -10),
    13: (180, 10, 45), 14: (-10, -45, -90), 15: (0, -45, -90), 16: (45, 90, -90), 17: (0, 10, -45),
    18: (-135, -15, -30), 19: (15, -15, -135), 20: (0, -15, -90), 21: (-15, 15, -90), 22: (0, -45, -90),
}
#: cases whose first target is slower (it is being overtaken)
SLOW_FIRST = (3, 7, 15, 17, 20, 22)
SLOW_FACTOR = 0.6
SPEED = 1.0  # m/s, the own ship's and every other target's
TCPA = 15.0  # s
HULL = 0.5  # m
SIZE = (41.0, 36.0)
MEET = (18.0, 18.0)
BEYOND = 20.0  # m, meeting point -> goal


def _r(x: float) -> float:
    return round(x, 3) + 0.0  # + 0.0: no -0.0 in the files


def case(number: int) -> Scenario:
    """Imazu case ``number`` (1-22) as a scenario."""
    vessels = []
    for k, psi in enumerate(CASES[number]):
        speed = SPEED * (SLOW_FACTOR if k == 0 and number in SLOW_FIRST else 1.0)
        course = math.radians(-psi)  # clockwise from north (own course) -> counter-clockwise from +x
        start = (MEET[0] - speed * TCPA * math.cos(course), MEET[1] - speed * TCPA * math.sin(course))
        heading = (-psi + 180.0) % 360.0 - 180.0
        vessels.append(Vessel(start=(_r(start[0]), _r(start[1])), heading_deg=_r(heading), speed=speed, radius=HULL))
    return Scenario(size=SIZE, start=(MEET[0] - SPEED * TCPA, MEET[1]), goal=(MEET[0] + BEYOND, MEET[1]),
                    vessels=tuple(vessels), name=f"imazu_{number:02d}").validate(source=f"imazu case {number}")


def roles(s: Scenario) -> list[str]:
    """The own ship's role towards each target at t = 0 (``usv_torchrl.envs.colregs``)."""
    def t(x):
        return torch.tensor(x, dtype=torch.float64)

    out = []
    for v in s.vessels:
        angles = encounter_angles(t(s.start), t(0.0), t(v.start), t(math.radians(v.heading_deg)))
        out.append(Encounter(int(classify_encounter(*angles))).name.lower())
    return out


def header(number: int) -> str:
    courses = ", ".join(f"TS{k + 1} {psi:g}" for k, psi in enumerate(CASES[number]))
    role = ", ".join(f"TS{k + 1} {r}" for k, r in enumerate(roles(case(number))))
    slow = f"; TS1 at {SLOW_FACTOR:g} x speed (overtaken)" if number in SLOW_FIRST else ""
    return (f"Imazu (1987) encounter case {number}, as set up in TUD_RL (github.com/MarWaltz/TUD_RL,\n"
            "tud_rl/envs/_envs/Imazu.py; Sawada et al. 2021, JMST). Written by scripts/make_imazu.py.\n"
            f"Target courses there (deg, clockwise from north, own ship 0): {courses}{slow}.\n"
            f"Scaled: own ship east (+x) at {SPEED:g} m/s, every ship at the meeting point "
            f"{list(MEET)} after {TCPA:g} s.\n"
            f"The own ship's role at t = 0 (usv_torchrl/envs/colregs.py): {role}.")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the files instead of writing them")
    args = parser.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    stale = []
    for n in CASES:
        path = OUT / f"imazu_{n:02d}.yaml"
        if args.check:
            tmp = Path(str(path) + ".new")
            case(n).to_yaml(tmp, header=header(n))
            if not path.is_file() or path.read_text() != tmp.read_text():
                stale.append(path.name)
            tmp.unlink()
        else:
            case(n).to_yaml(path, header=header(n))
    if stale:
        print(f"differ from scripts/make_imazu.py: {', '.join(stale)}", file=sys.stderr)
        return 1
    print(f"{'checked' if args.check else 'wrote'} {len(CASES)} files in {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
