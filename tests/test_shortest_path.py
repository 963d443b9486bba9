"""Reference planner: hand-computable lengths, collision-free waypoints, edge cases, and the
same answers as the dense planner it replaced (recorded in tests/data)."""

from __future__ import annotations

import importlib
import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point

from usv_torchrl.planning import shortest_path
from usv_torchrl.scenario import Circle, Polygon, Rect, Scenario, ScenarioError, random_scenario
from usv_torchrl.scenario.free_water import CLEARANCE_TOL, NoPathError, map_key, path_exists, water_components

# the module (the package re-exports the function under the same name)
planner = importlib.import_module("usv_torchrl.planning.shortest_path")

PRESETS = Path(__file__).resolve().parents[1] / "conf" / "scenario"
#: Lengths and waypoints of the dense planner (every bitangent pair through ``covers``, commit
#: 3fccbb6), written by ``benchmarks/planner_speed.py --record``, with each map's scenario.
REFERENCE = json.loads((Path(__file__).parent / "data" / "shortest_path_reference.json").read_text())["maps"]
TOL = 1e-5  # lengths: the planner's clearance tolerance adds ~1e-6 m per bend


def scenario(obstacles=(), size=(20, 20), start=(0, 0), goal=(19, 19), **kw) -> Scenario:
    return Scenario(size=size, start=start, goal=goal, obstacles=tuple(obstacles), **kw).validate()


def assert_collision_free(s: Scenario, path: np.ndarray):
    """Waypoints start and end at start/goal, every leg stays in the water and keeps at
    least safety_radius (plus most of the planner's tolerance) from every true obstacle."""
    assert path.shape[1] == 2 and len(path) >= 2
    assert tuple(path[0]) == s.start and tuple(path[-1]) == s.goal
    water = shapely.box(0, 0, s.width, s.height).buffer(1e-9, join_style="mitre")
    need = s.safety_radius + 0.9 * CLEARANCE_TOL
    for a, b in zip(path[:-1], path[1:]):
        leg = LineString([a, b])
        assert water.covers(leg), f"leg {a}->{b} leaves the water"
        for i, o in enumerate(s.obstacles):
            if isinstance(o, Circle):  # exact circle, not the planner's polygon
                clearance = Point(o.center).distance(leg) - o.radius
            else:
                shape = o.to_shapely()
                assert not shapely.relate_pattern(leg, shape, "T********"), (i, a, b)
                clearance = shape.distance(leg)
            assert clearance >= need, f"leg {a}->{b} passes {clearance:.3g} m from obstacles[{i}]"


def length_of(path: np.ndarray) -> float:
    return float(np.sum(np.hypot(*np.diff(path, axis=0).T)))


# --------------------------------------------------------------------------------------
# hand-computable maps
# --------------------------------------------------------------------------------------


def test_open_water_is_the_straight_line_exactly():
    s = scenario()
    length, path = shortest_path(s)
    assert length == math.hypot(19, 19)
    assert path.tolist() == [[0.0, 0.0], [19.0, 19.0]]
    assert path.dtype == np.float64


def test_square_blocking_the_diagonal():
    # rect [8, 13] x [9, 11] blocks the line (2, 2) -> (18, 18); going round its top-left
    # corner (8, 11) is shorter than round (13, 9): 10.817 + 12.207 vs 13.038 + 10.296.
    s = scenario([Rect((8, 9), (13, 11))], start=(2, 2), goal=(18, 18))
    length, path = shortest_path(s)
    assert length == pytest.approx(math.hypot(6, 9) + math.hypot(10, 7), abs=TOL)
    assert len(path) == 3 and path[1] == pytest.approx([8, 11], abs=TOL)
    assert_collision_free(s, path)


def test_symmetric_square_from_the_corner():
    s = scenario([Rect((9, 9), (11, 11))], goal=(20, 20))
    length, path = shortest_path(s)
    assert length == pytest.approx(2 * math.hypot(11, 9), abs=TOL)
    assert_collision_free(s, path)


def tangent_path_length(center, r, a, b) -> float:
    """Exact shortest A->B length around a disk (A, B outside, segment AB blocked)."""
    c = np.asarray(center, float)
    da, db = math.dist(a, c), math.dist(b, c)
    angle = math.acos(np.dot(np.subtract(a, c), np.subtract(b, c)) / (da * db))
    arc = angle - math.acos(r / da) - math.acos(r / db)
    return math.sqrt(da**2 - r**2) + math.sqrt(db**2 - r**2) + r * arc


@pytest.mark.parametrize("safety", [0.0, 0.5])
def test_circle_within_one_percent_of_the_tangent_path(safety):
    s = scenario([Circle((10, 10.3), 2.0)], start=(2, 10), goal=(18, 10), safety_radius=safety)
    exact = tangent_path_length((10, 10.3), 2.0 + safety, (2, 10), (18, 10))
    length, path = shortest_path(s)
    assert exact <= length <= 1.01 * exact
    assert_collision_free(s, path)
    finer, _ = shortest_path(s, circle_segments=128)
    assert exact <= finer < length  # more sides, closer to the circle


def test_coastline_reaching_past_the_edge():
    # a breakwater from below the bottom edge up to y = 15: go over its top
    s = scenario([Rect((5, -1), (6, 15))], goal=(20, 0))
    length, path = shortest_path(s)
    assert length == pytest.approx(math.hypot(5, 15) + 1 + math.hypot(14, 15), abs=TOL)
    assert_collision_free(s, path)


def test_obstacle_ending_exactly_at_the_edge_seals_it():
    s = scenario([Rect((5, 0), (6, 15))], goal=(20, 0))
    length, _ = shortest_path(s)
    assert length == pytest.approx(math.hypot(5, 15) + 1 + math.hypot(14, 15), abs=TOL)


def test_corner_touching_obstacles_leave_no_gap():
    # two squares touching at (10, 10), on the diagonal: a point boat must not pass there
    s = scenario([Rect((8, 10), (10, 12)), Rect((10, 8), (12, 10))], goal=(20, 20))
    length, path = shortest_path(s)
    assert length == pytest.approx(2 * math.hypot(8, 12), abs=TOL)
    assert_collision_free(s, path)


def test_start_and_goal_on_the_edge_of_the_water():
    # along the left edge, past an obstacle: the straight edge line stays valid
    s = scenario([Rect((9, 9), (11, 11))], goal=(0, 20))
    length, path = shortest_path(s)
    assert length == 20.0 and len(path) == 2
    # from the corner (0, 0) along the bottom edge, round a coastline obstacle
    s = scenario([Rect((8, -1), (9, 3))], goal=(20, 0))
    length, path = shortest_path(s)
    assert length == pytest.approx(math.hypot(8, 3) + 1 + math.hypot(11, 3), abs=TOL)
    assert_collision_free(s, path)


def test_overlapping_obstacles():
    obstacles = [
        Rect((6, 6), (10, 8)),
        Rect((8, 6), (10, 12)),  # overlaps: an L
        Circle((10, 12), 1.5),  # overlaps the L's end
        Polygon(((4, 9), (8, 7), (7, 11))),  # overlaps the L's corner
    ]
    s = scenario(obstacles)
    length, path = shortest_path(s)
    assert length > s.straight_line_length
    assert_collision_free(s, path)
    ref, _ = shortest_path(s, circle_segments=8, backend="extremitypathfinder")
    mine, _ = shortest_path(s, circle_segments=8)
    assert mine == pytest.approx(ref, abs=TOL)


def test_safety_radius_lengthens_and_keeps_clearance():
    obstacles = [Rect((8, 9), (13, 11)), Circle((5, 2), 1.0), Polygon(((12, 14), (15, 12), (15, 16)))]
    plain, _ = shortest_path(scenario(obstacles, start=(2, 2), goal=(18, 18)))
    s = scenario(obstacles, start=(2, 2), goal=(18, 18), safety_radius=0.6)
    safe, path = shortest_path(s)
    assert safe > plain
    assert_collision_free(s, path)


# --------------------------------------------------------------------------------------
# failures
# --------------------------------------------------------------------------------------


def test_wall_across_the_map_has_no_path():
    s = Scenario((20, 20), (0, 0), (19, 19), obstacles=(Rect((-1, 9), (21, 10)),))
    assert not path_exists(s)
    with pytest.raises(NoPathError, match="no collision-free path") as info:
        shortest_path(s)
    assert isinstance(info.value, ScenarioError)


def test_enclosed_goal_has_no_path():
    ring = (Rect((14, 14), (20, 15)), Rect((14, 14), (15, 20)))  # goal's corner boxed in
    s = Scenario((20, 20), (0, 0), (19, 19), obstacles=ring)
    assert not path_exists(s)
    with pytest.raises(NoPathError):
        shortest_path(s)


def test_safety_radius_can_close_a_corridor():
    walls = (Rect((-1, 9), (9.5, 10)), Rect((10.5, 9), (21, 10)))  # 1 m gap at x = 10
    open_ = Scenario((20, 20), (0, 0), (19, 19), obstacles=walls)
    assert path_exists(open_)
    assert_collision_free(open_, shortest_path(open_)[1])
    closed = Scenario((20, 20), (0, 0), (19, 19), obstacles=walls, safety_radius=0.5)
    assert not path_exists(closed)
    with pytest.raises(NoPathError):
        shortest_path(closed)


def test_start_inside_an_obstacle_is_no_path():
    s = Scenario((20, 20), (10, 10), (19, 19), obstacles=(Circle((10, 10), 1),))
    with pytest.raises(NoPathError, match="start .* is not in free water"):
        shortest_path(s)


# --------------------------------------------------------------------------------------
# presets, random maps, caching
# --------------------------------------------------------------------------------------


# Fixed maps only: conf/scenario/random.yaml describes a generator (tests/test_generalist.py).
FIXED_PRESETS = [p.stem for p in sorted(PRESETS.glob("*.yaml")) if "generator:" not in p.read_text()]


def test_the_generated_scenario_is_the_only_non_fixed_preset():
    assert sorted({p.stem for p in PRESETS.glob("*.yaml")} - set(FIXED_PRESETS)) == ["random"]


@pytest.mark.parametrize("name", FIXED_PRESETS)
def test_presets_have_collision_free_reference_paths(name):
    s = Scenario.from_yaml(PRESETS / f"{name}.yaml")
    length, path = shortest_path(s)
    assert length >= s.straight_line_length
    assert length == pytest.approx(length_of(path), rel=1e-12)
    assert_collision_free(s, path)
    # the reverse trip is the same path backwards
    back_length, back = shortest_path(s.reversed())
    assert back_length == pytest.approx(length, abs=1e-9)


def test_agrees_with_extremitypathfinder():
    maps = [Scenario.from_yaml(PRESETS / "paper_20x20.yaml")] + [
        random_scenario(seed, n_obstacles=(8, 12), kinds=("rect", "triangle"), start="random", goal="random")
        for seed in range(3)
    ]
    for s in maps:
        mine, path = shortest_path(s)
        ref, ref_path = shortest_path(s, backend="extremitypathfinder")
        assert mine == pytest.approx(ref, abs=TOL), s.name
        assert_collision_free(s, path)


@pytest.mark.parametrize("seed", range(6))
def test_random_maps(seed):
    s = random_scenario(seed, safety_radius=0.2 if seed % 2 else 0.0)
    length, path = shortest_path(s)
    assert length >= s.straight_line_length
    assert_collision_free(s, path)


def test_cache_returns_fresh_arrays():
    s = Scenario.from_yaml(PRESETS / "paper_20x20.yaml")
    length, path = shortest_path(s)
    path[1] = [-5, -5]
    again_length, again = shortest_path(s)
    assert again_length == length and again[1].tolist() != [-5, -5]
    # an equal scenario built separately hits the same cache entry
    assert shortest_path(Scenario.from_dict(s.to_dict()))[0] == length


def test_unknown_backend():
    with pytest.raises(ValueError, match="unknown backend"):
        shortest_path(scenario(), backend="rrt")


def test_detour_needs_a_wider_search_ellipse():
    # a wall from the west edge to x = 15 between start and goal: the path (1.9x the straight
    # line) lies outside the first ellipses searched (1.01x, 1.04x, 1.16x, 1.64x), so the search
    # widens until it is certain
    s = scenario([Rect((-1, 9.5), (15, 10.5))], start=(2, 2), goal=(2, 18))
    length, path = shortest_path(s)
    assert length == pytest.approx(2 * math.hypot(13, 7.5) + 1, abs=TOL)
    assert len(path) == 4 and path[1] == pytest.approx([15, 9.5], abs=TOL)
    assert_collision_free(s, path)
    ref, _ = shortest_path(s, backend="extremitypathfinder")
    assert length == pytest.approx(ref, abs=TOL)


# --------------------------------------------------------------------------------------
# the fast planner gives the dense planner's answers
# --------------------------------------------------------------------------------------


def test_reference_file_covers_every_preset_and_generated_maps():
    names = [r["map"] for r in REFERENCE]
    for name in FIXED_PRESETS:
        assert name in names and f"{name} reversed" in names
    assert sum(n.startswith("random[") for n in names) == 6  # the generated preset's first maps
    assert sum(n.startswith("random_scenarios(") for n in names) == 18
    assert {"jagged_1000", "archipelago_1000", "coast_1000", "jagged_2000"} <= set(names)


@pytest.mark.parametrize("row", REFERENCE, ids=[r["map"] for r in REFERENCE])
def test_same_length_and_path_as_the_dense_planner(row):
    s = Scenario.from_dict(row["scenario"])
    length, path = shortest_path(s)
    assert length == pytest.approx(row["length"], rel=1e-9, abs=0)
    assert path.tolist() == row["path"]  # same waypoints, bit for bit


def bitangent_edges_by_covers(graph) -> list:
    """The dense planner's graph, by definition: every pair of reflex vertices whose line is
    tangent at both ends and whose segment ``covers`` holds in the water."""
    k = len(graph.pts)
    i, j = np.triu_indices(k, 1)
    d = graph.pts[j] - graph.pts[i]
    keep = graph._tangent(i, d) & graph._tangent(j, d) & np.any(d != 0.0, axis=1)
    i, j = i[keep], j[keep]
    ok = shapely.covers(graph.comp, shapely.linestrings(np.stack([graph.pts[i], graph.pts[j]], axis=1)))
    i, j = i[ok], j[ok]
    return list(zip(i.tolist(), j.tolist(), np.hypot(*(graph.pts[j] - graph.pts[i]).T).tolist()))


GRAPH_MAPS = [r for r in REFERENCE if r["map"] in (*FIXED_PRESETS, "archipelago_1000")]


@pytest.mark.parametrize("row", GRAPH_MAPS, ids=[r["map"] for r in GRAPH_MAPS])
def test_whole_graph_is_the_dense_planners(row):
    s = Scenario.from_dict(row["scenario"])
    for comp in water_components(map_key(s, 32)):
        graph = planner._VisibilityGraph(comp)
        assert graph.mesh.ok
        assert list(graph.graph.edges(data="weight")) == bitangent_edges_by_covers(graph)


def test_a_query_finds_only_the_edges_it_needs():
    row = next(r for r in REFERENCE if r["map"] == "coast_1000")
    s = Scenario.from_dict(row["scenario"])
    planner._shortest_path_cached.cache_clear()
    planner._visibility_graph.cache_clear()
    shortest_path(s)
    graph = planner._visibility_graph(map_key(s, 32), 0)
    searched = int(graph.done.sum())
    assert 0 < searched < len(graph.pts) / 2  # a channel: the ellipse around the line is thin
    # the reverse trip shares the map's graph and the same ellipse: nothing new to find
    back_length, back = shortest_path(s.reversed())
    assert int(graph.done.sum()) == searched
    assert back_length == pytest.approx(row["length"], rel=1e-9) and back[::-1].tolist() == row["path"]


def test_without_a_valid_triangulation_every_segment_goes_to_covers(monkeypatch):
    row = next(r for r in REFERENCE if r["map"] == "map_25x25_80")
    comp = water_components(map_key(Scenario.from_dict(row["scenario"]), 32))[0]
    monkeypatch.setattr(planner.shapely, "constrained_delaunay_triangles", lambda g: shapely.GeometryCollection())
    graph = planner._VisibilityGraph(comp)
    assert not graph.mesh.ok and graph.ids is None
    assert list(graph.graph.edges(data="weight")) == bitangent_edges_by_covers(graph)
    length, path = graph.query(row["scenario"]["start"], row["scenario"]["goal"])
    assert length == pytest.approx(row["length"], rel=1e-9) and path.tolist() == row["path"]


# --------------------------------------------------------------------------------------
# the triangle walk: exact, or undecided (then covers decides)
# --------------------------------------------------------------------------------------


def walk_statuses(s: Scenario, origin=None):
    """Walk answers and covers answers for every vertex (or ``origin``) to every vertex."""
    comp = water_components(map_key(s, 32))[0]
    mesh = planner._Triangulation(comp)
    assert mesh.ok
    n = len(mesh.keys)
    xy = np.stack([mesh.x, mesh.y], axis=1)
    if origin is None:
        a, b = (v.ravel() for v in np.meshgrid(np.arange(n), np.arange(n), indexing="ij"))
        a, b = a[a != b], b[a != b]
        status, start = mesh.visible(a, b), xy[a]
    else:
        q = np.asarray(origin, float)
        b = np.flatnonzero(np.any(xy != q, axis=1))
        status, start = mesh.visible_from_point(q, b), np.broadcast_to(q, (len(b), 2))
    truth = shapely.covers(comp, shapely.linestrings(np.stack([start, xy[b]], axis=1)))
    return status, truth, start, xy[b]


def test_walk_agrees_with_covers_and_leaves_grazing_segments_undecided():
    # three squares in a row with their tops on one line: segments along it pass through
    # corners and run along edges, the cases left to covers
    squares = [Rect((2, 8), (4, 12)), Rect((6, 9), (8, 12)), Rect((10, 10), (12, 12))]
    status, truth, a, b = walk_statuses(scenario(squares, goal=(19, 0)))
    assert np.all(truth[status == 1]) and not np.any(truth[status == 0])
    tops = np.abs(a[:, 1] - 12) < 1e-3
    along = tops & (np.abs(b[:, 1] - 12) < 1e-3) & (a[:, 0] == a[tops, 0].min()) & (b[:, 0] == a[tops, 0].max())
    assert along.sum() == 1  # from the first square's top-left corner to the last one's top-right
    assert status[along] == -1 and truth[along]  # undecided, and covers accepts it: it stays on edges
    # the others undecided also graze a corner, run along an edge or leave into an obstacle
    # (no bitangent does): a third of all vertex pairs on this axis-aligned map
    assert np.mean(status >= 0) > 0.6


@pytest.mark.parametrize("origin", [(0, 0), (20, 20), (0, 5), (10, 19.5), (5.5, 3.25)],
                         ids=["shell corner", "far corner", "on the west edge", "inside near the edge", "inside"])
def test_walk_from_a_point_agrees_with_covers(origin):
    squares = [Rect((2, 8), (4, 12)), Rect((6, 9), (8, 12)), Circle((14, 6), 2.0), Polygon(((9, 2), (12, 3), (10, 5)))]
    status, truth, _, _ = walk_statuses(scenario(squares, goal=(19, 0)), origin)
    assert np.all(truth[status == 1]) and not np.any(truth[status == 0])
    assert np.mean(status >= 0) > 0.9  # the walk decides nearly all of them itself


def test_walk_through_sliver_triangles():
    # the mitred growth of a sharp spike leaves two vertices ~1e-9 m apart: the triangulation
    # then has a sliver (flat within rounding), which the walk crosses edge to edge
    row = next(r for r in REFERENCE if r["map"] == "jagged_2000")
    s = Scenario.from_dict(row["scenario"])
    comp = water_components(map_key(s, 32))[0]
    mesh = planner._Triangulation(comp)
    (flat,) = np.flatnonzero(mesh.flat)
    corners = np.stack([mesh.tx[flat], mesh.ty[flat]], axis=1)
    assert np.sort(np.abs(np.diff(corners[[0, 1, 2, 0]], axis=0)).max(axis=1))[0] < 1e-8
    xy = np.stack([mesh.x, mesh.y], axis=1)
    # segments from the vertices around it to every vertex that cross one of its long edges:
    # the walk goes through the sliver (~300 of them: covers is slow on this map)
    a = np.flatnonzero(np.hypot(*(xy - corners[0]).T) < 30.0)
    a, b = (v.ravel() for v in np.meshgrid(a, np.arange(len(xy)), indexing="ij"))
    lines = shapely.linestrings(np.stack([xy[a], xy[b]], axis=1))
    across = np.zeros(len(lines), dtype=bool)
    for u, v in ((0, 1), (1, 2), (2, 0)):
        across |= shapely.crosses(shapely.LineString(corners[[u, v]]), lines)
    across = np.flatnonzero(across)
    across = across[:: max(1, len(across) // 300)]
    status = mesh.visible(a[across], b[across])
    truth = shapely.covers(comp, lines[across])
    assert np.all(truth[status == 1]) and not np.any(truth[status == 0])
    assert (status >= 0).sum() > 100 and truth[status == 1].sum() > 10
