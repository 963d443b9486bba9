"""Seeded scenario generator: reproducible, valid, solvable, honours its arguments."""

from __future__ import annotations

import dataclasses
import math

import pytest
from shapely.geometry import Point

from usv_torchrl.planning import shortest_path
from usv_torchrl.scenario import (
    Circle,
    GenerationError,
    Polygon,
    Rect,
    Scenario,
    ScenarioError,
    random_scenario,
    random_scenarios,
)
from usv_torchrl.scenario.free_water import passage_exists, path_exists


def test_reproducible_bit_for_bit():
    a, b = random_scenario(7), random_scenario(7)
    assert a == b and a.to_dict() == b.to_dict()
    assert random_scenario(8) != a
    kw = dict(size=(25, 15), n_obstacles=12, kinds=("triangle",), start="random", goal="random")
    assert random_scenario(3, **kw) == random_scenario(3, **kw)


@pytest.mark.parametrize("seed", range(8))
def test_defaults_give_valid_solvable_maps(seed):
    s = random_scenario(seed)
    assert s.size == (20, 20) and s.start == (1, 1) and s.goal == (19, 19)
    assert 20 <= s.n_obstacles <= 40
    assert set(s.obstacle_counts()) <= {"circle", "rect", "polygon"}
    assert s.name == f"random_{seed}"
    # a valid scenario file, and the planner solves it
    assert Scenario.from_dict(s.to_dict()) == s
    length, path = shortest_path(s)
    assert length >= s.straight_line_length and len(path) >= 2


def test_kinds_sizes_and_counts():
    s = random_scenario(1, n_obstacles=15, kinds=("triangle",), radius_range=(0.5, 0.8))
    assert s.n_obstacles == 15
    for o in s.obstacles:
        assert isinstance(o, Polygon) and len(o.vertices) == 3
        a, b, c = o.vertices  # chords of a circle of radius <= 0.8, none a sliver
        sides = [math.dist(a, b), math.dist(b, c), math.dist(c, a)]
        assert max(sides) <= 2 * 0.8 + 2e-3 and min(sides) >= 2 * 0.5 * math.sin(math.pi / 6) - 2e-3
    circles = random_scenario(2, n_obstacles=(5, 6), kinds=("circle",), radius_range=(0.4, 0.6))
    assert 5 <= circles.n_obstacles <= 6
    assert all(isinstance(o, Circle) and 0.4 - 1e-3 <= o.radius <= 0.6 + 1e-3 for o in circles.obstacles)
    rects = random_scenario(3, n_obstacles=10, kinds=("rect",), radius_range=(0.5, 1.0))
    for o in rects.obstacles:
        assert isinstance(o, Rect)
        assert all(1.0 - 2e-3 <= o.max[i] - o.min[i] <= 2.0 + 2e-3 for i in (0, 1))


@pytest.mark.parametrize("safety", [0.0, 0.4])
def test_clearance_around_start_and_goal(safety):
    for seed in range(4):
        s = random_scenario(seed, clearance=2.0, safety_radius=safety, n_obstacles=40)
        assert s.safety_radius == safety
        for p in (s.start, s.goal):
            for o in s.obstacles:
                assert o.to_shapely(inflate=safety).distance(Point(p)) >= 2.0 - 1e-9


def test_custom_and_random_endpoints():
    s = random_scenario(4, size=(30, 10), start=(0, 5), goal=(30, 5), n_obstacles=10)
    assert s.size == (30, 10) and s.start == (0, 5) and s.goal == (30, 5)
    for seed in range(5):
        r = random_scenario(seed, start="random", goal="random", n_obstacles=(10, 20))
        assert math.dist(r.start, r.goal) >= 0.5 * math.hypot(20, 20)
        shortest_path(r)
    one = random_scenario(5, start=(0, 0), goal="random", n_obstacles=10)
    assert one.start == (0, 0) and math.dist(one.start, one.goal) >= 0.5 * math.hypot(20, 20)


def test_impossible_request_raises_clear_error():
    # a 6 x 6 pond crammed with big obstacles: never solvable or placeable
    with pytest.raises(GenerationError, match="no valid, solvable map in 3 tries") as info:
        random_scenario(0, size=(6, 6), n_obstacles=30, radius_range=(1.0, 1.5), clearance=0.5, max_tries=3)
    assert isinstance(info.value, ScenarioError)
    assert "seed=0" in str(info.value)


@pytest.mark.parametrize(
    "kw",
    [
        dict(n_obstacles=(5, 2)),
        dict(n_obstacles=-1),
        dict(n_obstacles="many"),
        dict(kinds=("hexagon",)),
        dict(kinds=()),
        dict(radius_range=(0.0, 1.0)),
        dict(radius_range=(2.0, 1.0)),
        dict(size=(0, 10)),
        dict(start=(30, 1)),
        dict(clearance=-1),
        dict(max_tries=0),
    ],
)
def test_bad_arguments(kw):
    with pytest.raises(ValueError):
        random_scenario(0, **kw)


def test_random_scenarios():
    maps = random_scenarios(4, seed=11, n_obstacles=(10, 15))
    assert len(maps) == 4 and len(set(maps)) == 4
    assert maps == random_scenarios(4, seed=11, n_obstacles=(10, 15))
    assert random_scenarios(4, seed=12, n_obstacles=(10, 15)) != maps
    named = random_scenarios(2, seed=11, n_obstacles=(10, 15), name="train")
    assert [m.name for m in named] == ["train_0", "train_1"]
    assert [m.obstacles for m in named] == [m.obstacles for m in maps[:2]]
    assert random_scenarios(0, seed=1) == []


def test_generated_map_round_trips_through_yaml(tmp_path):
    s = random_scenario(9, safety_radius=0.25)
    assert Scenario.from_yaml(s.to_yaml(tmp_path / "r.yaml")) == s


def _wall_with_gap(gap: float) -> Scenario:
    """A wall across a 10 x 10 map at y in [4, 5], open only by a gap of ``gap`` m at x = 5."""
    half = gap / 2
    return Scenario(size=(10.0, 10.0), start=(5.0, 1.0), goal=(5.0, 9.0), name="gap",
                    obstacles=(Rect(min=(0.0, 4.0), max=(5.0 - half, 5.0)),
                               Rect(min=(5.0 + half, 4.0), max=(10.0, 5.0))))


def test_passage_exists_is_the_narrowest_gap_of_the_best_route():
    s = _wall_with_gap(0.4)
    assert path_exists(s) and passage_exists(s, 0.0)
    assert passage_exists(s, 0.39) and not passage_exists(s, 0.41)
    # a safety radius narrows every gap by twice itself
    grown = dataclasses.replace(s, safety_radius=0.1)
    assert passage_exists(grown, 0.19) and not passage_exists(grown, 0.21)
    # a second, wider way round counts: the widest route decides
    moved = dataclasses.replace(s, obstacles=(s.obstacles[0], Rect(min=(5.2, 4.0), max=(9.0, 5.0))))
    assert passage_exists(moved, 1.9) and not passage_exists(moved, 2.1)  # 1 m to the edge: half the width
    with pytest.raises(ValueError, match="width must be >= 0"):
        passage_exists(s, -0.1)


def test_min_passage_redraws_maps_without_a_wide_route():
    kw = dict(size=(20.0, 20.0), n_obstacles=(20, 40), start=(0.0, 0.0), goal=(19.0, 19.0))
    # map 2 of this seed (benchmarks/unseen_maps.py) opens its start pocket by gaps of 0.39/0.49 m
    plain = random_scenarios(6, 5151, **kw)
    wide = random_scenarios(6, 5151, min_passage=0.8, **kw)
    assert [a == b for a, b in zip(plain, wide)] == [True, True, False, True, True, True]
    assert not passage_exists(plain[2], 0.8) and all(passage_exists(s, 0.8) for s in wide)
    assert random_scenarios(6, 5151, min_passage=0.0, **kw) == plain  # 0: the maps it always gave
    with pytest.raises(GenerationError, match=r"last problem: no route from start to goal through gaps >= 5 m"):
        random_scenario(0, n_obstacles=30, clearance=3.0, min_passage=5.0, max_tries=2)


@pytest.mark.parametrize("bad", [-0.1, 2.5, "wide", True])
def test_min_passage_bad_values(bad):
    with pytest.raises(ValueError, match=r"min_passage must lie in \[0, 2 \* clearance = 2\]"):
        random_scenario(0, min_passage=bad)
