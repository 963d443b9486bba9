"""Vessels: the scenario schema (errors name the file and the field), their batched motion in
``USVEnv`` (constant course, routes), the swept relative-frame collision, CPA / TCPA and the
vessel observation."""

from __future__ import annotations

import math

import pytest

from usv_torchrl.scenario import Scenario, ScenarioError, Vessel

SOURCE = "maps/traffic.yaml"
CONSTANT = {"start": [10, 18], "heading_deg": -90, "speed": 0.5, "radius": 0.6, "behaviour": "constant"}
ROUTE = {"start": [18, 2], "speed": 0.4, "radius": 0.6, "behaviour": "route", "waypoints": [[10, 6], [2, 8]]}


def with_vessels(*vessels, **over) -> dict:
    d = {"size": [20, 20], "start": [0, 0], "goal": [19, 19], "vessels": list(vessels)}
    d.update(over)
    return d


def error_of(d) -> str:
    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(d, source=SOURCE)
    msg = str(info.value)
    assert msg.startswith(SOURCE + ": "), msg
    return msg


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
