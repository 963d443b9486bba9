"""Exact numbers at the edges of the map: the scenario schema's coordinate bound (``MAX_COORDINATE``).

The simulator holds positions and obstacles in float32 in the map's own coordinates, so a map may
only be as large as float32 resolves to 1 mm. These tests pin the bound to float32's spacing, show
a boat at the bound steps to better than 1 mm of the exact (float64) kinematics while one at 5e6 m
moves in 0.5 m quanta, and check the exact messages just past the bound, in files and in the
generator.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from usv_torchrl.envs import USVEnv
from usv_torchrl.envs.geometry import ObstacleTensors
from usv_torchrl.envs.kinematics import integrate
from usv_torchrl.scenario import Circle, Polygon, Rect, Scenario, ScenarioError, random_scenario
from usv_torchrl.scenario.schema import MAX_COORDINATE
from usv_torchrl.training.map_pool import generator_config

MAX = MAX_COORDINATE
ABOVE = float(np.nextafter(MAX, math.inf))  # the next float64 past the bound: 8192.000000000002
FULL_THROTTLE = (0.0, 1.0)  # no steering, full propulsion: straight runs of 0.8 m, then 1 m per step


def test_the_bound_is_where_float32_spacing_reaches_a_millimetre():
    # 8192 = 2**13. float32 spacing is 2**(e - 23) on [2**e, 2**(e + 1)): 2**-10 m = 0.9765625 mm
    # up to 2**14 = 2 * MAX (the margin for a boat past the edge and differences of coordinates),
    # 2**-9 m = 1.95 mm from there on.
    assert MAX == 2.0**13 == 8192.0
    assert np.spacing(np.float32(MAX)) == 2.0**-10 == 0.0009765625
    below_margin = np.nextafter(np.float32(2 * MAX), np.float32(0))  # the largest float32 below 2**14
    assert np.spacing(below_margin) == 2.0**-10 <= 1e-3
    assert np.spacing(np.float32(2 * MAX)) == 2.0**-9 > 1e-3
    assert np.spacing(np.float32(5e6)) == 0.5  # the 0.5 m quanta
    assert ABOVE == 8192.000000000002 and ABOVE > MAX


# ------------------------------------------------------------------ the simulator at the bound


def _step(env: USVEnv, action) -> TensorDict:
    a = torch.tensor([action], dtype=torch.float32).expand(env.batch_size[0], 2).clone()
    return env.step(TensorDict({"action": a}, batch_size=env.batch_size))["next"]


def _straight_run(scenarios: list[Scenario], steps: int):
    """Every boat at full throttle, straight at its goal: the env's float32 positions after each
    step, and the exact (float64) kinematics of each step from the env's own float32 state."""
    env = USVEnv(scenarios, batch_size=[len(scenarios)])
    td = env.reset()
    got, exact = [td["position"].double()], []
    for _ in range(steps):
        before = {k: td[k].double().squeeze(-1) for k in ("position", "heading", "speed", "angular_velocity")}
        action = torch.tensor([FULL_THROTTLE], dtype=torch.float64).expand(len(scenarios), 2)
        exact.append(integrate(env.limits, action, before["position"], before["heading"], before["speed"],
                               before["angular_velocity"])[0])
        td = _step(env, FULL_THROTTLE)
        assert not td["done"].any()  # open water, goals farther than the run
        got.append(td["position"].double())
    return torch.stack(got), torch.stack(exact)


def test_a_step_at_the_bound_is_exact_to_a_millimetre():
    # Five boats near the far corner (8192, 8192) of the largest map, heading 0, 30, 45, 90 and
    # 206.6 deg (towards the origin): 15 straight steps each (0.8 m, then 1 m).
    s = 8172.0
    y30 = s + 20.0 * math.tan(math.radians(30))
    goals = [(MAX, s), (MAX, y30), (MAX, MAX), (s, MAX), (s - 20.0, s - 10.0)]
    maps = [Scenario(size=(MAX, MAX), start=(s, s), goal=g).validate() for g in goals]
    got, exact = _straight_run(maps, steps=15)
    moved = (got[1:] - got[:-1]).norm(dim=-1)
    assert torch.allclose(moved[0], torch.full((5,), 0.8, dtype=torch.float64), atol=1e-3)
    assert torch.allclose(moved[1:], torch.ones_like(moved[1:]), atol=1e-3)
    err = (got[1:] - exact).abs()  # per axis, per step
    # Each axis is one float32 rounding of p + d: at most half the spacing, 2**-11 m = 0.49 mm (plus
    # 1e-6 m for the float32 displacement itself), so a step is right to 0.69 mm < 1 mm.
    assert err.max() <= 2.0**-11 + 1e-6
    assert (got[1:] - exact).norm(dim=-1).max() < 1e-3
    assert err.max() > 1e-5  # float32 does round here (the comparison is not float64 against itself)


@pytest.mark.parametrize("offset, quantum", [(5e6, 0.5), (1e9, 0.0)])
def test_beyond_the_bound_a_boat_moves_in_quanta(offset, quantum):
    # What the bound prevents (these maps are built without validation): at 5e6 m the 45 deg steps
    # of 0.566 m and 0.707 m per axis both round to 0.5 m; at 1e9 m (spacing 64 m) the boat stays put.
    far = Scenario(size=(2 * offset, 2 * offset), start=(offset, offset),
                   goal=(offset + 100.0, offset + 100.0))
    with pytest.raises(ScenarioError, match=r"size\[0\]: .* m is beyond the simulator's precision"):
        far.validate()
    got, exact = _straight_run([far], steps=4)
    steps = got[1:, 0] - got[:-1, 0]  # [step, axis]
    assert torch.equal(steps, torch.full_like(steps, quantum))
    assert (got[2:, 0] - exact[1:, 0]).abs().max() > 0.2  # 0.707 - 0.5 m (and all of it at 1e9 m)


def test_clearances_near_obstacles_at_the_bound_are_exact_to_a_millimetre():
    # Obstacles reaching the bound on every side; points 0-2 m off their surfaces. float32 against
    # the same geometry in float64.
    obstacles = (
        Circle(center=(-MAX + 192.0, 4000.0), radius=192.0),  # reaches x = -8192
        Rect(min=(8000.0, -MAX), max=(MAX, 100.0)),
        Polygon(vertices=((100.0, MAX), (-MAX, 8100.0), (3000.5, 7000.25))),
    )
    scenario = Scenario(size=(MAX, MAX), start=(10.0, 10.0), goal=(20.0, 20.0), obstacles=obstacles)
    scenario.validate()
    rng = np.random.default_rng(0)
    anchors = np.array([(-MAX + 384.0, 4000.0), (8000.0, 50.0), (MAX - 1.0, 100.0), (100.0, MAX),
                        (3000.5, 7000.25)])
    pts = anchors[rng.integers(len(anchors), size=400)] + rng.uniform(-2.0, 2.0, size=(400, 2))
    p32 = torch.tensor(pts, dtype=torch.float32)
    sd32 = ObstacleTensors.from_scenarios([scenario]).signed_distance(p32).double()
    sd64 = ObstacleTensors.from_scenarios([scenario], dtype=torch.float64).signed_distance(p32.double())
    near = sd64.abs() < 3.0  # the clearances that decide hits and penalties (far ones: relative 1e-7)
    assert near.any(-1).all() and near.sum() >= 400
    err = (sd32 - sd64).abs()[near]
    assert err.max() < 1e-3


# ------------------------------------------------------------------ the schema's bound


def _error(d: dict, source: str = "maps/big.yaml") -> str:
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(d, source=source)
    return str(info.value)


def test_the_largest_map_is_accepted_and_the_next_float_is_not():
    s = Scenario.from_dict({"size": [MAX, MAX], "start": [0, 0], "goal": [MAX, MAX]}, source="maps/big.yaml")
    assert s.size == (8192.0, 8192.0) and s.goal == (8192.0, 8192.0)
    assert _error({"size": [ABOVE, 20], "start": [0, 0], "goal": [19, 19]}) == (
        "maps/big.yaml: size[0]: 8192.000000000002 m is beyond the simulator's precision (max 8192 m)"
    )
    assert _error({"size": [20, ABOVE], "start": [0, 0], "goal": [19, 19]}) == (
        "maps/big.yaml: size[1]: 8192.000000000002 m is beyond the simulator's precision (max 8192 m)"
    )


def test_a_file_with_a_huge_map_names_the_file_and_the_field(tmp_path):
    path = tmp_path / "huge.yaml"
    path.write_text("size: [1e9, 1e9]\nstart: [0, 0]\ngoal: [10, 10]\n")
    with pytest.raises(ScenarioError) as info:
        Scenario.from_yaml(path)
    assert str(info.value) == f"{path}: size[0]: 1e+09 m is beyond the simulator's precision (max 8192 m)"
    assert (info.value.source, info.value.field) == (str(path), "size[0]")


def test_a_map_built_in_code_is_bounded_by_validate():
    with pytest.raises(ScenarioError) as info:
        Scenario(size=(20.0, 1e9), start=(0.0, 0.0), goal=(19.0, 19.0)).validate()
    assert str(info.value) == "<scenario>: size[1]: 1e+09 m is beyond the simulator's precision (max 8192 m)"


BIG = {"size": [20, 20], "start": [0, 0], "goal": [19, 19]}


@pytest.mark.parametrize("obstacle, message", [
    ({"circle": {"center": [100, MAX - 0.5], "radius": 0.5}}, None),  # reaches y = 8192 exactly
    ({"circle": {"center": [100, MAX - 0.5], "radius": 1.5}},
     "obstacles[0].circle: reaches y = 8193 m, beyond the simulator's precision (max |y| 8192 m)"),
    ({"rect": {"min": [-MAX, 30], "max": [ABOVE, 31]}},
     "obstacles[0].rect: reaches x = 8192.000000000002 m, beyond the simulator's precision (max |x| 8192 m)"),
    ({"polygon": [[30, 30], [31, 30], [30, -ABOVE]]},
     "obstacles[0].polygon: reaches y = -8192.000000000002 m, beyond the simulator's precision "
     "(max |y| 8192 m)"),
    ({"polygon": [[30, 30], [31, 30], [30, -MAX]]}, None),
])
def test_obstacles_are_bounded_too(obstacle, message):
    # Obstacles may reach past the edge of the water (a coastline), so the size does not bound them.
    d = dict(BIG, obstacles=[obstacle])
    if message is None:
        assert Scenario.from_dict(d).n_obstacles == 1
    else:
        assert _error(d) == f"maps/big.yaml: {message}"


# ------------------------------------------------------------------ the generator and the random preset


def test_the_generator_refuses_sizes_whose_obstacles_could_pass_the_bound():
    # Obstacles are centred in the water and reach up to radius_range[1] = 1.5 m past its edge,
    # plus 1 mm of rounding: 8190.499 + 1.5 + 0.001 = 8192 is the largest size allowed.
    with pytest.raises(ValueError) as info:
        random_scenario(0, size=(8190.5, 20.0))
    assert str(info.value) == (
        "size (8190.5, 20.0) with radius_range up to 1.5 m puts obstacles up to 8192.001 m from the origin, "
        "beyond the simulator's precision (max 8192 m)"
    )
    s = random_scenario(0, size=(20.0, 8190.499), n_obstacles=3)
    assert s.size == (20.0, 8190.499) and s.n_obstacles == 3


def test_the_random_preset_refuses_a_huge_map():
    with pytest.raises(ScenarioError) as info:
        generator_config({"generator": {"n_maps": 1, "size": [1e9, 1e9]}})
    assert info.value.source == "conf/scenario/random.yaml" and info.value.field == "generator"
    assert str(info.value).endswith(
        "size (1000000000.0, 1000000000.0) with radius_range up to 1.5 m puts obstacles up to "
        "1000000001.501 m from the origin, beyond the simulator's precision (max 8192 m)")
