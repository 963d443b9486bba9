"""Currents: the scenario schema (errors name the file and the field), the Rankine vortex field
at known points, and the current's push on the boat in ``USVEnv`` (and its flow sensor)."""

from __future__ import annotations

import dataclasses
import math

import pytest
import torch

from usv_torchrl.controllers.observation import flow_sensor
from usv_torchrl.envs import CURRENT_FIELDS, USVEnv, USVEnvConfig
from usv_torchrl.envs.currents import CurrentTensors
from usv_torchrl.envs.kinematics import integrate
from usv_torchrl.errors import ConfigError
from usv_torchrl.scenario import Current, Rect, Scenario, Vessel, Vortex

from conftest import scenario_error

SOURCE = "maps/flow.yaml"


def with_current(current, **over) -> dict:
    d = {"size": [20, 20], "start": [0, 0], "goal": [19, 19], "current": current}
    d.update(over)
    return d


def error_of(d) -> str:
    return scenario_error(d, SOURCE)


# --------------------------------------------------------------------------------------
# schema
# --------------------------------------------------------------------------------------

def test_current_loads_and_round_trips(tmp_path):
    vortex = {"center": [10, 10], "strength": -3.0, "radius": 2}
    s = Scenario.from_dict(with_current({"uniform": [0.1, -0.2], "vortices": [vortex]}))
    assert s.current == Current(uniform=(0.1, -0.2), vortices=(Vortex((10, 10), -3, 2),))
    assert Scenario.from_yaml(s.to_yaml(tmp_path / "c.yaml")) == s
    for current in ({"uniform": [0, 0]}, {"vortices": [vortex]}):
        s = Scenario.from_dict(with_current(current))
        assert Scenario.from_yaml(s.to_yaml(tmp_path / "c.yaml")) == s
    assert Scenario.from_dict(with_current({"vortices": [vortex]})).current.uniform == (0.0, 0.0)
    assert Scenario.from_dict(with_current(None)).current is None
    assert math.isclose(Vortex((0, 0), 2 * math.pi, 2).peak_speed, 0.5)


CURRENT_ERRORS = {
    "not a mapping": ([0.1, 0], "current: must be a mapping"),
    "empty": ({}, "current: must give uniform and/or vortices"),
    "unknown key": ({"uniform": [0, 0], "vortex": []}, "current.vortex: unknown key 'vortex'"),
    "bad uniform": ({"uniform": [0.1]}, "current.uniform: must have exactly 2 numbers"),
    "inf uniform": ({"uniform": [0.1, float("inf")]}, "current.uniform[1]: must be finite"),
    "vortices not a list": ({"vortices": {"center": [1, 1]}}, "current.vortices: must be a list"),
    "vortex not a mapping": ({"vortices": [3]}, "current.vortices[0]: must be a mapping"),
    "centre spelling": ({"vortices": [{"centre": [1, 1], "strength": 1, "radius": 1}]},
                        "current.vortices[0].centre: unknown key 'centre' (allowed: center, strength, radius); "
                        "did you mean 'center'?"),
    "missing strength": ({"vortices": [{"center": [1, 1], "radius": 1}]},
                         "current.vortices[0]: missing required key 'strength'"),
    "zero radius": ({"vortices": [{"center": [1, 1], "strength": 1, "radius": 1},
                                  {"center": [1, 1], "strength": 1, "radius": 0}]},
                    "current.vortices[1].radius: must be > 0, got 0"),
    "bool strength": ({"vortices": [{"center": [1, 1], "strength": True, "radius": 1}]},
                      "current.vortices[0].strength: must be a number"),
    "centre beyond precision": ({"vortices": [{"center": [1, -9000], "strength": 1, "radius": 1}]},
                                "current.vortices[0].center: reaches y = -9000 m, beyond the simulator's precision"),
}


@pytest.mark.parametrize("case", CURRENT_ERRORS, ids=list(CURRENT_ERRORS))
def test_current_errors_name_the_file_and_the_field(case):
    current, expected = CURRENT_ERRORS[case]
    msg = error_of(with_current(current))
    assert expected in msg, msg


# --------------------------------------------------------------------------------------
# the field
# --------------------------------------------------------------------------------------

def field(*vortices, uniform=(0.0, 0.0)) -> CurrentTensors:
    s = Scenario(size=(20, 20), start=(0, 0), goal=(19, 19), current=Current(uniform, vortices)).validate()
    return CurrentTensors.from_scenarios([s])


def at(f: CurrentTensors, *points) -> torch.Tensor:
    p = torch.tensor(points, dtype=torch.float32)
    return f.velocity(p, torch.zeros(len(points), dtype=torch.long))


def test_rankine_vortex_at_known_points():
    # circulation 2 pi, core radius 1: tangential speed 1 / r outside, r inside, peak 1 at the core's edge
    f = field(Vortex((0, 0), 2 * math.pi, 1.0))
    got = at(f, (2, 0), (0, 4), (0.5, 0), (0, -1), (0, 0), (-3, 4))
    want = torch.tensor([
        [0, 0.5],  # outside: 1 / 2, counter-clockwise (+y at +x)
        [-0.25, 0],  # outside: 1 / 4, -x at +y
        [0, 0.5],  # inside: solid body, speed r = 0.5
        [1, 0],  # the core's edge: peak speed 1
        [0, 0],  # the centre is still
        [-4 / 25, -3 / 25],  # r = 5: speed 1 / 5 along (-4, -3) / 5
    ])
    assert torch.allclose(got, want, atol=1e-6)
    # the speed is continuous at the core's edge
    inside, outside = at(f, (1 - 1e-4, 0), (1 + 1e-4, 0))
    assert torch.allclose(inside, outside, atol=1e-3)


def test_negative_strength_turns_clockwise_and_fields_add_up():
    f = field(Vortex((0, 0), -2 * math.pi, 1.0), Vortex((10, 0), 4 * math.pi, 2.0), uniform=(0.1, -0.2))
    (v,) = at(f, (5, 0))
    # clockwise vortex: -1/5 (+y at +x, reversed); the other at r = 5 from (10, 0), on its -x side: 2/5 along -y
    assert torch.allclose(v, torch.tensor([0.1, -0.2 - 0.2 - 0.4]), atol=1e-6)
    assert math.isclose(f.vortex_strength.shape[1], 2)


def test_maps_without_a_current_have_none_or_zero():
    still = Scenario(size=(20, 20), start=(0, 0), goal=(19, 19))
    assert CurrentTensors.from_scenarios([still]) is None
    drift = Scenario(size=(20, 20), start=(0, 0), goal=(19, 19), current=Current((0.3, 0.0)))
    f = CurrentTensors.from_scenarios([still, drift])
    p = torch.tensor([[5.0, 5.0], [5.0, 5.0]])
    assert torch.equal(f.velocity(p, torch.tensor([0, 1])), torch.tensor([[0.0, 0.0], [0.3, 0.0]]))


# --------------------------------------------------------------------------------------
# the boat in a current
# --------------------------------------------------------------------------------------

def drift_map(uniform=(0.3, 0.0), **over) -> Scenario:
    d = dict(size=(20, 20), start=(2, 10), goal=(19, 19), current=Current(uniform))
    d.update(over)
    return Scenario(**d).validate()


def test_kinematics_add_the_current_to_the_displacement():
    limits = USVEnvConfig().kinematics
    action = torch.tensor([[0.5, 1.0], [-1.0, 0.2]])
    state = (torch.tensor([[1.0, 2.0], [3.0, 4.0]]), torch.tensor([0.3, -2.0]), torch.tensor([0.5, 0.1]),
             torch.tensor([0.0, 0.1]))
    still = integrate(limits, action, *state)
    c = torch.tensor([[0.2, -0.1], [0.0, 0.4]])
    carried = integrate(limits, action, *state, current=c)
    assert torch.allclose(carried[0], still[0] + c * limits.dt)
    for a, b in zip(still[1:], carried[1:]):  # heading, speeds, turn and distance through the water: unchanged
        assert torch.equal(a, b)


def test_a_stopped_boat_drifts_with_the_current_and_reports_the_ground_distance():
    env = USVEnv(drift_map(), batch_size=[1], min_speed=0.0, initial_heading=90.0)
    td = env.reset()
    for step in range(1, 4):
        td = env.step(td.set("action", torch.tensor([[0.0, -1.0]])))["next"]
        assert torch.allclose(td["position"], torch.tensor([[2 + 0.3 * step, 10.0]]), atol=1e-6)
        assert math.isclose(td["forward_distance"].item(), 0.3, rel_tol=1e-5)
    # under way north at 0.8 m/s in a 0.3 m/s east drift: over ground sqrt(0.8^2 + 0.3^2)
    env.reset()
    td = env.step(td.set("action", torch.tensor([[0.0, 1.0]])))["next"]
    assert torch.allclose(td["position"], torch.tensor([[2.3, 10.8]]), atol=1e-6)
    assert math.isclose(td["forward_distance"].item(), math.hypot(0.8, 0.3), rel_tol=1e-5)


def test_a_current_can_push_the_boat_onto_an_obstacle():
    s = drift_map(uniform=(0.6, 0.0), obstacles=(Rect((3.0, 9.0), (4.0, 11.0)),))
    env = USVEnv(s, batch_size=[1], min_speed=0.0, initial_heading=90.0)
    td = env.reset()
    for _ in range(3):
        td = env.step(td.set("action", torch.tensor([[0.0, -1.0]])))["next"]
        if td["done"].item():
            break
    assert td["collision"].item() and td["step_count"].item() == 2  # 2.6, then 3.2: inside the rect


def test_flow_sensor_reads_the_current_in_the_boat_frame():
    s = drift_map(uniform=(0.3, 0.0))
    plain = USVEnv(s, batch_size=[1], initial_heading=90.0)
    env = USVEnv(s, batch_size=[1], initial_heading=90.0, observe_current=True, max_speed=2.0)
    assert env.observation_dim == plain.observation_dim + len(CURRENT_FIELDS)
    obs = env.reset()["observation"][0]
    # facing +y, an eastward current comes from starboard: body (0, -0.3), over max_speed 2
    assert torch.allclose(obs[-2:], torch.tensor([0.0, -0.15]), atol=1e-7)
    # still water reads zero
    still = USVEnv(Scenario(size=(20, 20), start=(2, 10), goal=(19, 19)), batch_size=[1], observe_current=True)
    assert torch.equal(still.reset()["observation"][0, -2:], torch.zeros(2))
    # the controllers' reader gives it back in m/s, beside a vessel slot layout as well
    assert torch.allclose(flow_sensor(obs, 2.0), torch.tensor([0.0, -0.3]), atol=1e-7)
    with_vessel = USVEnv(dataclasses.replace(s, vessels=(Vessel((15.0, 15.0), 180.0, 0.5, 0.4),)), batch_size=[1],
                         initial_heading=90.0, observe_current=True, max_speed=2.0, k_vessels=2)
    assert torch.allclose(flow_sensor(with_vessel.reset()["observation"], 2.0)[0], torch.tensor([0.0, -0.3]),
                          atol=1e-7)


def test_a_restored_state_steps_in_the_current_at_its_own_position():
    # The step reuses the current its last observation computed at the boat; set_sim_state moves the
    # boats without an observation, so the next step must read the current at the restored position.
    s = Scenario(size=(20, 20), start=(6, 10), goal=(19, 19),
                 current=Current(vortices=(Vortex((10, 10), 3.0, 3.0),)))
    env = USVEnv(s, batch_size=[2], observe_current=True, min_speed=0.0)
    td = env.reset()
    go = torch.tensor([[0.0, 1.0], [0.5, 1.0]])
    for _ in range(3):
        td = env.step(td.set("action", go))["next"]
    state, before = env.get_sim_state(), td.clone()
    a = env.step(before.clone().set("action", go))["next"]
    for _ in range(5):
        td = env.step(td.set("action", go))["next"]
    env.set_sim_state(state)
    b = env.step(before.clone().set("action", go))["next"]
    assert not torch.equal(a["position"], td["position"])  # the boats had moved on
    assert torch.equal(a["position"], b["position"]) and torch.equal(a["observation"], b["observation"])


def test_observe_current_option_is_validated():
    with pytest.raises(ConfigError, match="observe_current"):
        USVEnv(drift_map(), batch_size=[1], observe_current="yes")


def test_the_schemas_scalar_field_matches_the_batched_one():
    current = Current((0.1, -0.05), (Vortex((4, 4), 3.0, 1.5), Vortex((12, 7), -2.0, 0.5)))
    f = field(*current.vortices, uniform=current.uniform)
    points = torch.rand(50, 2, generator=torch.Generator().manual_seed(0)) * 20
    want = torch.tensor([current.velocity_at(p) for p in points.tolist()])
    assert torch.allclose(f.velocity(points, torch.zeros(50, dtype=torch.long)), want, atol=1e-6)


def test_render_draws_the_current(tmp_path):
    from matplotlib.figure import Figure

    from usv_torchrl.scenario.render import draw_scenario

    ax = Figure().add_subplot()
    draw_scenario(ax, drift_map(uniform=(0.3, 0.0)), show_reference=False)
    (arrows,) = ax.collections
    assert arrows.get_label() == "current (<= 0.3 m/s)" and len(arrows.get_offsets()) == 15 * 15
