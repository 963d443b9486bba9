"""The scenario (map) schema: obstacles, vessels, the current, :class:`Scenario`, validation and YAML I/O.

A scenario file is the user-facing contract of the whole pipeline, so parsing is strict:
every problem is reported as a :class:`ScenarioError` whose message names the file, the
field path (``obstacles[3].circle.radius``) and what is wrong, and nothing is silently
fixed. The format is described in ``docs/scenarios.md``::

    name: paper_20x20          # optional
    size: [20, 20]             # the water spans [0, W] x [0, H] (metres)
    start: [0, 0]
    goal: [19, 19]
    goal_radius: 0.5           # optional, default 0.5
    safety_radius: 0.0         # optional, default 0
    obstacles:
      - circle: {center: [6, 5], radius: 1.0}
      - rect: {min: [9, 9], max: [11, 12]}
      - polygon: [[14, 3], [16, 3], [15, 5]]
    vessels:                   # optional: other ships, moved by the simulator
      - {start: [2, 18], heading_deg: -45, speed: 0.5, radius: 0.6, behaviour: constant}
      - {start: [18, 2], speed: 0.4, radius: 0.6, behaviour: route, waypoints: [[10, 6], [2, 8]]}
    current:                   # optional: the water's velocity field (m/s), added to the boat's motion
      uniform: [0.1, 0.0]
      vortices: [{center: [10, 10], strength: 3.0, radius: 2.0}]   # Rankine cores
    source:                    # optional: where a map made from a chart came from (from-chart writes it)
      crs: "+proj=tmerc ..."   # PROJ string of the projection whose metres the map is in
      bbox: [10.3, 63.42, 10.45, 63.47]   # lon_min, lat_min, lon_max, lat_max (degrees)
      data: OpenStreetMap land polygons (roaring-landmask 0.11.0)
      licence: OpenStreetMap contributors, ODbL   # optional
      simplify_tolerance: 1.0  # m, <= safety_radius

Constructing the dataclasses directly (as the generator does) only normalises types; call
:meth:`Scenario.validate` to run the geometric checks on such an object.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import numbers
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Union

import numpy as np
import shapely
import yaml
from shapely.geometry import LinearRing, Point
from shapely.geometry import Polygon as ShapelyPolygon
from shapely.validation import explain_validity

from usv_torchrl.scenario.errors import ScenarioError
from usv_torchrl.scenario.free_water import (
    DEFAULT_CIRCLE_SEGMENTS,
    NoPathError,
    obstacle_geometries,
    path_exists,
)

__all__ = [
    "MAX_COORDINATE",
    "Circle",
    "Rect",
    "Polygon",
    "Obstacle",
    "Scenario",
    "ScenarioError",
    "OBSTACLE_KINDS",
    "DEFAULT_CIRCLE_SEGMENTS",
    "VESSEL_BEHAVIOURS",
    "Vessel",
    "Vortex",
    "Current",
    "MapSource",
]

Point2 = tuple[float, float]

#: Largest coordinate (m) a scenario may hold: the size, and every obstacle point (a circle: centre
#: +- radius) within [-MAX_COORDINATE, MAX_COORDINATE]; start and goal lie on the water, so within it
#: too. Why: the simulator (``usv_torchrl.envs``) keeps positions and obstacles in float32, in the map's
#: own coordinates (no origin is subtracted), and every step adds a 0.1-1 m displacement to the
#: position, which float32 rounds to its spacing there: at 5e6 m the spacing is 0.5 m (a 0.707 m step
#: becomes 0.5 m), at 1e9 m a boat at full throttle does not move. The rule: float32's spacing stays
#: <= 1 mm (so one rounding errs <= 0.5 mm) on every magnitude the simulator forms from two scenario
#: coordinates (a difference, a boat one step past the edge), which stay below 2 * MAX_COORDINATE:
#: np.spacing(np.float32(x)) is 2**-10 m = 0.98 mm for 2**13 <= x < 2**14 and 2 mm from 2**14 on.
#: The factor 2 is the margin; 8192 m is 400 times the paper's maps.
MAX_COORDINATE = 8192.0  # 2**13


# --------------------------------------------------------------------------------------
# obstacles
# --------------------------------------------------------------------------------------


def _fmt(x: float) -> str:
    """Short, exact-enough rendering of a coordinate for error messages."""
    return f"{x:g}"


def _fmt_pt(p) -> str:
    return f"({_fmt(p[0])}, {_fmt(p[1])})"


def _fmt_exact(x: float) -> str:
    """Like :func:`_fmt`, but exact where ``:g`` would round (8192.000000000002 is not 8192)."""
    short = _fmt(x)
    return short if float(short) == x else repr(x)


def _precision_problem(x: float, axis: str | None = None) -> str:
    """The message for a coordinate beyond :data:`MAX_COORDINATE` (``axis``: of an obstacle point)."""
    if axis is None:
        return f"{_fmt_exact(x)} m is beyond the simulator's precision (max {_fmt(MAX_COORDINATE)} m)"
    return (f"reaches {axis} = {_fmt_exact(x)} m, beyond the simulator's precision "
            f"(max |{axis}| {_fmt(MAX_COORDINATE)} m)")


def _as_point(p) -> Point2:
    return (float(p[0]), float(p[1]))


def _mitre_inflate(geom, inflate: float):
    """Grow ``geom`` by ``inflate`` with sharp (mitred) corners.

    A mitre offset contains the exact Minkowski sum with a disk (a round buffer would be
    a polygon *inscribed* in it and so cut corners), which keeps planners conservative.
    """
    if inflate <= 0.0:
        return geom
    return geom.buffer(inflate, join_style="mitre", mitre_limit=5.0)


@dataclass(frozen=True)
class Circle:
    """A circular obstacle (island, buoy, moored boat)."""

    center: Point2
    radius: float

    kind: ClassVar[str] = "circle"

    def __post_init__(self):
        object.__setattr__(self, "center", _as_point(self.center))
        object.__setattr__(self, "radius", float(self.radius))

    def to_shapely(self, inflate: float = 0.0, circle_segments: int = DEFAULT_CIRCLE_SEGMENTS):
        """The circle grown by ``inflate`` as a *circumscribed* regular ``circle_segments``-gon.

        The vertices sit at ``R / cos(pi / n)`` so that the polygon contains the true circle
        of radius ``R = radius + inflate``: a path that avoids the polygon avoids the circle.
        """
        n = int(circle_segments)
        if n < 3:
            raise ValueError(f"circle_segments must be >= 3, got {circle_segments}")
        r = (self.radius + inflate) / math.cos(math.pi / n)
        a = np.arange(n) * (2.0 * math.pi / n)
        cx, cy = self.center
        return ShapelyPolygon(np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)]))

    def to_dict(self) -> dict:
        return {"circle": {"center": list(self.center), "radius": self.radius}}


@dataclass(frozen=True)
class Rect:
    """An axis-aligned rectangular obstacle ``[min.x, max.x] x [min.y, max.y]``."""

    min: Point2
    max: Point2

    kind: ClassVar[str] = "rect"

    def __post_init__(self):
        object.__setattr__(self, "min", _as_point(self.min))
        object.__setattr__(self, "max", _as_point(self.max))

    def to_shapely(self, inflate: float = 0.0, circle_segments: int = DEFAULT_CIRCLE_SEGMENTS):
        """The rectangle grown by ``inflate`` (mitred, so still a rectangle)."""
        (x0, y0), (x1, y1) = self.min, self.max
        return _mitre_inflate(shapely.box(x0, y0, x1, y1), inflate)

    def to_dict(self) -> dict:
        return {"rect": {"min": list(self.min), "max": list(self.max)}}


@dataclass(frozen=True)
class Polygon:
    """A simple polygonal obstacle, >= 3 vertices, either winding, ring not closed."""

    vertices: tuple[Point2, ...]

    kind: ClassVar[str] = "polygon"

    def __post_init__(self):
        object.__setattr__(self, "vertices", tuple(_as_point(v) for v in self.vertices))

    def to_shapely(self, inflate: float = 0.0, circle_segments: int = DEFAULT_CIRCLE_SEGMENTS):
        """The polygon grown by ``inflate`` with mitred corners (conservative)."""
        return _mitre_inflate(ShapelyPolygon(self.vertices), inflate)

    def to_dict(self) -> dict:
        return {"polygon": [list(v) for v in self.vertices]}


Obstacle = Union[Circle, Rect, Polygon]
OBSTACLE_KINDS: dict[str, type] = {"circle": Circle, "rect": Rect, "polygon": Polygon}


def _obstacle_reach(o: Obstacle) -> tuple[str, float]:
    """The axis and the coordinate of ``o`` farthest from the origin (a circle: centre +- radius)."""
    if isinstance(o, Circle):
        (cx, cy), r = o.center, o.radius
        pts = [(cx - r, cy), (cx + r, cy), (cx, cy - r), (cx, cy + r)]
    else:
        pts = [o.min, o.max] if isinstance(o, Rect) else list(o.vertices)
    return max(((name, p[axis]) for p in pts for axis, name in ((0, "x"), (1, "y"))), key=lambda t: abs(t[1]))


# --------------------------------------------------------------------------------------
# vessels and the current
# --------------------------------------------------------------------------------------

#: How a vessel moves: ``constant`` keeps its course and speed; ``route`` heads for each of its
#: waypoints in turn at its speed, then keeps the course of its last leg; ``give_way`` holds its
#: course like a constant vessel but keeps the COLREGs itself with respect to the boat (alters to
#: starboard when the boat is on its starboard side in a crossing or meets it head-on, stands on
#: otherwise, returns to its course when clear; ``usv_torchrl.envs.vessels``).
VESSEL_BEHAVIOURS = ("constant", "route", "give_way")
#: The behaviours whose ``heading_deg`` is their (base) course and that have no waypoints.
COURSE_BEHAVIOURS = ("constant", "give_way")


@dataclass(frozen=True)
class Vessel:
    """Another ship: a disk of ``radius`` moving at ``speed`` (m/s) from ``start``.

    ``heading_deg`` (world angle, counter-clockwise from +x) is the course of a ``constant``
    vessel and the base course of a ``give_way`` one (it returns to it after giving way); a
    ``route`` vessel has none of its own (it heads for its next waypoint), so its ``heading_deg``
    is None.
    """

    start: Point2
    heading_deg: float | None
    speed: float
    radius: float
    behaviour: str = "constant"
    waypoints: tuple[Point2, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "start", _as_point(self.start))
        if self.heading_deg is not None:
            object.__setattr__(self, "heading_deg", float(self.heading_deg))
        object.__setattr__(self, "speed", float(self.speed))
        object.__setattr__(self, "radius", float(self.radius))
        object.__setattr__(self, "waypoints", tuple(_as_point(w) for w in self.waypoints))

    def track(self, seconds: float) -> list[Point2]:
        """The path of the vessel's first ``seconds`` at its speed, start first: the waypoints it
        reaches and the point it gets to (for drawing; the simulator steps along the same path,
        ending a step on each waypoint, so it is up to a step per waypoint behind this)."""
        points, left = [self.start], self.speed * seconds
        course = math.radians(self.heading_deg) if self.heading_deg is not None else 0.0
        for w in self.waypoints:  # none for a constant vessel
            (x, y) = points[-1]
            course = math.atan2(w[1] - y, w[0] - x)
            leg = math.dist((x, y), w)
            if leg > left:
                break
            points.append(w)
            left -= leg
        if left > 0:  # part of the way to the next waypoint, or on along the last course
            x, y = points[-1]
            points.append((x + left * math.cos(course), y + left * math.sin(course)))
        return points

    def to_dict(self) -> dict:
        d: dict[str, Any] = {"start": list(self.start)}
        if self.heading_deg is not None:
            d["heading_deg"] = self.heading_deg
        d.update(speed=self.speed, radius=self.radius, behaviour=self.behaviour)
        if self.waypoints:
            d["waypoints"] = [list(w) for w in self.waypoints]
        return d


@dataclass(frozen=True)
class Vortex:
    """A Rankine vortex: solid-body rotation inside ``radius``, a free vortex outside.

    ``strength`` is the circulation (m^2/s, counter-clockwise when positive): the tangential speed
    is ``strength / (2 pi r)`` at distance ``r >= radius`` from ``center``, and grows linearly from
    0 at the centre to its peak ``strength / (2 pi radius)`` at the core's edge.
    """

    center: Point2
    strength: float
    radius: float

    def __post_init__(self):
        object.__setattr__(self, "center", _as_point(self.center))
        object.__setattr__(self, "strength", float(self.strength))
        object.__setattr__(self, "radius", float(self.radius))

    @property
    def peak_speed(self) -> float:
        return abs(self.strength) / (2.0 * math.pi * self.radius)

    def velocity_at(self, point) -> Point2:
        """The vortex's velocity (m/s) at ``point`` (the simulator's batched twin:
        ``usv_torchrl.envs.currents.rankine_velocity``)."""
        dx, dy = point[0] - self.center[0], point[1] - self.center[1]
        per_r = self.strength / (2.0 * math.pi) / max(dx * dx + dy * dy, self.radius * self.radius)
        return (-dy * per_r, dx * per_r)

    def to_dict(self) -> dict:
        return {"center": list(self.center), "strength": self.strength, "radius": self.radius}


@dataclass(frozen=True)
class Current:
    """The water's velocity (m/s): a ``uniform`` drift plus the field of each vortex."""

    uniform: Point2 = (0.0, 0.0)
    vortices: tuple[Vortex, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "uniform", _as_point(self.uniform))
        object.__setattr__(self, "vortices", tuple(self.vortices))

    def velocity_at(self, point) -> Point2:
        """The current's velocity (m/s) at ``point``: the drift plus every vortex."""
        vx, vy = self.uniform
        for v in self.vortices:
            ux, uy = v.velocity_at(point)
            vx, vy = vx + ux, vy + uy
        return (vx, vy)

    @property
    def max_speed_bound(self) -> float:
        """An upper bound of the current's speed anywhere: the drift plus every vortex at its peak."""
        return math.hypot(*self.uniform) + sum(v.peak_speed for v in self.vortices)

    def to_dict(self) -> dict:
        d: dict[str, Any] = {}
        if self.uniform != (0.0, 0.0) or not self.vortices:
            d["uniform"] = list(self.uniform)
        if self.vortices:
            d["vortices"] = [v.to_dict() for v in self.vortices]
        return d


@dataclass(frozen=True)
class MapSource:
    """Where a map made from real geography came from (the ``source:`` section of a file).

    ``crs`` is the PROJ string of the projection whose metres the map's coordinates are (its origin
    at the crop's south-west corner, so that the float32 simulator sees small numbers), ``bbox`` the
    crop in degrees ``(lon_min, lat_min, lon_max, lat_max)``, ``data`` the data source, ``licence``
    its licence line (None when unknown) and ``simplify_tolerance`` how far (m) the simplification
    may have moved the coastline: at most the scenario's ``safety_radius``, so that the grown
    obstacles still hold the real land. The schema checks only the values; ``pyproj`` (the
    ``charts`` extra) reads ``crs`` when plans are drawn back on longitude/latitude.
    """

    crs: str
    bbox: tuple[float, float, float, float]
    data: str
    simplify_tolerance: float
    licence: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "bbox", tuple(float(x) for x in self.bbox))
        object.__setattr__(self, "simplify_tolerance", float(self.simplify_tolerance))

    def to_dict(self) -> dict:
        d: dict[str, Any] = {"crs": self.crs, "bbox": list(self.bbox), "data": self.data}
        if self.licence is not None:
            d["licence"] = self.licence
        d["simplify_tolerance"] = self.simplify_tolerance
        return d


# --------------------------------------------------------------------------------------
# YAML loading: strict about duplicates, lenient about YAML 1.1's float spelling
# --------------------------------------------------------------------------------------


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate keys and reads ``1e-3`` as a float.

    PyYAML follows YAML 1.1, where ``1e-3`` (no dot) is a *string*; a user who writes it
    means a number, so we resolve the YAML 1.2 float spelling too. Duplicate keys would
    otherwise silently keep the last value.
    """


_StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def _construct_mapping_no_duplicates(loader, node, deep=False):
    keys = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in keys:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark
            )
        keys.add(key)
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(
    yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping_no_duplicates
)


class _FlowDict(dict):
    """Marks an obstacle body to be dumped on one line (``{center: [6.0, 5.0], radius: 1.0}``)."""


class _FlowList(list):
    """Marks a polygon's vertex list to be dumped on one line."""


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(
    _FlowDict, lambda d, v: d.represent_mapping("tag:yaml.org,2002:map", v.items(), flow_style=True)
)
_Dumper.add_representer(
    _FlowList, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True)
)


# --------------------------------------------------------------------------------------
# field parsing
# --------------------------------------------------------------------------------------

_TOP_KEYS = ("name", "size", "start", "goal", "goal_radius", "safety_radius", "obstacles", "vessels", "current",
             "source")
_SOURCE_KEYS = ("crs", "bbox", "data", "licence", "simplify_tolerance")
_SOURCE_REQUIRED = ("crs", "bbox", "data", "simplify_tolerance")
_VESSEL_KEYS = ("start", "heading_deg", "speed", "radius", "behaviour", "waypoints")
_VORTEX_KEYS = ("center", "strength", "radius")
_REQUIRED_TOP_KEYS = ("size", "start", "goal")


class _Parser:
    """Turns raw YAML values into typed ones; every error names ``source`` and the field."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, field: str | None, problem: str):
        raise ScenarioError(problem, source=self.source, field=field)

    def keys(self, d: Mapping, allowed, required, field: str | None):
        for k in d:
            if k not in allowed:
                hint = difflib.get_close_matches(str(k), allowed, n=1)
                sug = f"; did you mean {hint[0]!r}?" if hint else ""
                where = f"{field}.{k}" if field else str(k)
                self.fail(where, f"unknown key {k!r} (allowed: {', '.join(allowed)}){sug}")
        for k in required:
            if k not in d:
                self.fail(field, f"missing required key {k!r}")

    def number(self, v: Any, field: str) -> float:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
            self.fail(field, f"must be a number, got {type(v).__name__} {v!r}")
        x = float(v)
        if not math.isfinite(x):
            self.fail(field, f"must be finite, got {v!r}")
        return x

    def positive(self, v: Any, field: str) -> float:
        x = self.number(v, field)
        if x <= 0.0:
            self.fail(field, f"must be > 0, got {_fmt(x)}")
        return x

    def non_negative(self, v: Any, field: str) -> float:
        x = self.number(v, field)
        if x < 0.0:
            self.fail(field, f"must be >= 0, got {_fmt(x)}")
        return x

    def point(self, v: Any, field: str) -> Point2:
        if not isinstance(v, (list, tuple)):
            self.fail(field, f"must be a list [x, y], got {type(v).__name__} {v!r}")
        if len(v) != 2:
            self.fail(field, f"must have exactly 2 numbers [x, y], got {len(v)}")
        return (self.number(v[0], f"{field}[0]"), self.number(v[1], f"{field}[1]"))

    def mapping(self, v: Any, field: str) -> Mapping:
        if not isinstance(v, Mapping):
            self.fail(field, f"must be a mapping, got {type(v).__name__} {v!r}")
        return v

    # -- obstacles ----------------------------------------------------------------------

    def items(self, raw: Any, field: str) -> list | tuple:
        """An optional list field: ``[]`` when absent (``None``); anything but a list fails."""
        if raw is None:
            return []
        if not isinstance(raw, (list, tuple)):
            self.fail(field, f"must be a list, got {type(raw).__name__}")
        return raw

    def obstacle(self, item: Any, field: str) -> Obstacle:
        if not isinstance(item, Mapping):
            self.fail(
                field,
                f"must be a mapping with one key out of {', '.join(OBSTACLE_KINDS)}, "
                f"got {type(item).__name__} {item!r}",
            )
        if len(item) != 1:
            self.fail(
                field,
                f"must have exactly one key (the obstacle kind: {', '.join(OBSTACLE_KINDS)}), "
                f"got {list(item)}",
            )
        ((kind, body),) = item.items()
        if kind not in OBSTACLE_KINDS:
            hint = difflib.get_close_matches(str(kind), OBSTACLE_KINDS, n=1)
            sug = f"; did you mean {hint[0]!r}?" if hint else ""
            self.fail(
                field, f"unknown obstacle kind {kind!r} (allowed: {', '.join(OBSTACLE_KINDS)}){sug}"
            )
        return getattr(self, f"_{kind}")(body, f"{field}.{kind}")

    def _circle(self, body: Any, field: str) -> Circle:
        body = self.mapping(body, field)
        self.keys(body, ("center", "radius"), ("center", "radius"), field)
        return Circle(
            center=self.point(body["center"], f"{field}.center"),
            radius=self.positive(body["radius"], f"{field}.radius"),
        )

    def _rect(self, body: Any, field: str) -> Rect:
        body = self.mapping(body, field)
        self.keys(body, ("min", "max"), ("min", "max"), field)
        lo = self.point(body["min"], f"{field}.min")
        hi = self.point(body["max"], f"{field}.max")
        for axis, name in ((0, "x"), (1, "y")):
            if not lo[axis] < hi[axis]:
                self.fail(
                    field,
                    f"min must be < max on {name}, got min {_fmt_pt(lo)} and max {_fmt_pt(hi)}",
                )
        return Rect(min=lo, max=hi)

    def _polygon(self, body: Any, field: str) -> Polygon:
        if not isinstance(body, (list, tuple)):
            self.fail(
                field,
                f"must be a list of [x, y] vertices, got {type(body).__name__} {body!r}",
            )
        if len(body) < 3:
            self.fail(field, f"needs at least 3 vertices, got {len(body)}")
        verts = tuple(self.point(v, f"{field}[{i}]") for i, v in enumerate(body))
        n = len(verts)
        for i in range(n):
            if verts[i] == verts[i - 1]:
                what = (
                    "the last vertex (do not close the ring by repeating the first vertex)"
                    if i == 0
                    else f"vertex {i - 1}"
                )
                self.fail(f"{field}[{i}]", f"vertex {_fmt_pt(verts[i])} repeats {what}")
        if shapely.MultiPoint(verts).convex_hull.area <= 0.0:
            self.fail(field, "is degenerate (zero area: all vertices on one line)")
        shape = ShapelyPolygon(verts)
        if not LinearRing(verts).is_simple or not shape.is_valid:
            self.fail(field, f"is not a simple polygon ({explain_validity(shape)})")
        return Polygon(vertices=verts)

    # -- vessels and the current --------------------------------------------------------

    def vessel(self, item: Any, field: str) -> Vessel:
        body = self.mapping(item, field)
        self.keys(body, _VESSEL_KEYS, ("start", "speed", "radius", "behaviour"), field)
        behaviour = body["behaviour"]
        if behaviour not in VESSEL_BEHAVIOURS:
            hint = difflib.get_close_matches(str(behaviour), VESSEL_BEHAVIOURS, n=1)
            sug = f"; did you mean {hint[0]!r}?" if hint else ""
            self.fail(f"{field}.behaviour",
                      f"unknown behaviour {behaviour!r} (allowed: {', '.join(VESSEL_BEHAVIOURS)}){sug}")
        start = self.point(body["start"], f"{field}.start")
        speed = self.non_negative(body["speed"], f"{field}.speed")
        radius = self.positive(body["radius"], f"{field}.radius")
        heading, waypoints = None, ()
        if behaviour in COURSE_BEHAVIOURS:
            if "waypoints" in body:
                self.fail(f"{field}.waypoints", "only a vessel with behaviour: route has waypoints")
            if "heading_deg" not in body:
                self.fail(field, f"missing required key 'heading_deg' (the course of a {behaviour} vessel)")
            heading = self.number(body["heading_deg"], f"{field}.heading_deg")
        else:
            if "heading_deg" in body:
                self.fail(f"{field}.heading_deg",
                          "a route vessel heads for its next waypoint: give heading_deg only with behaviour: "
                          "constant or give_way")
            if "waypoints" not in body:
                self.fail(field, "missing required key 'waypoints' (behaviour: route)")
            raw = body["waypoints"]
            if not isinstance(raw, (list, tuple)) or not raw:
                self.fail(f"{field}.waypoints", f"must be a non-empty list of [x, y], got {raw!r}")
            waypoints = tuple(self.point(w, f"{field}.waypoints[{i}]") for i, w in enumerate(raw))
        return Vessel(start=start, heading_deg=heading, speed=speed, radius=radius, behaviour=behaviour,
                      waypoints=waypoints)

    def current(self, item: Any, field: str) -> Current:
        body = self.mapping(item, field)
        self.keys(body, ("uniform", "vortices"), (), field)
        if not body:
            self.fail(field, "must give uniform and/or vortices (leave current out for still water)")
        uniform = self.point(body["uniform"], f"{field}.uniform") if "uniform" in body else (0.0, 0.0)
        raw = self.items(body.get("vortices"), f"{field}.vortices")
        vortices = []
        for i, v in enumerate(raw):
            where = f"{field}.vortices[{i}]"
            v = self.mapping(v, where)
            self.keys(v, _VORTEX_KEYS, _VORTEX_KEYS, where)
            vortices.append(Vortex(center=self.point(v["center"], f"{where}.center"),
                                   strength=self.number(v["strength"], f"{where}.strength"),
                                   radius=self.positive(v["radius"], f"{where}.radius")))
        return Current(uniform=uniform, vortices=tuple(vortices))

    def text(self, v: Any, field: str) -> str:
        if not isinstance(v, str) or not v.strip():
            self.fail(field, f"must be a non-empty string, got {type(v).__name__} {v!r}")
        return v

    def map_source(self, item: Any, field: str) -> MapSource:
        body = self.mapping(item, field)
        self.keys(body, _SOURCE_KEYS, _SOURCE_REQUIRED, field)
        bbox = body["bbox"]
        if not isinstance(bbox, (list, tuple)) or len(bbox) != 4:
            self.fail(f"{field}.bbox", f"must be a list [lon_min, lat_min, lon_max, lat_max], got {bbox!r}")
        bbox = tuple(self.number(x, f"{field}.bbox[{i}]") for i, x in enumerate(bbox))
        licence = self.text(body["licence"], f"{field}.licence") if "licence" in body else None
        return MapSource(crs=self.text(body["crs"], f"{field}.crs"), bbox=bbox,
                         data=self.text(body["data"], f"{field}.data"),
                         simplify_tolerance=self.non_negative(body["simplify_tolerance"],
                                                              f"{field}.simplify_tolerance"),
                         licence=licence)


# --------------------------------------------------------------------------------------
# the scenario
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Scenario:
    """A map: rectangular water ``[0, W] x [0, H]``, start, goal and obstacles.

    Frozen and hashable so that planners can cache results per scenario.
    ``safety_radius`` is the boat's clearance: obstacles count as grown by it everywhere
    (planner, validation, environment).
    """

    size: Point2
    start: Point2
    goal: Point2
    obstacles: tuple[Obstacle, ...] = ()
    goal_radius: float = 0.5
    safety_radius: float = 0.0
    name: str | None = None
    vessels: tuple[Vessel, ...] = ()
    current: Current | None = None
    #: the ``source:`` section (a map made from a chart); None on synthetic maps
    map_source: MapSource | None = None

    def __post_init__(self):
        # normalise types only (lists -> tuples, ints -> floats) so that equality and
        # hashing do not depend on how the object was built; validation is separate.
        object.__setattr__(self, "size", _as_point(self.size))
        object.__setattr__(self, "start", _as_point(self.start))
        object.__setattr__(self, "goal", _as_point(self.goal))
        obstacles = tuple(self.obstacles)
        for i, o in enumerate(obstacles):
            if not isinstance(o, (Circle, Rect, Polygon)):
                raise TypeError(f"obstacles[{i}] must be a Circle, Rect or Polygon, got {o!r}")
        object.__setattr__(self, "obstacles", obstacles)
        object.__setattr__(self, "goal_radius", float(self.goal_radius))
        object.__setattr__(self, "safety_radius", float(self.safety_radius))
        vessels = tuple(self.vessels)
        for i, v in enumerate(vessels):
            if not isinstance(v, Vessel):
                raise TypeError(f"vessels[{i}] must be a Vessel, got {v!r}")
        object.__setattr__(self, "vessels", vessels)
        if self.current is not None and not isinstance(self.current, Current):
            raise TypeError(f"current must be a Current or None, got {self.current!r}")
        if self.map_source is not None and not isinstance(self.map_source, MapSource):
            raise TypeError(f"map_source must be a MapSource or None, got {self.map_source!r}")

    # -- properties ---------------------------------------------------------------------

    @property
    def width(self) -> float:
        return self.size[0]

    @property
    def height(self) -> float:
        return self.size[1]

    @property
    def n_obstacles(self) -> int:
        return len(self.obstacles)

    def obstacle_counts(self) -> dict[str, int]:
        """Number of obstacles per kind, e.g. ``{"rect": 28, "polygon": 4}`` (kinds present)."""
        counts: dict[str, int] = {}
        for o in self.obstacles:
            counts[o.kind] = counts.get(o.kind, 0) + 1
        return counts

    @property
    def straight_line_length(self) -> float:
        """Euclidean start-goal distance, the lower bound of any path length."""
        return math.dist(self.start, self.goal)

    def reversed(self) -> Scenario:
        """The same map with start and goal swapped (for bidirectional evaluation)."""
        return dataclasses.replace(self, start=self.goal, goal=self.start)

    # -- dict / YAML --------------------------------------------------------------------

    def to_dict(self) -> dict:
        """Plain-Python dict in the file schema (``name`` omitted when None)."""
        d: dict[str, Any] = {}
        if self.name is not None:
            d["name"] = self.name
        d["size"] = list(self.size)
        d["start"] = list(self.start)
        d["goal"] = list(self.goal)
        d["goal_radius"] = self.goal_radius
        d["safety_radius"] = self.safety_radius
        d["obstacles"] = [o.to_dict() for o in self.obstacles]
        # written only when present, so that files of maps without them are as before
        if self.vessels:
            d["vessels"] = [v.to_dict() for v in self.vessels]
        if self.current is not None:
            d["current"] = self.current.to_dict()
        if self.map_source is not None:
            d["source"] = self.map_source.to_dict()
        return d

    def to_yaml(self, path: str | Path, header: str | None = None) -> Path:
        """Write the scenario to ``path`` (exact round trip through :meth:`from_yaml`).

        ``header`` is written as ``#`` comment lines at the top of the file. Returns the path.
        """
        path = Path(path)
        d = self.to_dict()
        # one obstacle per line, in the same compact style as hand-written files
        d["obstacles"] = [
            {kind: (_FlowList if isinstance(body, list) else _FlowDict)(body)}
            for o in d["obstacles"]
            for kind, body in o.items()
        ]
        if "vessels" in d:  # one vessel per line
            d["vessels"] = [_FlowDict(v) for v in d["vessels"]]
        if "current" in d and "vortices" in d["current"]:
            d["current"]["vortices"] = [_FlowDict(v) for v in d["current"]["vortices"]]
        if "source" in d:
            d["source"]["bbox"] = _FlowList(d["source"]["bbox"])
        text = yaml.dump(d, Dumper=_Dumper, sort_keys=False, default_flow_style=None, width=1000)
        if header:
            text = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines()) + text
        path.write_text(text)
        return path

    @classmethod
    def from_dict(cls, d: Any, source: str = "<dict>", check_path: bool = True) -> Scenario:
        """Parse and validate a dict in the file schema.

        Raises :class:`ScenarioError` naming ``source`` and the offending field.
        ``check_path=False`` skips the (planner-based) reachability check, for callers that
        have just done it themselves.
        """
        p = _Parser(source)
        if d is None:
            p.fail(None, "is empty (expected a mapping with size, start, goal, obstacles)")
        if not isinstance(d, Mapping):
            p.fail(None, f"top level must be a mapping, got {type(d).__name__}")
        p.keys(d, _TOP_KEYS, _REQUIRED_TOP_KEYS, None)

        name = d.get("name")
        if name is not None and not isinstance(name, str):
            p.fail("name", f"must be a string, got {type(name).__name__} {name!r}")

        size = p.point(d["size"], "size")
        for axis, label in ((0, "size[0]"), (1, "size[1]")):
            if size[axis] <= 0.0:
                p.fail(label, f"must be > 0, got {_fmt(size[axis])}")
            if size[axis] > MAX_COORDINATE:
                p.fail(label, _precision_problem(size[axis]))
        start = p.point(d["start"], "start")
        goal = p.point(d["goal"], "goal")
        goal_radius = p.positive(d["goal_radius"], "goal_radius") if "goal_radius" in d else 0.5
        safety = p.non_negative(d["safety_radius"], "safety_radius") if "safety_radius" in d else 0.0

        raw_obstacles, raw_vessels = p.items(d.get("obstacles"), "obstacles"), p.items(d.get("vessels"), "vessels")
        obstacles = tuple(p.obstacle(o, f"obstacles[{i}]") for i, o in enumerate(raw_obstacles))
        vessels = tuple(p.vessel(v, f"vessels[{i}]") for i, v in enumerate(raw_vessels))
        current = p.current(d["current"], "current") if d.get("current") is not None else None
        map_source = p.map_source(d["source"], "source") if d.get("source") is not None else None

        scenario = cls(
            size=size,
            start=start,
            goal=goal,
            obstacles=obstacles,
            goal_radius=goal_radius,
            safety_radius=safety,
            name=name,
            vessels=vessels,
            current=current,
            map_source=map_source,
        )
        scenario.validate(source=source, check_path=check_path)
        return scenario

    @classmethod
    def from_yaml(cls, path: str | Path, check_path: bool = True) -> Scenario:
        """Load and validate a scenario file; errors name the file."""
        source = str(path)
        try:
            text = Path(path).read_text()
        except OSError as e:
            raise ScenarioError(f"cannot read file ({e.strerror or e})", source=source) from e
        try:
            data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 (a SafeLoader subclass)
        except yaml.YAMLError as e:
            raise ScenarioError(f"invalid YAML: {e}", source=source) from e
        return cls.from_dict(data, source=source, check_path=check_path)

    # -- geometric validation -----------------------------------------------------------

    def validate(self, source: str = "<scenario>", check_path: bool = True) -> Scenario:
        """Geometric checks that need the whole map; returns ``self`` when valid.

        The obstacle geometry is the planner's own (conservative circle polygons, mitred
        inflation by ``safety_radius`` plus the planner's tolerance), so anything accepted
        here is something the planner can solve: no disagreement between the two.
        """
        p = _Parser(source)
        w, h = self.size
        if w <= 0 or h <= 0:
            p.fail("size", f"must be > 0, got {list(self.size)}")
        # Coordinates float32 holds to 1 mm (MAX_COORDINATE); start and goal are checked to lie
        # on the water below, so bounding the size bounds them.
        for axis in (0, 1):
            if self.size[axis] > MAX_COORDINATE:
                p.fail(f"size[{axis}]", _precision_problem(self.size[axis]))
        for i, o in enumerate(self.obstacles):
            axis, reach = _obstacle_reach(o)
            if abs(reach) > MAX_COORDINATE:
                p.fail(f"obstacles[{i}].{o.kind}", _precision_problem(reach, axis))
        if self.goal_radius <= 0:
            p.fail("goal_radius", f"must be > 0, got {_fmt(self.goal_radius)}")
        if self.safety_radius < 0:
            p.fail("safety_radius", f"must be >= 0, got {_fmt(self.safety_radius)}")
        for label, pt in (("start", self.start), ("goal", self.goal)):
            if not (0.0 <= pt[0] <= w and 0.0 <= pt[1] <= h):
                p.fail(
                    label,
                    f"{_fmt_pt(pt)} lies outside the water [0, {_fmt(w)}] x [0, {_fmt(h)}]",
                )
        gap = math.dist(self.start, self.goal)
        if gap <= self.goal_radius:
            p.fail(
                "goal",
                f"{_fmt_pt(self.goal)} is within goal_radius {_fmt(self.goal_radius)} of the "
                f"start {_fmt_pt(self.start)} (distance {gap:.3g}): nothing to plan",
            )
        geoms = obstacle_geometries(self)
        infl = (
            f" inflated by safety_radius {_fmt(self.safety_radius)}"
            if self.safety_radius > 0
            else ""
        )
        for label, pt in (("start", self.start), ("goal", self.goal)):
            point = Point(pt)
            for i, g in enumerate(geoms):
                if g.intersects(point):
                    p.fail(
                        label,
                        f"{_fmt_pt(pt)} lies inside (or on the edge of) obstacles[{i}] "
                        f"({self.obstacles[i].kind}){infl}",
                    )
        self._validate_vessels(p)
        self._validate_current(p)
        self._validate_map_source(p)
        if check_path and not path_exists(self):
            raise NoPathError(
                f"no collision-free path from start {_fmt_pt(self.start)} to goal "
                f"{_fmt_pt(self.goal)}: the obstacles{infl} cut the goal off from the start",
                source=source,
            )
        return self

    def _validate_vessels(self, p: _Parser) -> None:
        """Vessel values in range, in float32's precision, and clear of the boat's start and goal."""
        for i, v in enumerate(self.vessels):
            field = f"vessels[{i}]"
            if v.behaviour not in VESSEL_BEHAVIOURS:
                p.fail(f"{field}.behaviour", f"must be one of {', '.join(VESSEL_BEHAVIOURS)}, got {v.behaviour!r}")
            if not (math.isfinite(v.speed) and v.speed >= 0):
                p.fail(f"{field}.speed", f"must be a finite number >= 0, got {_fmt(v.speed)}")
            if not (math.isfinite(v.radius) and v.radius > 0):
                p.fail(f"{field}.radius", f"must be a finite number > 0, got {_fmt(v.radius)}")
            points = [("start", v.start)] + [(f"waypoints[{j}]", w) for j, w in enumerate(v.waypoints)]
            for label, pt in points:
                for axis, name in ((0, "x"), (1, "y")):
                    if not abs(pt[axis]) <= MAX_COORDINATE:
                        p.fail(f"{field}.{label}", _precision_problem(pt[axis], name))
            if v.behaviour in COURSE_BEHAVIOURS:
                if v.heading_deg is None or not math.isfinite(v.heading_deg):
                    p.fail(f"{field}.heading_deg",
                           f"a {v.behaviour} vessel needs a finite course, got {v.heading_deg!r}")
                if v.waypoints:
                    p.fail(f"{field}.waypoints", "only a vessel with behaviour: route has waypoints")
            else:
                if v.heading_deg is not None:
                    p.fail(f"{field}.heading_deg",
                           "a route vessel heads for its next waypoint: give heading_deg only with behaviour: "
                           "constant or give_way")
                if not v.waypoints:
                    p.fail(f"{field}.waypoints", "a route vessel needs at least one waypoint")
                # a zero-length leg has no course
                for j, (a, b) in enumerate(zip((v.start, *v.waypoints), v.waypoints)):
                    if a == b:
                        what = "the start" if j == 0 else f"waypoints[{j - 1}]"
                        p.fail(f"{field}.waypoints[{j}]", f"{_fmt_pt(b)} repeats {what}")
            # A vessel on the boat's start (either search direction starts at start or goal) would
            # end every episode at its first step.
            reach = v.radius + self.safety_radius
            for label, pt in (("start", self.start), ("goal", self.goal)):
                gap = math.dist(v.start, pt)
                if gap <= reach:
                    p.fail(f"{field}.start",
                           f"{_fmt_pt(v.start)} puts the hull (radius {_fmt(v.radius)}"
                           + (f" + safety_radius {_fmt(self.safety_radius)}" if self.safety_radius > 0 else "")
                           + f") over the scenario's {label} {_fmt_pt(pt)} (distance {gap:.3g})")

    def _validate_current(self, p: _Parser) -> None:
        c = self.current
        if c is None:
            return
        for axis in (0, 1):
            if not math.isfinite(c.uniform[axis]):
                p.fail(f"current.uniform[{axis}]", f"must be finite, got {c.uniform[axis]!r}")
        for i, v in enumerate(c.vortices):
            field = f"current.vortices[{i}]"
            if not isinstance(v, Vortex):
                p.fail(field, f"must be a Vortex, got {v!r}")
            for axis, name in ((0, "x"), (1, "y")):
                if not abs(v.center[axis]) <= MAX_COORDINATE:
                    p.fail(f"{field}.center", _precision_problem(v.center[axis], name))
            if not math.isfinite(v.strength):
                p.fail(f"{field}.strength", f"must be finite, got {v.strength!r}")
            if not (math.isfinite(v.radius) and v.radius > 0):
                p.fail(f"{field}.radius", f"must be a finite number > 0, got {_fmt(v.radius)}")

    def _validate_map_source(self, p: _Parser) -> None:
        m = self.map_source
        if m is None:
            return
        lon0, lat0, lon1, lat1 = m.bbox
        for i, (x, limit) in enumerate(zip(m.bbox, (180.0, 90.0, 180.0, 90.0))):
            if not (math.isfinite(x) and -limit <= x <= limit):
                p.fail(f"source.bbox[{i}]", f"must be within [-{limit:g}, {limit:g}] degrees, got {x!r}")
        if not (lon0 < lon1 and lat0 < lat1):
            p.fail("source.bbox", f"must be [lon_min, lat_min, lon_max, lat_max] with min < max, got {list(m.bbox)}")
        tol = m.simplify_tolerance
        if not (math.isfinite(tol) and tol >= 0):
            p.fail("source.simplify_tolerance", f"must be a finite number >= 0, got {tol!r}")
        if tol > self.safety_radius:
            p.fail("source.simplify_tolerance",
                   f"{_fmt(tol)} m is larger than safety_radius {_fmt(self.safety_radius)} m: the simplified "
                   "coast may lie that far inside the real one, so the clearance would not cover the real land")
