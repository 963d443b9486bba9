"""The free water of a scenario: what "collision-free" means, for validation and the planner alike.

* every obstacle is grown by ``safety_radius + CLEARANCE_TOL``; circles become circumscribed
  regular polygons and polygons are grown with mitred corners, so the planning obstacles
  *contain* the true ones and a path in the free water is always really collision-free;
* the free water is ``box(0, 0, W, H)`` minus the union of the planning obstacles; only the
  connected component that holds the start matters.

The tiny ``CLEARANCE_TOL`` closes zero-width gaps (two cells touching at a corner, a rect
ending exactly at the edge of the water) that a point boat could otherwise "pass" and
keeps the path strictly off the obstacles; it lengthens paths by ~1e-6 m per bend.

:meth:`Scenario.validate` checks that start and goal share a component (:func:`path_exists`);
the reference planner (``usv_torchrl.planning.shortest_path``) searches that component. Both read
the same cached components (:func:`water_components`), so a map is grown and split once.
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import shapely
from shapely.geometry import Point
from shapely.geometry.polygon import orient

from usv_torchrl.scenario.errors import ScenarioError

if TYPE_CHECKING:  # annotations only: the schema imports this module
    from usv_torchrl.scenario.schema import Scenario

__all__ = [
    "CLEARANCE_TOL",
    "DEFAULT_CIRCLE_SEGMENTS",
    "NoPathError",
    "component_of",
    "free_water",
    "map_key",
    "obstacle_geometries",
    "passage_exists",
    "path_exists",
    "water_components",
]

#: Number of sides of the circumscribed polygon that stands in for a circle in the planner.
DEFAULT_CIRCLE_SEGMENTS = 32
#: Extra inflation of every obstacle in the planner (m), see the module docstring.
CLEARANCE_TOL = 1e-6


class NoPathError(ScenarioError):
    """The goal cannot be reached from the start without collision."""


def obstacle_geometries(
    scenario: Scenario, circle_segments: int = DEFAULT_CIRCLE_SEGMENTS, tol: float = CLEARANCE_TOL
) -> list:
    """The planning obstacles: each one grown by ``safety_radius + tol``, as shapely polygons."""
    inflate = scenario.safety_radius + tol
    return [o.to_shapely(inflate=inflate, circle_segments=circle_segments) for o in scenario.obstacles]


def map_key(scenario: Scenario, circle_segments: int):
    """What the free water depends on (not start/goal), so a map and its reverse share it."""
    return (scenario.size, scenario.obstacles, scenario.safety_radius, int(circle_segments))


@lru_cache(maxsize=128)
def water_components(key, margin: float = 0.0) -> tuple:
    """Connected components of the free water of ``map_key(...)``, oriented (shell CCW, holes CW),
    prepared. ``margin`` grows the water outwards (the extremitypathfinder backend needs it)."""
    (w, h), obstacles, safety, segments = key
    inflate = safety + CLEARANCE_TOL
    geoms = [o.to_shapely(inflate=inflate, circle_segments=segments) for o in obstacles]
    water = shapely.box(-margin, -margin, w + margin, h + margin)
    if geoms:
        water = water.difference(shapely.unary_union(geoms))
    parts = shapely.get_parts(water)
    comps = []
    for part in parts:
        if isinstance(part, shapely.Polygon) and not part.is_empty and part.area > 0:
            part = orient(part, sign=1.0)
            shapely.prepare(part)
            comps.append(part)
    return tuple(comps)


def free_water(scenario: Scenario, circle_segments: int = DEFAULT_CIRCLE_SEGMENTS):
    """The free water (a shapely Polygon or MultiPolygon) the planner works in."""
    comps = water_components(map_key(scenario, circle_segments))
    return shapely.MultiPolygon(comps) if len(comps) != 1 else comps[0]


def component_of(comps: tuple, point) -> int | None:
    """Index of the component of ``comps`` that covers ``point``, or None."""
    p = Point(point)
    for i, c in enumerate(comps):
        if c.covers(p):
            return i
    return None


def path_exists(scenario: Scenario, circle_segments: int = DEFAULT_CIRCLE_SEGMENTS) -> bool:
    """Whether start and goal lie in the same component of the free water.

    This is exactly when ``shortest_path`` succeeds, at a fraction of its cost (no
    visibility graph), which is what validation and the generator need.
    """
    return passage_exists(scenario, 0.0, circle_segments)


def passage_exists(scenario: Scenario, width: float, circle_segments: int = DEFAULT_CIRCLE_SEGMENTS) -> bool:
    """Whether a route from start to goal passes only gaps at least ``width`` m wide.

    Every planning obstacle grows by a further ``width / 2`` and start and goal must share a
    component of what water is left: a gap between two obstacles must be at least ``width``
    wide, one between an obstacle and the edge of the water half that (the edge does not grow),
    and start and goal must lie ``width / 2`` clear of every obstacle. ``width = 0`` is
    :func:`path_exists`.
    """
    if not width >= 0.0:
        raise ValueError(f"width must be >= 0, got {width!r}")
    key = (scenario.size, scenario.obstacles, scenario.safety_radius + 0.5 * width, int(circle_segments))
    comps = water_components(key)
    i = component_of(comps, scenario.start)
    return i is not None and comps[i].covers(Point(scenario.goal))
