"""Reference planner: the shortest collision-free path, the physical limit for any policy.

It plans in the free water of ``usv_torchrl.scenario.free_water`` (the geometry that
:meth:`Scenario.validate` checks with): obstacles grown by ``safety_radius + CLEARANCE_TOL``
into conservative polygons, so the reference path is always really collision-free; only the
connected component that holds the start matters.

Search: a reduced visibility graph, built with shapely (vectorised ``covers`` tests, so the
closed water, with start or goal on its edge such as the corner (0, 0), needs no special
case) and searched with networkx A*. The graph nodes are the reflex vertices of the free
water (convex obstacle corners) and the edges are only the visible segments that are
tangent at both ends, the only ones a shortest path can use.

``extremitypathfinder`` was the first choice, but without numba (not a dependency) it takes
~3 s to prepare an 80-obstacle map, so it is kept only as an independent cross-check
(``backend="extremitypathfinder"``, used by the tests). It rejects points on the edge of its
map, so that backend plans in water grown outwards by ``_EPF_MARGIN`` and clips the result.
"""

from __future__ import annotations

import math
from functools import lru_cache

import networkx as nx
import numpy as np
import shapely
from shapely.geometry import LineString, Point

from usv_torchrl.scenario.free_water import (
    CLEARANCE_TOL,
    DEFAULT_CIRCLE_SEGMENTS,
    NoPathError,
    component_of,
    map_key,
    water_components,
)
from usv_torchrl.scenario.schema import Scenario

__all__ = ["shortest_path"]

#: Outward growth of the water for the extremitypathfinder backend (must be < CLEARANCE_TOL
#: so that obstacles reaching the edge of the water still seal it).
_EPF_MARGIN = 0.5 * CLEARANCE_TOL


# --------------------------------------------------------------------------------------
# reduced visibility graph
# --------------------------------------------------------------------------------------


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


class _VisibilityGraph:
    """Reflex vertices of one free-water component and the bitangent visible edges."""

    def __init__(self, comp):
        self.comp = comp
        pts, prev, nxt = [], [], []
        for ring in (comp.exterior, *comp.interiors):
            c = np.asarray(ring.coords)[:-1]
            p, n = np.roll(c, 1, axis=0), np.roll(c, -1, axis=0)
            # free water is on the left of every edge (shell CCW, holes CW): a right turn
            # is a reflex vertex of the water, i.e. a convex obstacle corner to bend around.
            reflex = _cross(c - p, n - c) < 0
            pts.append(c[reflex])
            prev.append(p[reflex])
            nxt.append(n[reflex])
        self.pts = np.concatenate(pts) if pts else np.zeros((0, 2))
        self.prev = np.concatenate(prev) if prev else np.zeros((0, 2))
        self.next = np.concatenate(nxt) if nxt else np.zeros((0, 2))

        k = len(self.pts)
        self.graph = nx.Graph()
        self.graph.add_nodes_from(range(k))
        if k >= 2:
            i, j = np.triu_indices(k, 1)
            d = self.pts[j] - self.pts[i]
            keep = (
                self._tangent(i, d)
                & self._tangent(j, d)
                & np.any(d != 0.0, axis=1)
            )
            i, j = i[keep], j[keep]
            ok = self._visible(self.pts[i], self.pts[j])
            i, j = i[ok], j[ok]
            lengths = np.hypot(*(self.pts[j] - self.pts[i]).T)
            self.graph.add_weighted_edges_from(zip(i.tolist(), j.tolist(), lengths.tolist()))

    def _tangent(self, idx: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Whether the line through vertex ``idx`` along ``d`` leaves both its edges on one side.

        A shortest path only bends around a vertex along such a line; the others would cut
        into the obstacle or could be shortened, so skipping them is exact and ~4x cheaper.
        """
        p = self.pts[idx]
        return _cross(d, self.prev[idx] - p) * _cross(d, self.next[idx] - p) >= 0.0

    def _visible(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        if len(a) == 0:
            return np.zeros(0, dtype=bool)
        lines = shapely.linestrings(np.stack([a, b], axis=1))
        return shapely.covers(self.comp, lines)

    def query(self, start, goal) -> tuple[float, np.ndarray]:
        s, g = np.asarray(start, float), np.asarray(goal, float)
        if self.comp.covers(LineString([s, g])):
            return math.dist(start, goal), np.array([s, g])

        graph = self.graph.copy()
        coords = {-1: s, -2: g}
        k = len(self.pts)
        for node, q in ((-1, s), (-2, g)):
            if k == 0:
                break
            idx = np.arange(k)
            d = self.pts - q
            cand = idx[self._tangent(idx, d) & np.any(d != 0.0, axis=1)]
            cand = cand[self._visible(np.broadcast_to(q, (len(cand), 2)), self.pts[cand])]
            lengths = np.hypot(*(self.pts[cand] - q).T)
            graph.add_weighted_edges_from((node, int(c), float(L)) for c, L in zip(cand, lengths))

        def h(u, v):
            pu = coords[u] if u < 0 else self.pts[u]
            pv = coords[v] if v < 0 else self.pts[v]
            return math.hypot(pu[0] - pv[0], pu[1] - pv[1])

        try:
            nodes = nx.astar_path(graph, -1, -2, heuristic=h, weight="weight")
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            raise NoPathError("no collision-free path: start and goal are not connected") from None
        path = np.array([coords[n] if n < 0 else self.pts[n] for n in nodes])
        return _polyline_length(path), path


@lru_cache(maxsize=128)
def _visibility_graph(key, component: int) -> _VisibilityGraph:
    return _VisibilityGraph(water_components(key)[component])


def _polyline_length(path: np.ndarray) -> float:
    return float(np.sum(np.hypot(*np.diff(path, axis=0).T)))


# --------------------------------------------------------------------------------------
# public entry point
# --------------------------------------------------------------------------------------


def _locate(scenario: Scenario, comps: tuple) -> int:
    """Index of the component holding start and goal, or NoPathError saying why not."""
    i = component_of(comps, scenario.start)
    if i is None:
        raise NoPathError(
            f"start {tuple(scenario.start)} is not in free water "
            "(outside the map or inside an obstacle grown by safety_radius)"
        )
    if not comps[i].covers(Point(scenario.goal)):
        raise NoPathError(
            f"no collision-free path from start {tuple(scenario.start)} to goal "
            f"{tuple(scenario.goal)}: the goal is not in the start's region of water"
        )
    return i


@lru_cache(maxsize=1024)
def _shortest_path_cached(scenario: Scenario, circle_segments: int, backend: str):
    key = map_key(scenario, circle_segments)
    if backend == "visibility":
        comps = water_components(key)
        i = _locate(scenario, comps)
        length, path = _visibility_graph(key, i).query(scenario.start, scenario.goal)
    elif backend == "extremitypathfinder":
        length, path = _extremity_path(scenario, key)
    else:
        raise ValueError(f"unknown backend {backend!r} (visibility, extremitypathfinder)")
    path = np.asarray(path, dtype=np.float64)
    path.setflags(write=False)
    return length, path


def shortest_path(
    scenario: Scenario,
    circle_segments: int = DEFAULT_CIRCLE_SEGMENTS,
    *,
    backend: str = "visibility",
) -> tuple[float, np.ndarray]:
    """Length of the shortest collision-free path from start to goal and its waypoints.

    Returns ``(length, waypoints)`` with ``waypoints`` a ``[P, 2]`` float array, start first,
    goal last (exactly the scenario's points). Obstacles are treated conservatively (see the
    module docstring), so ``length`` is an upper bound of the true optimum, within ~1% for
    circles at ``circle_segments=32`` and ~1e-6 m per bend otherwise. Results are cached
    per (scenario, circle_segments); the returned array is a fresh copy.

    Raises :class:`NoPathError` when the goal cannot be reached.
    """
    length, path = _shortest_path_cached(scenario, int(circle_segments), backend)
    return length, path.copy()


# --------------------------------------------------------------------------------------
# extremitypathfinder cross-check backend
# --------------------------------------------------------------------------------------


def _extremity_path(scenario: Scenario, key) -> tuple[float, np.ndarray]:
    """Same problem through extremitypathfinder (slow without numba; for cross-checks).

    The library treats points on its map's boundary as blocked along that boundary, so it
    plans in water grown by ``_EPF_MARGIN`` (< ``CLEARANCE_TOL``, so obstacles reaching the
    edge still seal it) and the waypoints are clipped back onto the water afterwards.
    """
    from extremitypathfinder import PolygonEnvironment  # lazy: optional, only the cross-check backend

    comps = water_components(key, margin=_EPF_MARGIN)
    comp = comps[_locate(scenario, comps)]
    env = PolygonEnvironment()
    env.store(
        np.asarray(comp.exterior.coords)[:-1],
        [np.asarray(r.coords)[:-1] for r in comp.interiors],
        validate=False,
    )
    path, length = env.find_shortest_path(scenario.start, scenario.goal, verify=False)
    if length is None:
        raise NoPathError("no collision-free path (extremitypathfinder found none)")
    w, h = scenario.size
    path = np.clip(np.asarray(path, dtype=np.float64), [0.0, 0.0], [w, h])
    path[0], path[-1] = scenario.start, scenario.goal
    return _polyline_length(path), path
