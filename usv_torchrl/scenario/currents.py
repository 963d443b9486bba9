"""Seeded random currents: Rankine vortices on the boat's track, plus a drift, within a speed budget.

``random_current(scenario, seed, ...)`` gives a map a ``current:`` section (``Current``: a uniform
drift and ``n_vortices`` Rankine cores; the field is ``usv_torchrl.envs.currents``). Each map draws

* a **speed budget** ``B`` from ``speed_range`` (m/s): the current's speed bound,
  ``Current.max_speed_bound`` (the drift plus every vortex at its core edge), never exceeds it, so
  no point of the water flows faster than ``B``. ``speed_range`` may reach at most
  ``MAX_CURRENT_RATIO`` (0.6) x ``boat_speed`` (issue 13: currents up to 0.6 x the boat's top speed);
* the drift's share of ``B`` from ``drift_share`` (its direction uniform), the rest split among
  the vortices by a flat Dirichlet draw (so any vortex may dominate);
* per vortex: a core radius from ``core_radius_range``, a centre at a random share
  (``along``) of the boat's nominal track (default the straight line start -> goal; pass the
  planned route), moved sideways by up to ``offset`` core radii, and a random sense of rotation.
  A vortex of peak speed ``p`` and core radius ``R`` has strength (circulation) ``2 pi R p``.

Coordinates and radii are rounded to 1 mm, and strengths and drift components towards zero to
1e-3, so rounding never raises the speed bound above ``B``. The same arguments give the same
current.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Sequence

import numpy as np

from usv_torchrl.scenario.ranges import count_range, number_range
from usv_torchrl.scenario.schema import Current, Scenario, Vortex
from usv_torchrl.scenario.tracks import DECIMALS, rounded, track_of, track_point

__all__ = ["CURRENT_SEED_TAG", "MAX_CURRENT_RATIO", "random_current"]

#: Fastest current the generator makes, as a multiple of the boat's top speed.
MAX_CURRENT_RATIO = 0.6
#: The last entry of a generated map's current seed (``[seed, map number, CURRENT_SEED_TAG]``, training
#: pools and suites alike): apart from its obstacles' and its traffic's streams.
CURRENT_SEED_TAG = 17


def _toward_zero(x: float) -> float:
    scale = 10.0**DECIMALS
    return math.trunc(float(x) * scale) / scale


def random_current(
    scenario: Scenario,
    seed: int | Sequence[int],
    n_vortices: int | tuple[int, int] = (1, 3),
    speed_range: tuple[float, float] = (0.3, 0.6),
    drift_share: tuple[float, float] = (0.0, 0.3),
    core_radius_range: tuple[float, float] = (1.0, 3.0),
    along: tuple[float, float] = (0.2, 0.8),
    offset: float = 1.0,
    boat_speed: float = 1.0,
    track: Sequence[Sequence[float]] | None = None,
) -> Scenario:
    """``scenario`` with a random ``current`` (replacing any it had), validated.

    See the module docstring for what is drawn. ``seed`` is an int or a sequence of ints
    (``numpy.random.default_rng``'s entropy); ``track`` the boat's nominal path (``[[x, y], ...]``,
    start first). Raises ``ValueError`` for arguments out of range, e.g. a ``speed_range`` beyond
    ``MAX_CURRENT_RATIO x boat_speed``.
    """
    lo_n, hi_n = count_range(n_vortices, "n_vortices", 1)
    if not (isinstance(boat_speed, numbers.Real) and math.isfinite(boat_speed) and boat_speed > 0):
        raise ValueError(f"boat_speed must be > 0, got {boat_speed!r}")
    speed_lo, speed_hi = number_range(speed_range, "speed_range", 0.0)
    if speed_hi > MAX_CURRENT_RATIO * boat_speed:
        raise ValueError(f"speed_range reaches {speed_hi:g} m/s, beyond {MAX_CURRENT_RATIO:g} x boat_speed "
                         f"{boat_speed:g} (currents up to {MAX_CURRENT_RATIO:g} x the boat's top speed)")
    drift_lo, drift_hi = number_range(drift_share, "drift_share", 0.0, 1.0)
    r_lo, r_hi = number_range(core_radius_range, "core_radius_range", 0.01)
    along_lo, along_hi = number_range(along, "along", 0.0, 1.0)
    if not (isinstance(offset, numbers.Real) and math.isfinite(offset) and offset >= 0):
        raise ValueError(f"offset must be a finite number >= 0, got {offset!r}")
    path, length = track_of(scenario, track)

    rng = np.random.default_rng(seed)
    n = int(rng.integers(lo_n, hi_n + 1))
    budget = rng.uniform(speed_lo, speed_hi)
    drift = budget * rng.uniform(drift_lo, drift_hi)
    drift_angle = rng.uniform(-math.pi, math.pi)
    peaks = (budget - drift) * rng.dirichlet(np.ones(n))
    vortices = []
    for peak in peaks:
        radius = rounded(rng.uniform(r_lo, r_hi))
        centre, direction = track_point(path, rng.uniform(along_lo, along_hi) * length)
        centre = centre + rng.uniform(-offset, offset) * radius * np.array([-direction[1], direction[0]])
        sense = 1.0 if rng.random() < 0.5 else -1.0
        vortices.append(Vortex(center=(rounded(centre[0]), rounded(centre[1])),
                               strength=_toward_zero(sense * 2.0 * math.pi * radius * peak), radius=radius))
    uniform = (_toward_zero(drift * math.cos(drift_angle)), _toward_zero(drift * math.sin(drift_angle)))
    out = dataclasses.replace(scenario, current=Current(uniform=uniform, vortices=tuple(vortices)))
    return out.validate(source=scenario.name or "<scenario>", check_path=False)
