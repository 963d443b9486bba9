"""Currents: the scenario schema (errors name the file and the field), the Rankine vortex field
at known points, and the current's push on the boat in ``USVEnv`` (and its flow sensor)."""

from __future__ import annotations

import math

import pytest

from usv_torchrl.scenario import Current, Scenario, ScenarioError, Vortex

SOURCE = "maps/flow.yaml"


def with_current(current, **over) -> dict:
    d = {"size": [20, 20], "start": [0, 0], "goal": [19, 19], "current": current}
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
