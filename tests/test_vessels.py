"""Vessels: the scenario schema (errors name the file and the field), their batched motion in
``USVEnv`` (constant course, routes), the swept relative-frame collision, CPA / TCPA and the
vessel observation."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

import usv_torchrl.train as train_mod
from usv_torchrl.envs import VESSEL_FIELDS, USVEnv
from usv_torchrl.envs.vessels import VesselTensors, advance, closest_approach, swept_vessel_hits
from usv_torchrl.errors import ConfigError
from usv_torchrl.scenario import Scenario, ScenarioError, Vessel
from usv_torchrl.training.checkpoint import load_checkpoint
from usv_torchrl.training.factories import load_config

from conftest import TINY_RUN, scenario_error

SOURCE = "maps/traffic.yaml"
CONSTANT = {"start": [10, 18], "heading_deg": -90, "speed": 0.5, "radius": 0.6, "behaviour": "constant"}
ROUTE = {"start": [18, 2], "speed": 0.4, "radius": 0.6, "behaviour": "route", "waypoints": [[10, 6], [2, 8]]}


def with_vessels(*vessels, **over) -> dict:
    d = {"size": [20, 20], "start": [0, 0], "goal": [19, 19], "vessels": list(vessels)}
    d.update(over)
    return d


def error_of(d) -> str:
    return scenario_error(d, SOURCE)


# --------------------------------------------------------------------------------------
# schema
# --------------------------------------------------------------------------------------

def test_vessels_load_and_round_trip(tmp_path):
    s = Scenario.from_dict(with_vessels(CONSTANT, ROUTE), source=SOURCE)
    assert s.vessels == (
        Vessel(start=(10, 18), heading_deg=-90, speed=0.5, radius=0.6, behaviour="constant"),
        Vessel(start=(18, 2), heading_deg=None, speed=0.4, radius=0.6, behaviour="route",
               waypoints=((10, 6), (2, 8))),
    )
    assert Scenario.from_yaml(s.to_yaml(tmp_path / "t.yaml")) == s
    assert Scenario.from_dict(s.to_dict()) == s
    assert s.reversed().vessels == s.vessels
    hash(s)


def test_maps_without_vessels_write_the_same_file():
    s = Scenario.from_dict(with_vessels())
    assert s.vessels == () and s.current is None
    assert "vessels" not in s.to_dict() and "current" not in s.to_dict()
    assert Scenario.from_dict({**with_vessels(), "vessels": None}).vessels == ()


def _v(base, **over):
    d = {**base, **over}
    return {k: v for k, v in d.items() if v is not ...}


VESSEL_ERRORS = {
    "not a list": ({"vessels": {"a": 1}}, "vessels: must be a list"),
    "not a mapping": ({"vessels": [[1, 2]]}, "vessels[0]: must be a mapping"),
    "unknown key": ({"vessels": [_v(CONSTANT, heading=3)]}, "vessels[0].heading: unknown key 'heading'"),
    "missing radius": ({"vessels": [_v(CONSTANT, radius=...)]}, "vessels[0]: missing required key 'radius'"),
    "missing behaviour": ({"vessels": [_v(CONSTANT, behaviour=...)]}, "vessels[0]: missing required key 'behaviour'"),
    "bad behaviour": ({"vessels": [_v(CONSTANT, behaviour="constnat")]},
                      "vessels[0].behaviour: unknown behaviour 'constnat'"),
    "negative speed": ({"vessels": [ROUTE, _v(CONSTANT, speed=-1)]}, "vessels[1].speed: must be >= 0, got -1"),
    "zero radius": ({"vessels": [_v(CONSTANT, radius=0)]}, "vessels[0].radius: must be > 0, got 0"),
    "nan heading": ({"vessels": [_v(CONSTANT, heading_deg=float("nan"))]}, "vessels[0].heading_deg: must be finite"),
    "string heading": ({"vessels": [_v(CONSTANT, heading_deg="90")]}, "vessels[0].heading_deg: must be a number"),
    "bad start": ({"vessels": [_v(CONSTANT, start=[1, 2, 3])]}, "vessels[0].start: must have exactly 2 numbers"),
    "constant without heading": ({"vessels": [_v(CONSTANT, heading_deg=...)]},
                                 "vessels[0]: missing required key 'heading_deg'"),
    "constant with waypoints": ({"vessels": [_v(CONSTANT, waypoints=[[1, 1]])]},
                                "vessels[0].waypoints: only a vessel with behaviour: route has waypoints"),
    "route with heading": ({"vessels": [_v(ROUTE, heading_deg=0)]},
                           "vessels[0].heading_deg: a route vessel heads for its next waypoint"),
    "route without waypoints": ({"vessels": [_v(ROUTE, waypoints=...)]},
                                "vessels[0]: missing required key 'waypoints'"),
    "route with no waypoint": ({"vessels": [_v(ROUTE, waypoints=[])]},
                               "vessels[0].waypoints: must be a non-empty list"),
    "bad waypoint": ({"vessels": [_v(ROUTE, waypoints=[[1, 1], [2, True]])]},
                     "vessels[0].waypoints[1][1]: must be a number"),
    "waypoint repeats start": ({"vessels": [_v(ROUTE, waypoints=[[18, 2]])]},
                               "vessels[0].waypoints[0]: (18, 2) repeats the start"),
    "waypoint repeats waypoint": ({"vessels": [_v(ROUTE, waypoints=[[1, 1], [1, 1]])]},
                                  "vessels[0].waypoints[1]: (1, 1) repeats waypoints[0]"),
    "give_way without heading": ({"vessels": [_v(CONSTANT, behaviour="give_way", heading_deg=...)]},
                                 "vessels[0]: missing required key 'heading_deg' (the course of a give_way vessel)"),
    "give_way with waypoints": ({"vessels": [_v(CONSTANT, behaviour="give_way", waypoints=[[1, 1]])]},
                                "vessels[0].waypoints: only a vessel with behaviour: route has waypoints"),
    "misspelt give_way": ({"vessels": [_v(CONSTANT, behaviour="give-way")]},
                          "vessels[0].behaviour: unknown behaviour 'give-way' (allowed: constant, route, give_way); "
                          "did you mean 'give_way'?"),
    "on the start": ({"vessels": [_v(CONSTANT, start=[0.5, 0])]},
                     "vessels[0].start: (0.5, 0) puts the hull (radius 0.6) over the scenario's start (0, 0)"),
    "on the goal with safety": ({"safety_radius": 0.5, "vessels": [_v(CONSTANT, start=[19, 18])]},
                                "vessels[0].start: (19, 18) puts the hull (radius 0.6 + safety_radius 0.5) over "
                                "the scenario's goal (19, 19)"),
    "beyond precision": ({"vessels": [_v(CONSTANT, start=[1e5, 3])]},
                         "vessels[0].start: reaches x = 100000 m, beyond the simulator's precision"),
}


@pytest.mark.parametrize("case", VESSEL_ERRORS, ids=list(VESSEL_ERRORS))
def test_vessel_errors_name_the_file_and_the_field(case):
    over, expected = VESSEL_ERRORS[case]
    msg = error_of(with_vessels(**over) if "vessels" in over else with_vessels(over))
    assert expected in msg, msg


def test_validate_checks_constructed_vessels():
    base = Scenario.from_dict(with_vessels())
    bad = Vessel(start=(5, 5), heading_deg=None, speed=1, radius=1, behaviour="constant")
    with pytest.raises(ScenarioError, match=r"vessels\[0\]\.heading_deg: a constant vessel needs a finite course"):
        Scenario(**{**base.__dict__, "vessels": (bad,)}).validate()
    with pytest.raises(TypeError, match=r"vessels\[0\] must be a Vessel"):
        Scenario(size=(5, 5), start=(0, 0), goal=(4, 4), vessels=({"start": [1, 1]},))
    assert math.isclose(Scenario(**{**base.__dict__, "vessels": (Vessel((5, 5), 0, 1, 1),)}).vessels[0].speed, 1)


# --------------------------------------------------------------------------------------
# motion, by hand
# --------------------------------------------------------------------------------------

def tables_of(*vessels: Vessel) -> VesselTensors:
    s = Scenario(size=(50, 50), start=(49, 49), goal=(40, 49), vessels=vessels).validate()
    return VesselTensors.from_scenarios([s])


def run_vessels(tables: VesselTensors, steps: int, dt: float = 1.0):
    q, h, w = tables.initial_state()
    track = [q]
    for _ in range(steps):
        q, h, w = advance(tables, q, h, w, dt)
        track.append(q)
    return torch.stack(track), h, w


def test_constant_vessel_keeps_course_and_speed():
    tables = tables_of(Vessel((10, 18), -90, 0.5, 0.6), Vessel((1, 1), 30, 2.0, 0.6))
    assert not tables.has_routes  # the route logic is skipped
    track, heading, _ = run_vessels(tables, 3, dt=0.5)
    assert torch.allclose(track[:, 0, 0], torch.tensor([[10, 18], [10, 17.75], [10, 17.5], [10, 17.25]]))
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    assert torch.allclose(track[3, 0, 1], torch.tensor([1 + 3 * c, 1 + 3 * s]))
    assert torch.allclose(heading[0], torch.tensor([-math.pi / 2, math.pi / 6]))


def test_route_vessel_ends_a_step_on_each_waypoint_then_keeps_its_last_course():
    tables = tables_of(Vessel((0, 0), None, 1.0, 0.5, "route", ((2.5, 0), (2.5, 1))))
    track, heading, waypoint = run_vessels(tables, 6)
    want = [[0, 0], [1, 0], [2, 0], [2.5, 0], [2.5, 1], [2.5, 2], [2.5, 3]]
    assert torch.allclose(track[:, 0, 0], torch.tensor(want, dtype=torch.float32), atol=1e-6)
    assert waypoint.tolist() == [[2]] and math.isclose(heading.item(), math.pi / 2, abs_tol=1e-6)
    # its course before the first step points at the first waypoint
    _, h0, _ = tables.initial_state()
    assert h0.item() == 0.0


def test_route_vessel_steers_at_a_diagonal_waypoint():
    tables = tables_of(Vessel((0, 0), None, 1.0, 0.5, "route", ((3, 4), (3, 0))))
    track, _, _ = run_vessels(tables, 6)
    want = [[0, 0], [0.6, 0.8], [1.2, 1.6], [1.8, 2.4], [2.4, 3.2], [3, 4], [3, 3]]
    assert torch.allclose(track[:, 0, 0], torch.tensor(want), atol=1e-5)


# --------------------------------------------------------------------------------------
# swept relative-frame collision and CPA / TCPA
# --------------------------------------------------------------------------------------

def test_swept_collision_catches_a_head_on_pass_between_two_steps():
    p0, p1 = torch.tensor([[0.0, 0.0]]), torch.tensor([[1.0, 0.0]])
    q0, q1 = torch.tensor([[[1.5, 0.0]]]), torch.tensor([[[0.5, 0.0]]])
    reach = torch.tensor([[0.2]])
    assert (p0 - q0[:, 0]).norm() > 0.2 and (p1 - q1[:, 0]).norm() > 0.2  # neither end point touches
    assert swept_vessel_hits(p0, p1, q0, q1, reach).item()
    # the same pass 0.3 m abeam misses a 0.2 m reach and hits a 0.35 m one
    q0, q1 = q0 + torch.tensor([0.0, 0.3]), q1 + torch.tensor([0.0, 0.3])
    assert not swept_vessel_hits(p0, p1, q0, q1, reach).item()
    assert swept_vessel_hits(p0, p1, q0, q1, torch.tensor([[0.35]])).item()
    # a crossing: boat east, vessel north, meeting at (0.5, 0) half way through the step
    hit = swept_vessel_hits(p0, p1, torch.tensor([[[0.5, -0.5]]]), torch.tensor([[[0.5, 0.5]]]), reach)
    assert hit.item()


def test_cpa_and_tcpa_against_the_closed_form():
    r = torch.tensor([[10.0, 2.0], [3.0, 4.0], [-3.0, 0.0], [4.0, 3.0]])
    w = torch.tensor([[-1.0, 0.0], [0.0, 0.0], [-1.0, 0.0], [-2.0, -1.0]])
    dcpa, tcpa = closest_approach(r, w)
    # closed form for a closing pair: TCPA = -r.w / |w|^2, CPA = |r x w| / |w|
    t4 = 11 / 5
    d4 = abs(4 * -1 - 3 * -2) / math.sqrt(5)
    assert torch.allclose(tcpa, torch.tensor([10.0, 0.0, 0.0, t4]))
    assert torch.allclose(dcpa, torch.tensor([2.0, 5.0, 3.0, d4]))


# --------------------------------------------------------------------------------------
# the env
# --------------------------------------------------------------------------------------

def lane(*vessels, **over) -> Scenario:
    """A 20 x 20 map, start (0, 10), goal (19, 10), no obstacles."""
    return Scenario(size=(20, 20), start=(0, 10), goal=(19, 10), vessels=vessels, **over).validate()


def full_ahead(n: int) -> torch.Tensor:
    return torch.tensor([[0.0, 1.0]]).repeat(n, 1)


def test_env_ends_the_episode_on_a_head_on_pass_between_steps():
    env = USVEnv(lane(Vessel((4.3, 10), 180, 1.0, 0.3)), batch_size=[1])
    td = env.reset()
    gaps = []
    for step in range(1, 4):
        td = env.step(td.set("action", full_ahead(1)))["next"]
        gaps.append((td["position"] - td["vessel_position"][:, 0]).norm().item())
        if td["done"].item():
            break
    # boat 0.8, 1.8, 2.8; vessel 3.3, 2.3, 1.3: they cross in step 3, where neither end touches
    assert step == 3 and min(gaps) > 0.3, gaps
    assert td["collision"].item() and td["vessel_collision"].item() and td["terminated"].item()
    assert td["reward_terms", "collision"].item() == env.reward_cfg.collision_penalty


def test_env_moves_each_boats_vessels_and_resets_them_with_its_episode():
    s = lane(Vessel((10, 18), -90, 0.5, 0.6), Vessel((18, 2), None, 1.0, 0.6, "route", ((18, 4), (12, 4))))
    env = USVEnv(s, batch_size=[2], min_speed=0.0)
    td = env.reset()
    assert torch.allclose(td["vessel_position"][0], torch.tensor([[10, 18], [18, 2]], dtype=torch.float32))
    for _ in range(3):
        td = env.step(td.set("action", torch.zeros(2, 2)))["next"]
    want = torch.tensor([[10, 16.5], [17, 4]])
    assert torch.allclose(td["vessel_position"], want.expand(2, 2, 2), atol=1e-6)
    td = env.reset(partial_reset([True, False]))
    assert torch.allclose(td["vessel_position"][0], torch.tensor([[10, 18], [18, 2]], dtype=torch.float32))
    assert torch.allclose(env.get_sim_state()["_vessel_position"][1], want, atol=1e-6)
    # vessel_clearance: from the boat at (0, 10) to the nearer hull
    assert math.isclose(td["vessel_clearance"][0].item(), math.hypot(10, 8) - 0.6, rel_tol=1e-6)


def partial_reset(rows: list[bool]) -> TensorDict:
    return TensorDict({"_reset": torch.tensor(rows).unsqueeze(-1)}, batch_size=[len(rows)])


def test_sim_state_round_trip_holds_the_vessels():
    s = lane(Vessel((10, 18), -90, 0.5, 0.6), Vessel((18, 2), None, 1.0, 0.6, "route", ((18, 4), (12, 4))))
    env = USVEnv(s, batch_size=[2], min_speed=0.0)
    td = env.reset()
    td = env.step(td.set("action", torch.zeros(2, 2)))["next"]
    state = env.get_sim_state()
    a = env.step(td.clone().set("action", torch.zeros(2, 2)))["next"]
    env.set_sim_state(state)
    b = env.step(td.clone().set("action", torch.zeros(2, 2)))["next"]
    assert torch.equal(a["vessel_position"], b["vessel_position"]) and torch.equal(a["observation"], b["observation"])


def test_vessel_observation_in_the_boat_frame():
    # boat at (0, 10) facing +y (initial_heading 90), stopped; vessel at (5, 12) going west at 1 m/s
    s = lane(Vessel((5, 12), 180, 1.0, 0.5), Vessel((15, 18), 0, 0.5, 0.5))
    plain = USVEnv(s, batch_size=[1], initial_heading=90.0)
    env = USVEnv(s, batch_size=[1], initial_heading=90.0, k_vessels=3)
    assert env.observation_dim == plain.observation_dim + 3 * len(VESSEL_FIELDS)
    obs = env.reset()["observation"][0]
    assert torch.equal(obs[: plain.observation_dim], plain.reset()["observation"][0])  # layout kept in front
    slots = obs[plain.observation_dim:].view(3, 7)
    # world offset (5, 2) -> body (forward +y: x_b = 2, to port (-x): y_b = -5); velocity (-1, 0) -> body (0, 1)
    # relative motion (-1, 0) from (5, 2): CPA 2 m between centres (1.5 m past the hull) at t = 5 s
    scale = env.config.obs_scale
    want = torch.tensor([2 / scale, -5 / scale, 0.0, 1.0, (2 - 0.5) / scale, 5 * 1.0 / scale, 1.0])
    assert torch.allclose(slots[0], want, atol=1e-6), slots[0]
    # the second (farther) vessel: (15, 8) away going east: moving away, TCPA 0, CPA its distance
    d = math.hypot(15, 8)
    assert torch.allclose(slots[1, [4, 5, 6]], torch.tensor([(d - 0.5) / scale, 0.0, 1.0]), atol=1e-6)
    # the third slot is absent
    pad = torch.tensor([0, 0, 0, 0, env.config.padding_clearance / scale, 0, 0], dtype=torch.float32)
    assert torch.equal(slots[2], pad)


def test_vessels_beyond_sensor_range_are_absent_and_maps_without_vessels_pad():
    s = lane(Vessel((5, 12), 180, 1.0, 0.5), Vessel((15, 18), 0, 0.5, 0.5))
    env = USVEnv(s, batch_size=[1], k_vessels=2, sensor_range=10.0)
    slots = env.reset()["observation"][0, -14:].view(2, 7)
    assert slots[:, 6].tolist() == [1.0, 0.0]
    empty = USVEnv(lane(), batch_size=[1], k_vessels=2)
    td = empty.reset()
    assert "vessel_position" not in td.keys()
    assert td["observation"][0, -14:].view(2, 7)[:, 4].tolist() == [empty.config.padding_clearance / 10] * 2
    for _ in range(3):
        td = empty.step(td.set("action", full_ahead(1)))["next"]
    assert not td["collision"].item()


def test_k_vessels_option_is_validated():
    for bad in (-1, 1.5, True, "2"):
        with pytest.raises(ConfigError, match="k_vessels"):
            USVEnv(lane(), batch_size=[1], k_vessels=bad)


def test_partial_reset_observes_the_reset_boats_vessels_from_their_starts():
    s = lane(Vessel((5, 12), 180, 1.0, 0.5), Vessel((15, 18), 0, 0.5, 0.5))
    env = USVEnv(s, batch_size=[2], k_vessels=2)
    fresh = USVEnv(s, batch_size=[1], k_vessels=2).reset()["observation"][0]
    td = env.reset()
    for _ in range(3):
        td = env.step(td.set("action", full_ahead(2)))["next"]
    moved = td["observation"][1].clone()
    out = env.reset(partial_reset([True, False]))
    assert torch.equal(out["observation"][0], fresh)
    assert not torch.equal(moved[-14:], fresh[-14:])  # the other boat's vessels have moved on


def test_per_reset_maps_bring_their_own_vessels():
    traffic = lane(Vessel((10, 18), -90, 0.5, 0.6), Vessel((18, 2), 90, 0.5, 0.6))
    env = USVEnv([traffic, lane()], batch_size=[8], map_sampling="per_reset", k_vessels=1)
    env.set_seed(1)
    td = env.reset()
    on_traffic = env.map_index == 0
    assert 0 < on_traffic.sum() < 8
    assert torch.isfinite(td["vessel_clearance"][on_traffic]).all()
    assert torch.isinf(td["vessel_clearance"][~on_traffic]).all()
    assert (td["observation"][~on_traffic, -1] == 0).all() and (td["observation"][on_traffic, -1] == 1).all()
    td = env.step(td.set("action", full_ahead(8)))["next"]
    assert torch.allclose(td["vessel_position"][on_traffic, 0], torch.tensor([10.0, 17.5]))


def test_track_for_drawing_follows_the_path_the_simulator_steps():
    route = Vessel((0, 0), None, 1.0, 0.5, "route", ((2.5, 0), (2.5, 1)))
    assert route.track(0) == [(0, 0)]
    assert route.track(2) == [(0, 0), (2, 0)]
    assert route.track(2.5) == [(0, 0), (2.5, 0)]
    assert route.track(3) == [(0, 0), (2.5, 0), (2.5, 0.5)]
    assert route.track(6) == [(0, 0), (2.5, 0), (2.5, 1), (2.5, 3.5)]  # on along the last leg
    (start, end) = Vessel((1, 1), 90, 0.5, 0.5).track(4)
    assert start == (1, 1) and end == pytest.approx((1, 3))


def test_render_draws_vessels_and_their_tracks(tmp_path):
    from matplotlib.colors import to_rgb
    from matplotlib.figure import Figure

    from usv_torchrl.scenario.render import VESSEL_COLOR, draw_scenario, render_scenario

    s = lane(Vessel((10, 18), -90, 0.5, 0.6), Vessel((18, 2), None, 1.0, 0.6, "route", ((18, 4), (12, 4))))
    ax = Figure().add_subplot()
    draw_scenario(ax, s, show_reference=False, vessel_seconds=4)
    hulls = [p for p in ax.patches if p.get_facecolor()[:3] == pytest.approx(to_rgb(VESSEL_COLOR))]
    assert [(h.center, h.radius) for h in hulls] == [((10, 18), 0.6), ((18, 2), 0.6)]
    assert hulls[0].get_label() == "vessels, 4 s tracks"
    tracks = [line.get_xydata().tolist() for line in ax.lines if line.get_linestyle() == "-."]
    assert tracks == [[[10, 18], [10, 16]], [[18, 2], [18, 4], [16, 4]]]
    assert render_scenario(s, tmp_path / "traffic.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.e2e
def test_a_tiny_training_run_on_a_map_with_vessels_and_a_current(tmp_path):
    s = Scenario.from_dict({
        "size": [20, 20], "start": [0, 0], "goal": [19, 19],
        "obstacles": [{"rect": {"min": [9, 8], "max": [10, 10]}}],
        "vessels": [CONSTANT, ROUTE],
        "current": {"uniform": [0.1, 0.0], "vortices": [{"center": [14, 12], "strength": 2.0, "radius": 2.0}]},
    })
    path = s.to_yaml(tmp_path / "traffic.yaml")
    cfg = load_config(overrides=[*TINY_RUN, "episodes=6", "eval.interval_episodes=3", "logger=csv",
                                 f"scenario_file={path}", "env.k_vessels=2", "env.observe_current=true",
                                 f"run_dir={tmp_path / 'run'}"])
    final = train_mod.train(cfg)
    assert final["reference_length"] > 0
    state = load_checkpoint(tmp_path / "run" / "checkpoints" / "last.pt")
    layout = state["header"]["observation"]
    assert (layout["k_vessels"], layout["observe_current"], layout["dim"]) == (2, True, 15 + 4 * 5 + 14 + 2)


def test_cli_check_counts_vessels_and_the_current(tmp_path, capsys):
    from usv_torchrl.scenario.__main__ import main

    d = with_vessels(CONSTANT, ROUTE, current={"uniform": [0.3, 0.4]})
    path = Scenario.from_dict(d).to_yaml(tmp_path / "traffic.yaml")
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert ", 0 obstacles, 2 vessels, current <= 0.5 m/s, shortest path 26.870 m" in out


# --------------------------------------------------------------------------------------
# give_way vessels
# --------------------------------------------------------------------------------------

GIVE_WAY = {"start": [10, 16], "heading_deg": -90, "speed": 1.0, "radius": 0.5, "behaviour": "give_way"}


def test_give_way_vessel_loads_validates_and_round_trips(tmp_path):
    s = Scenario.from_dict(with_vessels(GIVE_WAY), source=SOURCE)
    assert s.vessels[0] == Vessel((10, 16), -90, 1.0, 0.5, "give_way")
    path = tmp_path / "gw.yaml"
    s.to_yaml(path)
    assert Scenario.from_yaml(path) == s
    bad = Vessel(start=(10, 16), heading_deg=None, speed=1, radius=0.5, behaviour="give_way")
    with pytest.raises(ScenarioError, match=r"vessels\[0\]\.heading_deg: a give_way vessel needs a finite course"):
        Scenario(**{**s.__dict__, "vessels": (bad,)}).validate()


def _crossing(*vessels: Vessel, steps: int):
    """The vessels' tracks and headings while a scripted boat sails east along y = 10 at 1 m/s from x = 4."""
    tables = VesselTensors.from_scenarios(
        [Scenario(size=(20, 20), start=(1, 1), goal=(19, 1), vessels=vessels).validate()])
    q, h, w = tables.initial_state()
    headings, track = [h], [q]
    for t in range(steps):
        boat = (torch.tensor([[4.0 + t, 10.0]]), torch.tensor([0.0]), torch.tensor([[1.0, 0.0]]))
        q, h, w = advance(tables, q, h, w, 1.0, boat)
        headings.append(h)
        track.append(q)
    return torch.rad2deg(torch.stack(headings)[:, 0]), torch.stack(track)[:, 0]


def test_give_way_vessel_alters_to_starboard_when_the_boat_is_on_its_starboard_side():
    # Vessel southbound from (10, 16), boat eastbound from (4, 10): both reach (10, 10) at t = 6.
    # Seen from the vessel's bow the boat bears -45 deg (starboard): it gives way (rule 15).
    heading, track = _crossing(Vessel((10, 16), -90, 1.0, 0.5, "give_way"), steps=4)
    # 10 deg/s to starboard (clockwise) toward -90 - 45 = -135, then moving along the new heading
    assert heading[:5, 0].tolist() == pytest.approx([-90.0, -100.0, -110.0, -120.0, -130.0], abs=1e-4)
    expected = torch.tensor([10.0, 16.0]) + torch.tensor([[math.cos(math.radians(a)), math.sin(math.radians(a))]
                                                           for a in (-100.0, -110.0)]).cumsum(0)
    assert torch.allclose(track[1:3, 0], expected, atol=1e-5)


def test_stand_on_and_constant_vessels_keep_course_and_the_give_way_vessel_returns_to_its_course():
    # The mirror image: the vessel comes from (10, 16) but the boat is on its port side (it sails
    # from the east): no give-way duty, it stands on. A constant vessel beside it moves identically.
    tables = VesselTensors.from_scenarios([Scenario(size=(20, 20), start=(1, 1), goal=(19, 1), vessels=(
        Vessel((10, 16), -90, 1.0, 0.5, "give_way"), Vessel((12, 16), -90, 1.0, 0.5, "constant"))).validate()])
    q, h, w = tables.initial_state()
    for t in range(6):
        boat = (torch.tensor([[16.0 - t, 10.0]]), torch.tensor([math.pi]), torch.tensor([[-1.0, 0.0]]))
        q, h, w = advance(tables, q, h, w, 1.0, boat)
        assert torch.rad2deg(h[0]).tolist() == pytest.approx([-90.0, -90.0], abs=1e-5)
    assert torch.allclose(q[0], torch.tensor([[10.0, 10.0], [12.0, 10.0]]), atol=1e-5)
    # Giving way, then clear: once the boat has passed, the vessel turns back to -90 at 10 deg/s.
    heading, _ = _crossing(Vessel((10, 16), -90, 1.0, 0.5, "give_way"), steps=30)
    assert heading[:, 0].min().item() == pytest.approx(-135.0, abs=1e-4)
    assert heading[-1, 0].item() == pytest.approx(-90.0, abs=1e-4)


def test_give_way_vessel_alters_to_starboard_head_on():
    # Westbound vessel 9 m ahead of an eastbound boat (hull clearance 8.5 <= 10 m): head-on, rule 14.
    heading, _ = _crossing(Vessel((13, 10), 180, 1.0, 0.5, "give_way"), steps=2)
    assert heading[:3, 0].tolist() == pytest.approx([180.0, 170.0, 160.0], abs=1e-4)  # toward north: starboard


def test_give_way_needs_the_boat_and_maps_without_them_ignore_it():
    tables = tables_of(Vessel((10, 16), -90, 1.0, 0.5, "give_way"))
    q, h, w = tables.initial_state()
    with pytest.raises(ValueError, match=r"give_way vessels need the boat's state"):
        advance(tables, q, h, w, 1.0)
    constant = tables_of(Vessel((10, 16), -90, 1.0, 0.5, "constant"))
    assert not constant.has_give_way
    q, h, w = constant.initial_state()
    boat = (torch.tensor([[4.0, 10.0]]), torch.tensor([0.0]), torch.tensor([[1.0, 0.0]]))
    with_boat = advance(constant, q, h, w, 1.0, boat)
    assert all(torch.equal(a, b) for a, b in zip(advance(constant, q, h, w, 1.0), with_boat))


def test_env_moves_give_way_vessels_against_each_boats_own_state():
    # Boat 0 sails east through the crossing; boat 1 (same map) turns away north at once, so its
    # copy of the vessel sees no risk and stands on: per-boat traffic, one batched step.
    sc = Scenario(size=(20, 20), start=(4, 10), goal=(18, 10), vessels=(Vessel((10, 16), -90, 1.0, 0.5, "give_way"),))
    env = USVEnv(sc.validate(), batch_size=[2], initial_heading=0.0, min_speed=0.0, max_steps=20)
    td = env.reset()
    env._speed = torch.tensor([1.0, 1.0])
    env._heading = torch.tensor([0.0, math.pi])  # boat 1 faces away, west
    td = env.step(td.set("action", torch.zeros(2, 2)))["next"]
    assert torch.rad2deg(env._vessel_heading[:, 0]).tolist() == pytest.approx([-100.0, -90.0], abs=1e-4)
    assert torch.allclose(td["vessel_position"][1, 0], torch.tensor([10.0, 15.0]), atol=1e-5)
