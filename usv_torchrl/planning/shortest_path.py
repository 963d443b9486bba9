"""Reference planner: the shortest collision-free path, the physical limit for any policy.

It plans in the free water of ``usv_torchrl.scenario.free_water`` (the geometry that
:meth:`Scenario.validate` checks with): obstacles grown by ``safety_radius + CLEARANCE_TOL``
into conservative polygons, so the reference path is always really collision-free; only the
connected component that holds the start matters.

Search: a reduced visibility graph searched with networkx A*. The graph nodes are the reflex
vertices of the free water (convex obstacle corners) and the edges are only the segments in
the (closed) water that are tangent at both ends, the only ones a shortest path can use.
Exact and fast on coastlines of thousands of vertices (docs/scenarios.md, "Reference planner"):

* pairs are screened by the bitangent test first (vectorised numpy);
* visibility is a batched walk along each segment through a constrained Delaunay
  triangulation of the water (:class:`_Triangulation`); segments that graze a vertex within
  rounding are left to ``shapely.covers``, so start or goal on the water's edge, such as the
  corner (0, 0), need no special case and every answer is the one ``covers`` gives;
* a query only finds the edges of the nodes that fit in an ellipse around start and goal
  that can hold the path (:class:`_VisibilityGraph`), and keeps them for the next query.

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
# exact segment visibility: walks through a constrained triangulation of the water
# --------------------------------------------------------------------------------------

#: Relative size under which an orientation counts as "on the line" and the segment is decided by
#: shapely instead (``covers``, robust predicates). Float64 orientations of correctly rounded
#: differences err by < 1e-15 of the same scale, so any sign beyond it is the exact sign.
_ORIENT_TOL = 1e-10
#: Vertex pairs screened at once by the bitangent test (memory: ~50 bytes a pair).
_PAIR_CHUNK = 1 << 21
#: First search ellipse of a query: paths up to (1 + _SLACK) x the straight line, then
#: _SLACK_GROWTH times more slack each time no path is found inside.
_SLACK, _SLACK_GROWTH = 0.01, 4.0
#: Nodes on the ellipse's edge within rounding are kept (A*'s summed costs vs one hypot).
_REACH_TOL = 1e-9
#: Fan keys: vertex id * _FAN_STRIDE + angle in (0, 2 pi], so one sorted array holds every fan.
_FAN_STRIDE = 8.0
#: Exit edge of a triangle from the signs of its corners seen from the ray (bit e: corner e on
#: the right): the edge e -> e + 1 that goes from right to left; -1 when the ray misses it.
_EXIT_EDGE = np.array([-1, 0, 1, 1, 2, 0, 2, -1])


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _orient(dx, dy, wx, wy) -> tuple[np.ndarray, np.ndarray]:
    """``cross(d, w)`` and whether it is too close to 0 to trust its sign."""
    a, b = dx * wy, dy * wx
    s = a - b
    return s, np.abs(s) <= _ORIENT_TOL * (np.abs(a) + np.abs(b))


def _as_complex(xy: np.ndarray) -> np.ndarray:
    # one sortable key per point (numpy orders complex by real then imaginary part; -0.0 == 0.0)
    return xy[..., 0] + 1j * xy[..., 1]


class _Triangulation:
    """Constrained Delaunay triangulation of one component (shapely), for exact visibility.

    A segment from a vertex (or a point of a triangle) to a vertex lies in the closed water
    exactly when walking along it through the triangles reaches the target without crossing a
    boundary edge (an edge of one triangle only). Each step is one orientation test per corner,
    batched over all segments in numpy. A segment that passes within rounding of a vertex or
    runs along an edge is left undecided (-1) for ``shapely.covers`` to settle, so every answer
    is covers' own.

    ``ok`` is False when shapely's triangulation does not tile the polygon exactly with the
    polygon's own vertices and edges (then every segment goes to ``covers``).
    """

    def __init__(self, comp):
        rings = [np.asarray(r.coords)[:-1] for r in (comp.exterior, *comp.interiors)]
        try:
            parts = shapely.get_parts(shapely.constrained_delaunay_triangles(comp))
        except shapely.errors.GEOSException:
            parts = np.zeros(0, dtype=object)
        self.ok = len(parts) > 0
        if not self.ok:
            return
        xy = shapely.get_coordinates(parts).reshape(-1, 4, 2)[:, :3]
        self.keys, inv = np.unique(_as_complex(xy.reshape(-1, 2)), return_inverse=True)
        self.x, self.y = self.keys.real.copy(), self.keys.imag.copy()
        tri = inv.reshape(-1, 3)
        x, y = self.x[tri], self.y[tri]
        area2, self.flat = _orient(x[:, 1] - x[:, 0], y[:, 1] - y[:, 0], x[:, 2] - x[:, 0], y[:, 2] - y[:, 0])
        tri[area2 < 0] = tri[area2 < 0][:, [0, 2, 1]]  # counter-clockwise
        self.tri, self.tx, self.ty = tri, self.x[tri], self.y[tri]
        n_v, n_t = len(self.keys), len(tri)

        # neighbours across each edge e = (tri[t, e], tri[t, e + 1]); -1 on the boundary
        a, b = tri, np.roll(tri, -1, axis=1)
        ekey = (np.minimum(a, b) * n_v + np.maximum(a, b)).ravel()
        order = np.argsort(ekey, kind="stable")
        self.edges, first, count = np.unique(ekey[order], return_index=True, return_counts=True)
        nbr = np.full(3 * n_t, -1, dtype=np.int64)
        two = first[count == 2]
        nbr[order[two]], nbr[order[two + 1]] = order[two + 1] // 3, order[two] // 3
        self.nbr, self.nbr_flat = nbr.reshape(n_t, 3), nbr
        self.txy = np.hstack([self.tx, self.ty])

        ring_ids = [self.ids(r) for r in rings]
        ring_edges = [np.minimum(r, np.roll(r, -1)) * n_v + np.maximum(r, np.roll(r, -1)) for r in ring_ids]
        self.ok = bool(
            count.max() <= 2
            and all((r >= 0).all() for r in ring_ids)
            and n_v == len(np.unique(np.concatenate(ring_ids)))
            and np.array_equal(np.unique(np.concatenate(ring_edges)), self.edges[count == 1])
            and abs(float(np.sum(np.abs(area2))) / 2 - comp.area) <= 1e-9 * comp.area
        )

        # fans: every (triangle, corner) sorted by vertex, then by the angle of the corner's first
        # (counter-clockwise) edge, so a direction out of a vertex finds its triangle by bisection
        corner_v, corner_next = tri.ravel(), np.roll(tri, -1, axis=1).ravel()
        ang = np.arctan2(self.y[corner_next] - self.y[corner_v], self.x[corner_next] - self.x[corner_v])
        fkey = corner_v * _FAN_STRIDE + (ang + np.pi)
        order = np.argsort(fkey)
        self.fan_key, self.fan_corner = fkey[order], order  # corner index = 3 * t + c
        self.fan_lo = np.searchsorted(self.fan_key, np.arange(n_v) * _FAN_STRIDE)
        self.fan_hi = np.searchsorted(self.fan_key, np.arange(n_v) * _FAN_STRIDE + (_FAN_STRIDE - 0.5))

    def ids(self, pts: np.ndarray) -> np.ndarray:
        """Vertex id of each point, -1 where it is not a vertex."""
        k = _as_complex(np.asarray(pts, dtype=np.float64))
        i = np.minimum(np.searchsorted(self.keys, k), len(self.keys) - 1)
        return np.where(self.keys[i] == k, i, -1)

    def _is_edge(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        key = np.minimum(a, b) * len(self.keys) + np.maximum(a, b)
        i = np.minimum(np.searchsorted(self.edges, key), len(self.edges) - 1)
        return self.edges[i] == key

    def _fan_triangle(self, a: np.ndarray, dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
        """Triangle whose interior the ray from vertex ``a`` along ``d`` enters, -1 if undecided."""
        pos = np.searchsorted(self.fan_key, a * _FAN_STRIDE + (np.arctan2(dy, dx) + np.pi), side="right") - 1
        pos = np.where(pos < self.fan_lo[a], self.fan_hi[a] - 1, pos)  # wrap round past 2 pi
        ok = pos >= self.fan_lo[a]
        corner = self.fan_corner[np.where(ok, pos, 0)]
        t, c = corner // 3, corner % 3
        ox, oy = self.x[a], self.y[a]
        s1, n1 = _orient(dx, dy, self.tx[t, (c + 1) % 3] - ox, self.ty[t, (c + 1) % 3] - oy)
        s2, n2 = _orient(dx, dy, self.tx[t, (c + 2) % 3] - ox, self.ty[t, (c + 2) % 3] - oy)
        return np.where(ok & (s1 < 0) & (s2 > 0) & ~n1 & ~n2 & ~self.flat[t], t, -1)

    def _walk(self, ox, oy, oid, t, tg) -> np.ndarray:
        """Visibility of vertices ``tg`` from points ``(ox, oy)`` (vertices ``oid`` or -1), each
        ray starting in triangle ``t``: 1 visible, 0 blocked, -1 undecided."""
        out = np.full(len(tg), -1, dtype=np.int8)
        idx = np.flatnonzero(t >= 0)
        ox, oy, oid, t, tg = ox[idx], oy[idx], oid[idx], t[idx], tg[idx]
        dx, dy = self.x[tg] - ox, self.y[tg] - oy
        prev = np.full(len(idx), -1)
        for _ in range(len(self.tri) + 1):  # a ray meets each triangle once
            if not len(idx):
                break
            v, txy = self.tri[t], self.txy[t]  # corners, then their x (3) and y (3)
            a, b = dx[:, None] * (txy[:, 3:] - oy[:, None]), dy[:, None] * (txy[:, :3] - ox[:, None])
            s = a - b
            # (columns by hand: much cheaper than .any(axis=1) on [M, 3])
            hit3 = v == tg[:, None]
            near = (np.abs(s) <= _ORIENT_TOL * (np.abs(a) + np.abs(b))) & ~hit3 & (v != oid[:, None])
            unsure = near[:, 0] | near[:, 1] | near[:, 2]
            hit = hit3[:, 0] | hit3[:, 1] | hit3[:, 2]
            neg = (s < 0).view(np.uint8)
            e = _EXIT_EDGE[neg[:, 0] | (neg[:, 1] << 1) | (neg[:, 2] << 2)]
            flat = np.flatnonzero(self.flat[t])
            if len(flat):
                # three collinear corners (within rounding): the ray crosses their line through
                # two of the edges; it leaves by the one it did not come in by
                nf = neg[flat].astype(bool)
                crossed = (nf != np.roll(nf, -1, axis=1)) & (self.nbr[t[flat]] != prev[flat, None])
                e[flat] = np.where(crossed.sum(axis=1) == 1, np.argmax(crossed, axis=1), -1)
            nxt = self.nbr_flat[3 * t + e]
            sure = ~unsure & ~hit & (e >= 0)
            out[idx[hit & ~unsure]] = 1
            out[idx[sure & (nxt < 0)]] = 0
            go = np.flatnonzero(sure & (nxt >= 0))
            idx, ox, oy, oid, tg, dx, dy = idx[go], ox[go], oy[go], oid[go], tg[go], dx[go], dy[go]
            prev, t = t[go], nxt[go]
        return out

    def visible(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Visibility of vertices ``b`` from vertices ``a`` (1 / 0 / -1 undecided)."""
        out = np.ones(len(a), dtype=np.int8)  # an edge of the triangulation lies in the water
        rest = np.flatnonzero(~self._is_edge(a, b))
        if len(rest):
            ar, br = a[rest], b[rest]
            t0 = self._fan_triangle(ar, self.x[br] - self.x[ar], self.y[br] - self.y[ar])
            out[rest] = self._walk(self.x[ar], self.y[ar], ar, t0, br)
        return out

    def visible_from_point(self, q: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Visibility of vertices ``b`` from the point ``q`` (1 / 0 / -1 undecided)."""
        n = len(b)
        qid = int(self.ids(q[None])[0])
        if qid >= 0:
            return self.visible(np.full(n, qid), b)
        # q inside one triangle starts there; q inside an edge starts in the triangle on the
        # side the ray goes to; anything closer to a vertex is left to covers
        ex, ey = np.roll(self.tx, -1, axis=1) - self.tx, np.roll(self.ty, -1, axis=1) - self.ty
        s, near = _orient(ex, ey, q[0] - self.tx, q[1] - self.ty)
        strict = (s > 0) & ~near & ~self.flat[:, None]  # never start in a flat triangle
        t0 = np.full(n, -1)
        inside = np.flatnonzero(strict.all(axis=1))
        on_edge = np.flatnonzero((strict.sum(axis=1) == 2) & near.any(axis=1))
        if len(inside) == 1 and not len(on_edge):
            t0[:] = inside[0]
        elif not len(inside) and 1 <= len(on_edge) <= 2:
            dx, dy = self.x[b] - q[0], self.y[b] - q[1]
            for t in on_edge:
                e = int(np.argmax(near[t]))
                into, along = _orient(ex[t, e], ey[t, e], dx, dy)
                t0[(into > 0) & ~along] = t
        return self._walk(np.full(n, q[0]), np.full(n, q[1]), np.full(n, -1), t0, b)


# --------------------------------------------------------------------------------------
# reduced visibility graph
# --------------------------------------------------------------------------------------


class _VisibilityGraph:
    """Reflex vertices of one free-water component and their bitangent visible edges.

    The edges are found node by node, only for the nodes a query can use: a node ``v`` is on
    a path of length <= ``U`` only if ``|start v| + |v goal| <= U``, so a query searches the
    graph induced by that ellipse, for growing ``U``, until the path it finds is no longer than
    ``U`` (then no node outside can improve it, nor is any reached before the goal by A* on
    the whole graph, so the path is the one the whole graph gives). The edges found stay
    cached with the graph for the next queries on the map.
    """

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
        self.mesh = _Triangulation(comp)
        self.ids = self.mesh.ids(self.pts) if self.mesh.ok else None
        #: nodes whose edges to one another are all known, and those edges (i < j, length)
        self.done = np.zeros(len(self.pts), dtype=bool)
        self._edges = [(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0))]

    # ---------------------------------------------------------------------- graph edges

    def _complete(self, nodes: np.ndarray) -> None:
        """Find the edges between ``nodes`` (not done) and every node done or in ``nodes``.

        So all edges among the nodes done are known, and a query's ellipse only costs the pairs
        it adds: pairs are screened by the bitangent test (vectorised, symmetric), then walked.
        """
        if not len(nodes):
            return
        todo = np.zeros(len(self.pts), dtype=bool)
        todo[nodes] = True
        cols = np.flatnonzero(self.done | todo)
        fresh = todo[cols][None, :]
        px, py = self.pts[:, 0], self.pts[:, 1]
        (ax, ay), (bx, by) = (self.prev - self.pts).T, (self.next - self.pts).T
        cx, cy, cax, cay, cbx, cby = px[cols], py[cols], ax[cols], ay[cols], bx[cols], by[cols]
        step = max(1, _PAIR_CHUNK // len(cols))
        for r0 in range(0, len(nodes), step):
            rows = nodes[r0:r0 + step]
            dx, dy = cx[None, :] - px[rows, None], cy[None, :] - py[rows, None]
            # tangent at both ends (see _tangent)
            keep = ((dx * ay[rows, None] - dy * ax[rows, None]) * (dx * by[rows, None] - dy * bx[rows, None])) >= 0.0
            keep &= ((dx * cay[None, :] - dy * cax[None, :]) * (dx * cby[None, :] - dy * cbx[None, :])) >= 0.0
            keep &= (dx != 0.0) | (dy != 0.0)
            keep &= ~fresh | (cols[None, :] > rows[:, None])  # each pair within ``nodes`` once
            r, c = np.nonzero(keep)
            i, j = rows[r], cols[c]
            i, j = np.minimum(i, j), np.maximum(i, j)
            ok = self._visible_pairs(i, j)
            i, j = i[ok], j[ok]
            self._edges.append((i, j, np.hypot(*(self.pts[j] - self.pts[i]).T)))
        self.done[nodes] = True

    def _subgraph(self, inside: np.ndarray, graph: nx.Graph | None = None) -> nx.Graph:
        """The graph induced by the nodes ``inside`` (all done), edges in ``np.triu_indices``
        order, so that every node lists its neighbours in increasing order."""
        i, j, w = (np.concatenate(a) for a in zip(*self._edges))
        self._edges = [(i, j, w)]
        keep = inside[i] & inside[j]
        i, j, w = i[keep], j[keep], w[keep]
        order = np.lexsort((j, i))
        graph = nx.Graph() if graph is None else graph
        graph.add_weighted_edges_from(zip(i[order].tolist(), j[order].tolist(), w[order].tolist()))
        return graph

    @property
    def graph(self) -> nx.Graph:
        """The whole reduced visibility graph (every node done)."""
        self._complete(np.flatnonzero(~self.done))
        graph = nx.Graph()
        graph.add_nodes_from(range(len(self.pts)))
        return self._subgraph(np.ones(len(self.pts), dtype=bool), graph)

    def _tangent(self, idx: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Whether the line through vertex ``idx`` along ``d`` leaves both its edges on one side.

        A shortest path only bends around a vertex along such a line; the others would cut
        into the obstacle or could be shortened, so skipping them is exact and ~4x cheaper.
        """
        p = self.pts[idx]
        return _cross(d, self.prev[idx] - p) * _cross(d, self.next[idx] - p) >= 0.0

    # ---------------------------------------------------------------------- visibility

    def _covers(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        if len(a) == 0:
            return np.zeros(0, dtype=bool)
        lines = shapely.linestrings(np.stack([a, b], axis=1))
        return shapely.covers(self.comp, lines)

    def _settle(self, status: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The walk's answers, with ``covers`` for the segments it left undecided."""
        ok = status == 1
        unsure = np.flatnonzero(status < 0)
        ok[unsure] = self._covers(a[unsure], b[unsure])
        return ok

    def _visible_pairs(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        if self.ids is None:
            return self._covers(self.pts[i], self.pts[j])
        return self._settle(self.mesh.visible(self.ids[i], self.ids[j]), self.pts[i], self.pts[j])

    def _visible_from(self, q: np.ndarray, cand: np.ndarray) -> np.ndarray:
        a = np.broadcast_to(q, (len(cand), 2))
        if self.ids is None or len(cand) == 0:
            return self._covers(a, self.pts[cand])
        return self._settle(self.mesh.visible_from_point(q, self.ids[cand]), a, self.pts[cand])

    # ---------------------------------------------------------------------- search

    def query(self, start, goal) -> tuple[float, np.ndarray]:
        s, g = np.asarray(start, float), np.asarray(goal, float)
        if self.comp.covers(LineString([s, g])):
            return math.dist(start, goal), np.array([s, g])

        k = len(self.pts)
        coords = {-1: s, -2: g}
        ends = []  # (node, visible candidates, lengths) of start and goal
        for node, q in ((-1, s), (-2, g)):
            idx = np.arange(k)
            d = self.pts - q
            cand = idx[self._tangent(idx, d) & np.any(d != 0.0, axis=1)]
            cand = cand[self._visible_from(q, cand)]
            ends.append((node, cand, np.hypot(*(self.pts[cand] - q).T)))

        def h(u, v):
            pu = coords[u] if u < 0 else self.pts[u]
            pv = coords[v] if v < 0 else self.pts[v]
            return math.hypot(pu[0] - pv[0], pu[1] - pv[1])

        reach = np.hypot(*(self.pts - s).T) + np.hypot(*(self.pts - g).T)
        base, slack, bound = math.dist(start, goal), _SLACK, None
        while True:
            limit = bound if bound is not None else base * (1.0 + slack)
            inside = reach <= limit * (1.0 + _REACH_TOL)
            self._complete(np.flatnonzero(inside & ~self.done))
            graph = self._subgraph(inside)
            for node, cand, lengths in ends:
                c = inside[cand]
                graph.add_weighted_edges_from((node, int(v), float(L)) for v, L in zip(cand[c], lengths[c]))
            try:
                nodes = nx.astar_path(graph, -1, -2, heuristic=h, weight="weight")
            except (nx.NetworkXNoPath, nx.NodeNotFound):
                if inside.all():
                    raise NoPathError("no collision-free path: start and goal are not connected") from None
                slack *= _SLACK_GROWTH
                continue
            path = np.array([coords[n] if n < 0 else self.pts[n] for n in nodes])
            length = _polyline_length(path)
            if bound is not None or length <= limit:
                return length, path
            bound = length  # a path no longer than this exists: one more search, certain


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
