"""Seeded random scenarios, for training on many maps and for tests.

Every map returned is fully validated (the same checks as a scenario file) and solvable,
and the same arguments give the same map bit for bit: all randomness comes from one
``numpy.random.Generator`` seeded with ``seed``.
"""

from __future__ import annotations

import math

import numpy as np
from shapely.geometry import Point

from usv_torchrl.scenario.free_water import passage_exists
from usv_torchrl.scenario.ranges import count_range, number_range
from usv_torchrl.scenario.schema import MAX_COORDINATE, Circle, Polygon, Rect, Scenario, ScenarioError

__all__ = ["GenerationError", "random_scenario", "random_scenarios", "GENERATOR_KINDS"]

#: Obstacle kinds the generator can draw ("triangle" gives a :class:`Polygon`).
GENERATOR_KINDS = ("circle", "rect", "triangle")

_DECIMALS = 3  # coordinates are rounded to 1 mm so that dumped YAML stays readable
_DRAWS_PER_OBSTACLE = 50  # rejected placements (too close to start/goal) before giving up a try
_ENDPOINT_DRAWS = 1000


class GenerationError(ScenarioError):
    """No valid, solvable map was found with the given arguments."""


def _round(x: float) -> float:
    return round(float(x), _DECIMALS)


def _draw_obstacle(rng: np.random.Generator, kind: str, w: float, h: float, radius_range):
    """One obstacle of ``kind`` centred uniformly in the water, sized by ``radius_range``."""
    cx, cy = rng.uniform(0.0, w), rng.uniform(0.0, h)
    lo, hi = radius_range
    if kind == "circle":
        return Circle(center=(_round(cx), _round(cy)), radius=_round(rng.uniform(lo, hi)))
    if kind == "rect":
        hx, hy = rng.uniform(lo, hi, size=2)
        return Rect(
            min=(_round(cx - hx), _round(cy - hy)), max=(_round(cx + hx), _round(cy + hy))
        )
    # triangle: three vertices on a circle, 120 deg apart +- 30 deg, so never a sliver,
    # listed counter-clockwise.
    r = rng.uniform(lo, hi)
    angles = rng.uniform(0.0, 2 * math.pi) + np.arange(3) * (2 * math.pi / 3)
    angles = angles + rng.uniform(-math.pi / 6, math.pi / 6, size=3)
    return Polygon(
        vertices=tuple(
            (_round(cx + r * math.cos(a)), _round(cy + r * math.sin(a))) for a in angles
        )
    )


def _draw_endpoints(rng, w, h, start, goal):
    """Resolve "random" start/goal: uniform points at least half the diagonal apart."""
    if start != "random" and goal != "random":
        return start, goal
    min_gap = 0.5 * math.hypot(w, h)
    for _ in range(_ENDPOINT_DRAWS):
        s = start if start != "random" else (_round(rng.uniform(0, w)), _round(rng.uniform(0, h)))
        g = goal if goal != "random" else (_round(rng.uniform(0, w)), _round(rng.uniform(0, h)))
        if math.dist(s, g) >= min_gap:
            return s, g
    raise GenerationError(
        f"could not draw a start/goal pair at least {min_gap:.3g} m apart "
        f"(start={start!r}, goal={goal!r})",
        source="random_scenario",
    )


def random_scenario(
    seed: int,
    size=(20.0, 20.0),
    n_obstacles=(20, 40),
    kinds=("circle", "rect", "triangle"),
    radius_range=(0.4, 1.5),
    start=None,
    goal=None,
    clearance: float = 1.0,
    goal_radius: float = 0.5,
    safety_radius: float = 0.0,
    min_passage: float = 0.0,
    max_tries: int = 100,
    name: str | None = None,
) -> Scenario:
    """A random, validated, solvable scenario, reproducible from ``seed``.

    * ``n_obstacles``: an int, or an inclusive ``(lo, hi)`` range drawn per map.
    * ``kinds``: drawn uniformly per obstacle; ``radius_range`` is the circle radius, the
      rect half-width/half-height, and the triangle circumradius (m).
    * ``start`` / ``goal``: default ``(1, 1)`` and ``(W-1, H-1)``; ``"random"`` draws them
      (uniform, at least half the diagonal apart).
    * ``clearance``: obstacles (grown by ``safety_radius``) keep at least this far from the
      start and the goal, so that episodes do not begin or end squeezed against a wall.
    * ``min_passage``: the map must have a route from start to goal whose gaps between obstacles
      are all at least this wide (m; half that to the edge of the water, see
      :func:`~usv_torchrl.scenario.free_water.passage_exists`). ``0`` (the default) asks only for a
      route, as every suite and pool so far; the presets keep every gap >= 0.8 m
      (``scripts/make_presets.py``), which ``min_passage=0.8`` asks of one route. At most
      ``2 * clearance``, so that start and goal themselves pass.
    * Maps the planner cannot solve are redrawn, up to ``max_tries`` times, then
      :class:`GenerationError`.
    """
    w, h = (float(v) for v in size)
    if not (w > 0 and h > 0):
        raise ValueError(f"size must be positive, got {size!r}")
    lo_n, hi_n = count_range(n_obstacles, "n_obstacles", 0)
    kinds = tuple(kinds)
    bad = [k for k in kinds if k not in GENERATOR_KINDS]
    if not kinds or bad:
        raise ValueError(f"kinds must be a non-empty subset of {GENERATOR_KINDS}, got {kinds!r}")
    r_lo, r_hi = number_range(radius_range, "radius_range", 0.01)
    # Obstacles are centred in the water and reach past its edge by up to r_hi, plus 1 mm of
    # rounding; refused here rather than by the validation of every try (which would redraw the
    # maps that touch the bound, skewing the distribution, or fail them all after max_tries).
    reach = max(w, h) + r_hi + 10.0**-_DECIMALS
    if reach > MAX_COORDINATE:
        raise ValueError(
            f"size {size!r} with radius_range up to {r_hi:g} m puts obstacles up to {round(reach, 3)!r} m "
            f"from the origin, beyond the simulator's precision (max {MAX_COORDINATE:g} m)"
        )
    if clearance < 0:
        raise ValueError(f"clearance must be >= 0, got {clearance!r}")
    if isinstance(min_passage, bool) or not isinstance(min_passage, (int, float)) \
            or not 0.0 <= min_passage <= 2.0 * clearance:
        raise ValueError(f"min_passage must lie in [0, 2 * clearance = {2.0 * clearance:g}], got {min_passage!r}")
    if max_tries < 1:
        raise ValueError(f"max_tries must be >= 1, got {max_tries!r}")
    start = (1.0, 1.0) if start is None else start
    goal = (w - 1.0, h - 1.0) if goal is None else goal
    for label, p in (("start", start), ("goal", goal)):
        if p != "random":
            if not (0.0 <= p[0] <= w and 0.0 <= p[1] <= h):
                raise ValueError(f"{label} {p!r} lies outside the water [0, {w}] x [0, {h}]")
    name = f"random_{seed}" if name is None else name
    source = f"random_scenario(seed={seed})"

    rng = np.random.default_rng(seed)
    last_error = "no try completed"
    for _ in range(max_tries):
        s, g = _draw_endpoints(rng, w, h, start, goal)
        s, g = (float(s[0]), float(s[1])), (float(g[0]), float(g[1]))
        n = int(rng.integers(lo_n, hi_n + 1))
        keep_clear = (Point(s), Point(g))
        obstacles = []
        for _ in range(n * _DRAWS_PER_OBSTACLE):
            if len(obstacles) == n:
                break
            kind = kinds[int(rng.integers(len(kinds)))]
            obs = _draw_obstacle(rng, kind, w, h, (r_lo, r_hi))
            shape = obs.to_shapely(inflate=safety_radius)
            if all(shape.distance(p) >= clearance for p in keep_clear):
                obstacles.append(obs)
        if len(obstacles) < n:
            last_error = f"could only place {len(obstacles)} of {n} obstacles clear of start/goal"
            continue
        candidate = Scenario(
            size=(w, h),
            start=s,
            goal=g,
            obstacles=tuple(obstacles),
            goal_radius=goal_radius,
            safety_radius=safety_radius,
            name=name,
        )
        try:
            # the full file-level validation (incl. reachability), so every generated map
            # is also a valid scenario file once dumped.
            scenario = Scenario.from_dict(candidate.to_dict(), source=source, check_path=True)
        except ScenarioError as e:
            last_error = e.problem
            continue
        # after the draws, so min_passage=0 gives the maps it always gave
        if min_passage > 0.0 and not passage_exists(scenario, min_passage):
            last_error = f"no route from start to goal through gaps >= {min_passage:g} m"
            continue
        return scenario
    raise GenerationError(
        f"no valid, solvable map in {max_tries} tries (last problem: {last_error}); "
        "use fewer or smaller obstacles, a smaller clearance or more max_tries",
        source=source,
    )


def random_scenarios(n: int, seed: int, **kw) -> list[Scenario]:
    """``n`` random scenarios; the per-map seeds derive deterministically from ``seed``.

    Keyword arguments go to :func:`random_scenario`; a ``name`` gets an ``_<i>`` suffix.
    """
    seeds = np.random.SeedSequence(seed).generate_state(n, dtype=np.uint32) if n > 0 else []
    base = kw.pop("name", None)
    out = []
    for i, s in enumerate(seeds):
        nm = f"{base}_{i}" if base is not None else None
        out.append(random_scenario(int(s), name=nm, **kw))
    return out
