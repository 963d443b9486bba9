"""Reference planner: hand-computable lengths, collision-free waypoints, edge cases."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point

from usv_torchrl.planning import shortest_path
from usv_torchrl.scenario import Circle, Polygon, Rect, Scenario, ScenarioError, random_scenario
from usv_torchrl.scenario.free_water import CLEARANCE_TOL, NoPathError, path_exists

PRESETS = Path(__file__).resolve().parents[1] / "conf" / "scenario"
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
