"""Scenario schema: validation messages, YAML round trip, presets, CLI and rendering."""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path

import pytest
import shapely
from shapely.geometry import Point

from usv_torchrl.planning import shortest_path
from usv_torchrl.scenario import Circle, NoPathError, Polygon, Rect, Scenario, ScenarioError
from usv_torchrl.scenario.__main__ import main

from conftest import scenario_error

ROOT = Path(__file__).resolve().parents[1]
PRESETS = ROOT / "conf" / "scenario"
PRESET_NAMES = [
    "paper_20x20",
    "paper_20x20_dense",
    "paper_triangles",
    "map_25x25_80",
    "map_15x15_50",
    "open_20x20",
]


def base(**over) -> dict:
    d = {"size": [20, 20], "start": [0, 0], "goal": [19, 19], "obstacles": []}
    d.update(over)
    return d


def with_obstacle(obstacle, n_before: int = 0) -> dict:
    """A map whose obstacle number ``n_before`` is ``obstacle`` (after valid fillers)."""
    fillers = [{"rect": {"min": [2 + 3 * i, 10], "max": [3 + 3 * i, 11]}} for i in range(n_before)]
    return base(obstacles=[*fillers, obstacle])


error_of = scenario_error


# --------------------------------------------------------------------------------------
# validation errors: each names the file, the field (with obstacle index) and the problem
# --------------------------------------------------------------------------------------

CIRCLE = {"center": [6, 5], "radius": 1.0}

ERROR_CASES = {
    # top level
    "unknown top key": (base(obstacle=[]), ["unknown key 'obstacle'", "did you mean 'obstacles'"]),
    "missing size": ({"start": [0, 0], "goal": [1, 1]}, ["missing required key 'size'"]),
    "missing start": ({"size": [5, 5], "goal": [1, 1]}, ["missing required key 'start'"]),
    "missing goal": ({"size": [5, 5], "start": [1, 1]}, ["missing required key 'goal'"]),
    "name not str": (base(name=3), ["name: must be a string"]),
    "size negative": (base(size=[-20, 20]), ["size[0]: must be > 0"]),
    "size zero": (base(size=[20, 0]), ["size[1]: must be > 0"]),
    "size length": (base(size=[20, 20, 3]), ["size: must have exactly 2 numbers"]),
    "size string": (base(size="20x20"), ["size: must be a list [x, y]", "str"]),
    "size bool": (base(size=[True, 20]), ["size[0]: must be a number", "bool"]),
    "start string number": (base(start=["0", 0]), ["start[0]: must be a number", "str"]),
    "start nan": (base(start=[float("nan"), 0]), ["start[0]: must be finite"]),
    "goal inf": (base(goal=[19, float("inf")]), ["goal[1]: must be finite"]),
    "goal length": (base(goal=[19]), ["goal: must have exactly 2 numbers"]),
    "goal_radius zero": (base(goal_radius=0), ["goal_radius: must be > 0"]),
    "goal_radius bool": (base(goal_radius=True), ["goal_radius: must be a number", "bool"]),
    "safety negative": (base(safety_radius=-0.1), ["safety_radius: must be >= 0"]),
    "safety string": (base(safety_radius="0.2"), ["safety_radius: must be a number", "str"]),
    "obstacles not list": (base(obstacles={"circle": CIRCLE}), ["obstacles: must be a list"]),
    # obstacle structure
    "obstacle not mapping": (with_obstacle([1, 2], 2), ["obstacles[2]: must be a mapping"]),
    "unknown kind": (with_obstacle({"square": CIRCLE}, 1), ["obstacles[1]", "unknown obstacle kind 'square'"]),
    "kind typo": (with_obstacle({"circel": CIRCLE}), ["obstacles[0]", "did you mean 'circle'"]),
    "two kinds": (
        with_obstacle({"circle": CIRCLE, "rect": {"min": [1, 1], "max": [2, 2]}}),
        ["obstacles[0]: must have exactly one key"],
    ),
    "circle unknown key": (
        with_obstacle({"circle": {**CIRCLE, "colour": "red"}}, 3),
        ["obstacles[3].circle.colour: unknown key 'colour'"],
    ),
    "circle missing radius": (
        with_obstacle({"circle": {"center": [6, 5]}}),
        ["obstacles[0].circle: missing required key 'radius'"],
    ),
    "circle body not mapping": (
        with_obstacle({"circle": [6, 5, 1]}),
        ["obstacles[0].circle: must be a mapping"],
    ),
    "circle radius negative": (
        with_obstacle({"circle": {"center": [6, 5], "radius": -1}}, 3),
        ["obstacles[3].circle.radius: must be > 0", "-1"],
    ),
    "circle radius zero": (
        with_obstacle({"circle": {"center": [6, 5], "radius": 0}}),
        ["obstacles[0].circle.radius: must be > 0"],
    ),
    "circle radius bool": (
        with_obstacle({"circle": {"center": [6, 5], "radius": True}}),
        ["obstacles[0].circle.radius: must be a number, got bool"],
    ),
    "circle radius string": (
        with_obstacle({"circle": {"center": [6, 5], "radius": "1"}}),
        ["obstacles[0].circle.radius: must be a number, got str"],
    ),
    "circle radius nan": (
        with_obstacle({"circle": {"center": [6, 5], "radius": float("nan")}}),
        ["obstacles[0].circle.radius: must be finite"],
    ),
    "circle center length": (
        with_obstacle({"circle": {"center": [6, 5, 0], "radius": 1}}, 1),
        ["obstacles[1].circle.center: must have exactly 2 numbers"],
    ),
    "circle center scalar": (
        with_obstacle({"circle": {"center": 6, "radius": 1}}),
        ["obstacles[0].circle.center: must be a list"],
    ),
    "rect unknown key": (
        with_obstacle({"rect": {"min": [1, 1], "max": [2, 2], "angle": 3}}),
        ["obstacles[0].rect.angle: unknown key"],
    ),
    "rect missing max": (
        with_obstacle({"rect": {"min": [1, 1]}}),
        ["obstacles[0].rect: missing required key 'max'"],
    ),
    "rect min>max x": (
        with_obstacle({"rect": {"min": [5, 1], "max": [2, 2]}}, 2),
        ["obstacles[2].rect: min must be < max on x"],
    ),
    "rect min==max y": (
        with_obstacle({"rect": {"min": [1, 2], "max": [2, 2]}}),
        ["obstacles[0].rect: min must be < max on y"],
    ),
    "rect max nan": (
        with_obstacle({"rect": {"min": [1, 1], "max": [2, float("inf")]}}),
        ["obstacles[0].rect.max[1]: must be finite"],
    ),
    "polygon not list": (
        with_obstacle({"polygon": {"vertices": [[1, 1], [2, 1], [1, 2]]}}),
        ["obstacles[0].polygon: must be a list of [x, y] vertices"],
    ),
    "polygon two vertices": (
        with_obstacle({"polygon": [[1, 1], [2, 2]]}, 1),
        ["obstacles[1].polygon: needs at least 3 vertices, got 2"],
    ),
    "polygon bad vertex": (
        with_obstacle({"polygon": [[1, 1], [2, 1], [2, "x"]]}),
        ["obstacles[0].polygon[2][1]: must be a number"],
    ),
    "polygon short vertex": (
        with_obstacle({"polygon": [[1, 1], [2], [2, 2]]}),
        ["obstacles[0].polygon[1]: must have exactly 2 numbers"],
    ),
    "polygon repeated vertex": (
        with_obstacle({"polygon": [[1, 1], [3, 1], [3, 1], [2, 3]]}),
        ["obstacles[0].polygon[2]: vertex (3, 1) repeats vertex 1"],
    ),
    "polygon closed ring": (
        with_obstacle({"polygon": [[1, 1], [3, 1], [2, 3], [1, 1]]}),
        ["obstacles[0].polygon[0]", "do not close the ring"],
    ),
    "polygon collinear": (
        with_obstacle({"polygon": [[1, 1], [2, 2], [3, 3]]}),
        ["obstacles[0].polygon: is degenerate (zero area"],
    ),
    "polygon bow tie": (
        with_obstacle({"polygon": [[1, 1], [3, 3], [3, 1], [1, 3]]}, 2),
        ["obstacles[2].polygon: is not a simple polygon", "Self-intersection"],
    ),
    "polygon self-touching": (
        with_obstacle({"polygon": [[1, 1], [5, 1], [3, 3], [5, 5], [1, 5], [3, 3]]}),
        ["obstacles[0].polygon: is not a simple polygon"],
    ),
    # geometry
    "start outside": (base(start=[-0.1, 0]), ["start: (-0.1, 0) lies outside the water [0, 20] x [0, 20]"]),
    "goal outside": (base(goal=[19, 20.5]), ["goal: (19, 20.5) lies outside the water"]),
    "goal within goal radius": (
        base(start=[5, 5], goal=[5.3, 5], goal_radius=0.5),
        ["goal: (5.3, 5) is within goal_radius 0.5 of the start"],
    ),
    "start in circle": (
        base(start=[6, 5], obstacles=[{"rect": {"min": [1, 1], "max": [2, 2]}}, {"circle": CIRCLE}]),
        ["start: (6, 5) lies inside", "obstacles[1] (circle)"],
    ),
    "start on rect edge": (
        base(start=[2, 1.5], obstacles=[{"rect": {"min": [1, 1], "max": [2, 2]}}]),
        ["start: (2, 1.5) lies inside (or on the edge of) obstacles[0] (rect)"],
    ),
    "goal in polygon": (
        base(goal=[15, 4], obstacles=[{"polygon": [[14, 3], [16, 3], [15, 5]]}]),
        ["goal: (15, 4) lies inside", "obstacles[0] (polygon)"],
    ),
    "goal in safety margin": (
        base(goal=[7.3, 5], safety_radius=0.5, obstacles=[{"circle": CIRCLE}]),
        ["goal: (7.3, 5)", "obstacles[0] (circle) inflated by safety_radius 0.5"],
    ),
    "empty": (None, ["is empty"]),
    "top-level list": ([1, 2], ["top level must be a mapping, got list"]),
}


@pytest.mark.parametrize("case", list(ERROR_CASES), ids=list(ERROR_CASES))
def test_validation_error_names_source_field_and_problem(case):
    d, expected = ERROR_CASES[case]
    msg = error_of(d)
    for part in expected:
        assert part in msg, f"{part!r} not in {msg!r}"


def test_error_attributes():
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(
            with_obstacle({"circle": {"center": [6, 5], "radius": -1}}, 3), source="f.yaml"
        )
    err = info.value
    assert isinstance(err, ValueError)
    assert (err.source, err.field) == ("f.yaml", "obstacles[3].circle.radius")
    assert "must be > 0" in err.problem


def test_no_path_is_an_error_naming_the_file():
    wall = {"rect": {"min": [-1, 9], "max": [21, 10]}}
    with pytest.raises(NoPathError) as info:
        Scenario.from_dict(base(obstacles=[wall]), source="walled.yaml")
    assert str(info.value).startswith("walled.yaml: no collision-free path from start (0, 0) to goal (19, 19)")
    # the caller can skip the reachability check
    s = Scenario.from_dict(base(obstacles=[wall]), check_path=False)
    assert s.n_obstacles == 1


def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "text, expected",
    [
        ("", "is empty"),
        ("# only a comment\n", "is empty"),
        ("- 1\n- 2\n", "top level must be a mapping, got list"),
        ("just a string\n", "top level must be a mapping, got str"),
        ("size: [20, 20]\nstart: [0, 0]\ngoal: [1, 1\n", "invalid YAML"),
        ("size: [20, 20]\nsize: [10, 10]\nstart: [0, 0]\ngoal: [5, 5]\n", "duplicate key 'size'"),
        (
            "size: [20, 20]\nstart: [0, 0]\ngoal: [5, 5]\nobstacles:\n"
            "  - circle: {center: [9, 9], radius: 1}\n"
            "  - circle: {center: [3, 3], radius: 1, radius: 2}\n",
            "duplicate key 'radius'",
        ),
        (
            "size: [20, 20]\nstart: [0, 0]\ngoal: [5, 5]\nobstacles:\n"
            "  - circle: {center: [9, 9], radius: yes}\n",
            "obstacles[0].circle.radius: must be a number, got bool",
        ),
    ],
)
def test_yaml_file_errors_name_the_file(tmp_path, text, expected):
    p = write(tmp_path, "bad.yaml", text)
    with pytest.raises(ScenarioError) as info:
        Scenario.from_yaml(p)
    msg = str(info.value)
    assert msg.startswith(f"{p}: "), msg
    assert expected in msg


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read file"):
        Scenario.from_yaml(tmp_path / "nope.yaml")


# --------------------------------------------------------------------------------------
# valid maps
# --------------------------------------------------------------------------------------

EXAMPLE = """\
# a hand-written map with all three kinds
name: example
size: [20, 20]
start: [0, 0]
goal: [19, 19]
goal_radius: 0.5
safety_radius: 0.0
obstacles:
  - circle: {center: [6, 5], radius: 1.0}
  - rect: {min: [9, 9], max: [11, 12]}
  - polygon: [[14, 3], [16, 3], [15, 5]]
"""


def test_example_file(tmp_path):
    s = Scenario.from_yaml(write(tmp_path, "example.yaml", EXAMPLE))
    assert s.name == "example"
    assert (s.width, s.height, s.n_obstacles) == (20.0, 20.0, 3)
    assert s.obstacles == (
        Circle((6, 5), 1.0),
        Rect((9, 9), (11, 12)),
        Polygon(((14, 3), (16, 3), (15, 5))),
    )
    assert s.obstacle_counts() == {"circle": 1, "rect": 1, "polygon": 1}
    assert isinstance(s.start[0], float) and isinstance(s.obstacles[0].radius, float)


def test_defaults_and_open_water():
    for obstacles in ({}, {"obstacles": None}, {"obstacles": []}):
        d = {"size": [10, 5], "start": [0, 0], "goal": [10, 5], **obstacles}
        s = Scenario.from_dict(d)
        assert s.obstacles == () and s.goal_radius == 0.5 and s.safety_radius == 0.0
        assert s.name is None


def test_points_on_the_edge_of_the_water_are_inside():
    s = Scenario.from_dict(base(start=[0, 0], goal=[20, 20]))
    assert s.start == (0.0, 0.0) and s.goal == (20.0, 20.0)
    Scenario.from_dict(base(start=[0, 7.5], goal=[20, 3]))


def test_yaml12_exponent_is_a_float(tmp_path):
    text = EXAMPLE.replace("radius: 1.0}", "radius: 1e0}").replace("goal_radius: 0.5", "goal_radius: 5e-1")
    s = Scenario.from_yaml(write(tmp_path, "exp.yaml", text))
    assert s.obstacles[0].radius == 1.0 and s.goal_radius == 0.5


def test_overlapping_touching_and_coastline_obstacles_are_valid():
    obstacles = [
        {"rect": {"min": [5, 5], "max": [7, 7]}},
        {"rect": {"min": [6, 6], "max": [8, 8]}},  # overlaps the first
        {"rect": {"min": [8, 6], "max": [9, 7]}},  # touches the second
        {"circle": {"center": [8, 8], "radius": 1.5}},  # overlaps both
        {"rect": {"min": [12, -3], "max": [13, 10]}},  # coastline past the bottom edge
        {"polygon": [[-2, 14], [4, 15], [-2, 17]]},  # past the left edge
        {"polygon": [[16, 3], [14, 3], [15, 5]]},  # clockwise winding
    ]
    s = Scenario.from_dict(base(obstacles=obstacles))
    assert s.n_obstacles == 7


# --------------------------------------------------------------------------------------
# dataclass behaviour and round trips
# --------------------------------------------------------------------------------------


def awkward() -> Scenario:
    return Scenario(
        size=(20.5, 13.25),
        start=(0.1 + 0.2, 0.0),
        goal=(19.999999999999996, 13.25),
        obstacles=(
            Circle((math.pi, math.e), 1e-3),
            Rect((5, 5), (6.000000000000001, 7)),
            Polygon(((10, 1), (12.123456789012345, 1), (11, 3.3333333333333335))),
        ),
        goal_radius=1e-7,
        safety_radius=0.05,
        name="awkward: floats",
    )


def test_yaml_round_trip_is_exact(tmp_path):
    s = awkward().validate()
    out = s.to_yaml(tmp_path / "a.yaml", header="first line\nsecond line")
    assert out == tmp_path / "a.yaml"
    text = out.read_text()
    assert text.startswith("# first line\n# second line\n")
    assert Scenario.from_yaml(out) == s
    unnamed = dataclasses.replace(s, name=None)
    assert "name" not in unnamed.to_dict()
    assert Scenario.from_yaml(unnamed.to_yaml(tmp_path / "b.yaml")) == unnamed


def test_dict_round_trip_and_normalisation():
    s = awkward()
    d = s.to_dict()
    assert Scenario.from_dict(copy.deepcopy(d)) == s
    assert d["obstacles"][0] == {"circle": {"center": [math.pi, math.e], "radius": 1e-3}}
    # lists and ints normalise to tuples of floats: equal and same hash
    a = Scenario(size=[20, 20], start=[0, 0], goal=[19, 19], obstacles=[Rect([1, 1], [2, 2])])
    b = Scenario(size=(20.0, 20.0), start=(0.0, 0.0), goal=(19.0, 19.0), obstacles=(Rect((1.0, 1.0), (2.0, 2.0)),))
    assert a == b and hash(a) == hash(b)
    assert isinstance(a.obstacles, tuple) and isinstance(a.size[0], float)


def test_frozen_and_hashable():
    s = awkward()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.start = (1, 1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.obstacles[0].radius = 2.0
    assert len({s, awkward()}) == 1
    with pytest.raises(TypeError, match="obstacles\\[0\\]"):
        Scenario((5, 5), (0, 0), (4, 4), obstacles=({"circle": CIRCLE},))


def test_reversed():
    s = awkward()
    r = s.reversed()
    assert (r.start, r.goal) == (s.goal, s.start)
    assert r.obstacles == s.obstacles and r.size == s.size and r.safety_radius == s.safety_radius
    assert r.reversed() == s


def test_validate_on_constructed_scenario():
    bad = Scenario((10, 10), (1, 1), (9, 9), obstacles=(Circle((1, 1), 0.5),))
    with pytest.raises(ScenarioError, match="start: \\(1, 1\\) lies inside .*obstacles\\[0\\]"):
        bad.validate(source="code")
    ok = Scenario((10, 10), (1, 1), (9, 9), obstacles=(Circle((5, 5), 1),))
    assert ok.validate() is ok


# --------------------------------------------------------------------------------------
# obstacle geometry
# --------------------------------------------------------------------------------------


def test_circle_polygon_is_circumscribed():
    c = Circle((3, 4), 2.0)
    for n in (8, 32):
        poly = c.to_shapely(circle_segments=n)
        assert len(poly.exterior.coords) == n + 1
        d = [math.dist(v, c.center) for v in poly.exterior.coords]
        assert max(d) == pytest.approx(2.0 / math.cos(math.pi / n))
        # contains the true circle: every edge midpoint (closest point) is at distance >= r
        assert poly.exterior.distance(Point(c.center)) >= 2.0 - 1e-12
    inflated = c.to_shapely(inflate=0.5)
    assert inflated.exterior.distance(Point(c.center)) >= 2.5 - 1e-12


def test_inflation_is_conservative():
    for o in (Rect((0, 0), (2, 1)), Polygon(((0, 0), (4, 0), (0.3, 0.5)))):
        mitred = o.to_shapely(inflate=0.3)
        round_ = o.to_shapely().buffer(0.3, quad_segs=64)
        assert mitred.buffer(1e-9).contains(round_)
    assert Rect((0, 0), (2, 1)).to_shapely(inflate=0.5).equals(shapely.box(-0.5, -0.5, 2.5, 1.5))


# --------------------------------------------------------------------------------------
# presets
# --------------------------------------------------------------------------------------


def preset(name: str) -> Scenario:
    return Scenario.from_yaml(PRESETS / f"{name}.yaml")


def test_presets_present():
    assert {p.stem for p in PRESETS.glob("*.yaml")} >= set(PRESET_NAMES)


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_preset_loads(name):
    s = preset(name)
    assert s.name == name
    assert (PRESETS / f"{name}.yaml").read_text().startswith("# ")


def _unit_cells(s: Scenario):
    return [o for o in s.obstacles if isinstance(o, Rect) and
            (o.max[0] - o.min[0], o.max[1] - o.min[1]) == (1.0, 1.0)]


def test_paper_presets():
    paper = preset("paper_20x20")
    assert (paper.size, paper.start, paper.goal) == ((20, 20), (0, 0), (19, 19))
    assert all(isinstance(o, Rect) for o in paper.obstacles)
    assert 25 <= len(_unit_cells(paper)) <= 30
    for p in (paper.start, paper.goal):
        assert min(o.to_shapely().distance(Point(p)) for o in paper.obstacles) >= 1.5
    length, _ = shortest_path(paper)
    assert 19 * math.sqrt(2) + 0.3 < length < 29

    dense = preset("paper_20x20_dense")
    assert dense.obstacles[: paper.n_obstacles] == paper.obstacles
    assert len(_unit_cells(dense)) == len(_unit_cells(paper)) + 20
    assert dense.n_obstacles == paper.n_obstacles + 20

    tri = preset("paper_triangles")
    assert (tri.start, tri.goal) == ((5, 15), (19, 2.5))
    assert tri.obstacles[: paper.n_obstacles] == paper.obstacles
    extra = tri.obstacles[paper.n_obstacles:]
    assert len(extra) >= 3 and all(isinstance(o, Polygon) and len(o.vertices) == 3 for o in extra)


def test_other_presets():
    big = preset("map_25x25_80")
    assert (big.size, big.start, big.goal, big.n_obstacles) == ((25, 25), (0, 0), (24, 24), 80)
    assert set(big.obstacle_counts()) == {"rect", "circle"}
    small = preset("map_15x15_50")
    assert (small.size, small.start, small.goal, small.n_obstacles) == ((15, 15), (0, 0), (14, 14), 50)
    open_ = preset("open_20x20")
    assert (open_.size, open_.start, open_.goal, open_.n_obstacles) == ((20, 20), (0, 0), (19, 19), 0)


# --------------------------------------------------------------------------------------
# CLI and rendering
# --------------------------------------------------------------------------------------


def test_cli_check_valid(capsys):
    files = [str(PRESETS / f"{n}.yaml") for n in ("paper_20x20", "open_20x20", "paper_triangles")]
    assert main(["check", *files]) == 0
    out, err = capsys.readouterr()
    lines = out.strip().splitlines()
    assert len(lines) == 3 and err == ""
    assert lines[0].startswith(f"{files[0]}: paper_20x20, 20 x 20 m, 30 obstacles (30 rect), shortest path ")
    assert "0 obstacles, shortest path 26.870 m = 1.0000 x straight line 26.870 m" in lines[1]
    assert "polygon" in lines[2] and "rect" in lines[2]


def test_cli_check_reports_every_invalid_file(tmp_path, capsys):
    good = str(PRESETS / "open_20x20.yaml")
    bad1 = write(tmp_path, "bad1.yaml", EXAMPLE.replace("radius: 1.0", "radius: -1.0"))
    bad2 = write(tmp_path, "bad2.yaml", EXAMPLE + "  - rect: {min: [-1, 14], max: [21, 15]}\n")
    assert main(["check", str(bad1), good, str(bad2), str(tmp_path / "missing.yaml")]) == 1
    out, err = capsys.readouterr()
    assert out.strip().splitlines()[0].startswith(f"{good}: open_20x20")
    errs = err.strip().splitlines()
    assert len(errs) == 3
    assert errs[0] == f"{bad1}: obstacles[0].circle.radius: must be > 0, got -1"
    assert errs[1].startswith(f"{bad2}: no collision-free path")
    assert errs[2].startswith(f"{tmp_path / 'missing.yaml'}: cannot read file")


def test_cli_render_writes_png(tmp_path, capsys):
    text = EXAMPLE.replace("safety_radius: 0.0", "safety_radius: 0.3") + (
        "  - rect: {min: [-1, 16], max: [3, 17]}\n"  # a coastline, clipped in the figure
    )
    src = write(tmp_path, "safe.yaml", text)
    out = tmp_path / "safe.png"
    assert main(["render", str(src), "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "wrote" in capsys.readouterr().out
    bad = write(tmp_path, "bad.yaml", "size: [1, 1]\n")
    assert main(["render", str(bad), "-o", str(tmp_path / "bad.png")]) == 1
    assert "missing required key 'start'" in capsys.readouterr().err
    assert not (tmp_path / "bad.png").exists()


def test_draw_scenario_on_own_axes():
    from matplotlib.figure import Figure

    from usv_torchrl.scenario.render import draw_scenario

    fig = Figure()
    ax = fig.add_subplot()
    s = preset("paper_20x20")
    length, path = draw_scenario(ax, s)
    assert length == pytest.approx(shortest_path(s)[0])
    assert path[0].tolist() == [0, 0]
    assert draw_scenario(fig.add_subplot(), s, show_reference=False) is None
