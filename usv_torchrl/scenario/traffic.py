"""Seeded random traffic: vessels put on collision courses with the boat, by COLREG encounter.

``random_traffic(scenario, seed, ...)`` adds ``constant`` vessels to a map. Each one is built
backwards from a meeting: a point ``P`` at a random share (``meet_fraction``) of the boat's
nominal track (by default the straight line start -> goal, sailed at ``boat_speed``), reached
by the boat at time ``t``; the vessel's course differs from the boat's there by an angle that
makes the wanted encounter, and it starts at ``P - t * velocity``, so that both arrive at ``P``
together. On such a collision course the bearing of the vessel from the boat stays constant, so
the encounter it makes (rules 13-15, ``usv_torchrl.envs.colregs``) is the same from the first
step to the meeting. Course differences (own course 0, counter-clockwise positive) and speeds:

=====================  ============================  =============================
encounter (own role)   the vessel's course            its speed
=====================  ============================  =============================
``head_on``            reciprocal +- 3 deg            ``speed_range``
``crossing_starboard`` 70 to 135 deg (to port: it     ``speed_range``
                       comes from starboard; give
                       way)
``crossing_port``      -70 to -135 deg (stand on)     ``speed_range``
``overtaking``         0 +- 10 deg                    0.3 to 0.6 x ``boat_speed``
``overtaken``          0 +- 10 deg                    1.5 to 2.0 x ``boat_speed``
=====================  ============================  =============================

The bounds keep every draw inside its rule for a boat at ``boat_speed`` and a vessel up to
1.4 x its speed (``speed_range`` is checked against that): e.g. a crossing's course difference
of at least 70 deg keeps it from being an overtaking. The boat of ``USVEnv`` starts at rest
and does not sail a straight line on a map with obstacles (pass its planned route as ``track``),
so the encounters are nominal. They are laid out for the forward direction (start -> goal).
Coordinates are rounded to 1 mm and angles to 1e-3 deg; vessels may start outside the water.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping, Sequence

import numpy as np

from usv_torchrl.scenario.generator import GenerationError
from usv_torchrl.scenario.ranges import count_range, number_range
from usv_torchrl.scenario.schema import Scenario, ScenarioError, Vessel
from usv_torchrl.scenario.tracks import rounded, track_of, track_point

__all__ = ["ENCOUNTER_KINDS", "TRAFFIC_SEED_TAG", "random_traffic"]

#: The encounters ``random_traffic`` draws, named by the boat's role.
ENCOUNTER_KINDS = ("head_on", "crossing_starboard", "crossing_port", "overtaking", "overtaken")
#: Fastest vessel of a head-on or crossing encounter, as a multiple of the boat's speed, for which
#: the course bounds above keep the encounter in its rule.
MAX_CROSSING_SPEED_RATIO = 1.4
#: The last entry of a generated map's traffic seed (``[seed, map number, TRAFFIC_SEED_TAG]``, training
#: pools and suites alike): its vessels draw from a stream apart from its obstacles' and its current's.
TRAFFIC_SEED_TAG = 13
_DRAWS_PER_VESSEL = 50
def _course_and_speed(rng: np.random.Generator, kind: str, speed_range, boat_speed: float) -> tuple[float, float]:
    """The vessel's course relative to the boat's (deg) and its speed, for encounter ``kind``."""
    if kind == "head_on":
        return 180.0 + rng.uniform(-3.0, 3.0), rng.uniform(*speed_range)
    if kind in ("crossing_starboard", "crossing_port"):
        side = 1.0 if kind == "crossing_starboard" else -1.0
        return side * rng.uniform(70.0, 135.0), rng.uniform(*speed_range)
    factor = (0.3, 0.6) if kind == "overtaking" else (1.5, 2.0)
    return rng.uniform(-10.0, 10.0), boat_speed * rng.uniform(*factor)


def random_traffic(
    scenario: Scenario,
    seed: int | Sequence[int],
    n_vessels: int | tuple[int, int] = (2, 8),
    encounters: Mapping[str, float] | None = None,
    speed_range: tuple[float, float] = (0.3, 1.0),
    radius_range: tuple[float, float] = (0.3, 0.6),
    boat_speed: float = 1.0,
    meet_fraction: tuple[float, float] = (0.3, 0.8),
    track: Sequence[Sequence[float]] | None = None,
) -> Scenario:
    """``scenario`` with random vessels added (its own vessels kept), validated.

    ``encounters`` weighs the kinds of ``ENCOUNTER_KINDS`` (default: all equally); ``n_vessels``
    is a count or a ``(lo, hi)`` range; ``track`` the boat's nominal path (``[[x, y], ...]``,
    start first; default the straight line start -> goal); ``seed`` an int or a sequence of ints
    (``numpy.random.default_rng``'s entropy). The same arguments give the same vessels. Raises
    ``GenerationError`` when a vessel cannot be placed clear of the start and goal.
    """
    lo_n, hi_n = count_range(n_vessels, "n_vessels", 0)
    weights = dict.fromkeys(ENCOUNTER_KINDS, 1.0) if encounters is None else dict(encounters)
    unknown = set(weights) - set(ENCOUNTER_KINDS)
    if unknown or not weights or any(not (w >= 0) for w in weights.values()) or not sum(weights.values()) > 0:
        raise ValueError(f"encounters must weigh some of {ENCOUNTER_KINDS} with weights >= 0, got {encounters!r}")
    speed_range = number_range(speed_range, "speed_range", 0.0, lo_strict=True)
    radius_range = number_range(radius_range, "radius_range", 0.0, lo_strict=True)
    meet_lo, meet_hi = number_range(meet_fraction, "meet_fraction", 0.0, lo_strict=True)
    if not (isinstance(boat_speed, numbers.Real) and boat_speed > 0):
        raise ValueError(f"boat_speed must be > 0, got {boat_speed!r}")
    if speed_range[1] > MAX_CROSSING_SPEED_RATIO * boat_speed:
        raise ValueError(f"speed_range reaches {speed_range[1]:g} m/s, beyond {MAX_CROSSING_SPEED_RATIO:g} x "
                         f"boat_speed {boat_speed:g}: a crossing that fast may classify as another rule")
    if meet_hi > 1.0:
        raise ValueError(f"meet_fraction must lie in (0, 1], got {meet_fraction!r}")
    path, length = track_of(scenario, track)

    rng = np.random.default_rng(seed)
    kinds = [k for k in ENCOUNTER_KINDS if weights.get(k, 0.0) > 0]
    p = np.array([weights[k] for k in kinds]) / sum(weights[k] for k in kinds)
    count = int(rng.integers(lo_n, hi_n + 1))
    vessels = list(scenario.vessels)
    for i in range(count):
        kind = kinds[int(rng.choice(len(kinds), p=p))]
        problem = None
        for _ in range(_DRAWS_PER_VESSEL):
            s = rng.uniform(meet_lo, meet_hi) * length
            meet, direction = track_point(path, s)
            own_course = math.atan2(direction[1], direction[0])
            relative, speed = _course_and_speed(rng, kind, speed_range, boat_speed)
            course = own_course + math.radians(relative)
            t = s / boat_speed
            start = meet - speed * t * np.array([math.cos(course), math.sin(course)])
            heading = (math.degrees(course) + 180.0) % 360.0 - 180.0
            vessel = Vessel(start=(rounded(start[0]), rounded(start[1])), heading_deg=rounded(heading),
                            speed=rounded(speed), radius=rounded(rng.uniform(*radius_range)))
            try:
                candidate = dataclasses.replace(scenario, vessels=(*vessels, vessel))
                candidate.validate(check_path=False)
            except ScenarioError as e:
                problem = e.problem
                continue
            vessels.append(vessel)
            break
        else:
            raise GenerationError(f"could not place vessel {i} ({kind}) in {_DRAWS_PER_VESSEL} draws: {problem}",
                                  source=scenario.name or "<scenario>", field="vessels")
    return dataclasses.replace(scenario, vessels=tuple(vessels))
