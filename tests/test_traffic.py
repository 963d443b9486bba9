"""The seeded traffic generator: every vessel is on a collision course with the boat's nominal
track and makes the encounter it was drawn for (checked with the COLREG classifier)."""

from __future__ import annotations

import dataclasses
import math

import pytest
import torch

from usv_torchrl.envs.colregs import Encounter, classify_encounter, encounter_angles
from usv_torchrl.envs.vessels import closest_approach
from usv_torchrl.resources import conf_dir
from usv_torchrl.scenario import ENCOUNTER_KINDS, GenerationError, Scenario, ScenarioError, Vessel, random_traffic

OPEN = Scenario.from_yaml(conf_dir() / "scenario" / "open_20x20.yaml")
ROLE = {
    "head_on": Encounter.HEAD_ON,
    "crossing_starboard": Encounter.CROSSING_GIVE_WAY,
    "crossing_port": Encounter.CROSSING_STAND_ON,
    "overtaking": Encounter.OVERTAKING,
    "overtaken": Encounter.OVERTAKEN,
}


def nominal(s: Scenario, v: Vessel, boat_speed: float = 1.0):
    """(relative position, relative velocity) of ``v`` to a boat sailing start -> goal at ``boat_speed``."""
    start, goal = torch.tensor(s.start, dtype=torch.float64), torch.tensor(s.goal, dtype=torch.float64)
    u = boat_speed * (goal - start) / (goal - start).norm()
    c = math.radians(v.heading_deg)
    w = v.speed * torch.tensor([math.cos(c), math.sin(c)], dtype=torch.float64)
    return torch.tensor(v.start, dtype=torch.float64) - start, w - u, math.atan2(u[1], u[0]), c


@pytest.mark.parametrize("kind", ENCOUNTER_KINDS)
def test_each_vessel_makes_its_encounter_on_a_collision_course(kind):
    for seed in range(40):
        s = random_traffic(OPEN, seed, n_vessels=1, encounters={kind: 1.0}, speed_range=(0.2, 1.4))
        (v,) = s.vessels
        r, w, own_course, course = nominal(s, v)
        role = classify_encounter(*encounter_angles(torch.zeros(2, dtype=torch.float64), torch.tensor(own_course),
                                                    r, torch.tensor(course)))
        assert Encounter(int(role)) == ROLE[kind], (seed, v)
        dcpa, tcpa = closest_approach(r, w)
        # they meet (to the 1 mm / 1e-3 deg rounding) between 30% and 80% of the straight line
        assert dcpa < 0.02, (seed, v, dcpa)
        assert 0.3 * s.straight_line_length - 0.05 <= tcpa <= 0.8 * s.straight_line_length + 0.05


def test_same_seed_same_traffic_and_a_round_trip(tmp_path):
    a = random_traffic(OPEN, 7)
    assert a == random_traffic(OPEN, 7) and a != random_traffic(OPEN, 8)
    assert 2 <= len(a.vessels) <= 8 and all(v.behaviour == "constant" for v in a.vessels)
    assert Scenario.from_yaml(a.to_yaml(tmp_path / "t.yaml")) == a
    kept = random_traffic(a, 3, n_vessels=2)
    assert kept.vessels[: len(a.vessels)] == a.vessels and len(kept.vessels) == len(a.vessels) + 2


def test_a_track_sets_where_the_boat_sails():
    track = [OPEN.start, (10.0, 0.0), OPEN.goal]  # east along the bottom, then north-east
    s = random_traffic(OPEN, 0, n_vessels=1, encounters={"head_on": 1}, meet_fraction=(0.1, 0.1), track=track)
    (v,) = s.vessels
    # meets 10% of the way (2.26 m) along the first leg, eastbound: the vessel comes westbound along y = 0
    assert abs(v.start[1]) < 0.2 and abs(abs(v.heading_deg) - 180) <= 3


def test_bad_arguments():
    for kw, match in (({"encounters": {"ramming": 1}}, "encounters"), ({"speed_range": (0.5, 2.0)}, "1.4 x"),
                      ({"n_vessels": (3, 1)}, "n_vessels"), ({"meet_fraction": (0.5, 1.5)}, "meet_fraction"),
                      ({"track": [[0, 0]]}, "track")):
        with pytest.raises(ValueError, match=match):
            random_traffic(OPEN, 0, **kw)
    # a vessel that cannot be placed clear of the start: a meeting at the start itself
    with pytest.raises(GenerationError, match=r"vessels: could not place vessel 0 \(overtaking\)"):
        random_traffic(OPEN, 0, n_vessels=1, encounters={"overtaking": 1}, meet_fraction=(1e-9, 1e-9),
                       radius_range=(0.6, 0.6))


# --------------------------------------------------------------------------------------
# traffic on the training pool
# --------------------------------------------------------------------------------------

def test_a_generated_pool_with_traffic():
    from usv_torchrl.training.factories import load_config, load_map_pool

    small = ["scenario=random", "scenario.generator.n_maps=4", "scenario.generator.n_obstacles=[1,3]",
             "eval.suite_maps=3"]
    cfg = load_config(overrides=[*small, "scenario.generator.traffic={n_vessels:[1,3],boat_speed:1.0}"])
    pool, held_out, gen = load_map_pool(cfg)
    assert gen.traffic == {"n_vessels": [1, 3], "boat_speed": 1.0}
    assert all(1 <= len(s.vessels) <= 3 for s in pool + held_out)
    again, _, _ = load_map_pool(cfg)
    assert again == pool and {s.vessels for s in pool}.isdisjoint({s.vessels for s in held_out})
    # without traffic the same maps, without vessels
    plain, _, _ = load_map_pool(load_config(overrides=small))
    assert [dataclasses.replace(s, vessels=()) for s in pool] == plain


def test_traffic_section_errors_name_the_file_and_field():
    from usv_torchrl.training.map_pool import generator_config

    for traffic, field, problem in (({"n_vesels": 2}, "generator.traffic.n_vesels", "unknown key"),
                                    ([2], "generator.traffic", "must be a mapping"),
                                    ({"speed_range": [0.5, 3.0]}, "generator.traffic", "1.4 x")):
        with pytest.raises(ScenarioError) as info:
            generator_config({"generator": {"n_maps": 2, "traffic": traffic}}, source="conf/scenario/random.yaml")
        assert (info.value.source, info.value.field) == ("conf/scenario/random.yaml", field)
        assert problem in info.value.problem


# --------------------------------------------------------------------------------------
# a pool enriched with the maps a planner fails (generator.failure_maps)
# --------------------------------------------------------------------------------------

FAILURE_POOL = ["scenario=random", "scenario.generator.n_maps=4", "scenario.generator.n_obstacles=[10,20]",
                "scenario.generator.traffic={n_vessels:[2,8]}", "eval.suite_maps=2"]


def test_failure_maps_fill_their_share_of_the_pool_with_maps_the_planner_fails():
    from usv_torchrl.config import env_options
    from usv_torchrl.training.factories import load_config, load_map_pool
    from usv_torchrl.training.map_pool import planner_failed

    cfg = load_config(overrides=[*FAILURE_POOL, "scenario.generator.failure_maps={policy: vo, max_candidates: 120}"])
    pool, _, gen = load_map_pool(cfg)
    assert gen.failure_map_options() == {"policy": "vo", "share": 0.5, "max_candidates": 120}
    failures = [s for s in pool if s.name.startswith("random_failure")]
    ordinary = [s for s in pool if not s.name.startswith("random_failure")]
    assert len(pool) == 4 and len(failures) == 2
    # the planner fails every failure map as a suite sails it, and the rest are the plain pool's first maps
    assert planner_failed("vo", failures, env_options(cfg.env)) == [True, True]
    plain, _, _ = load_map_pool(load_config(overrides=FAILURE_POOL))
    assert sorted(s.name for s in ordinary) == sorted(s.name for s in plain)[:2]
    assert {s.name: s for s in plain}[ordinary[0].name] == ordinary[0]
    again, _, _ = load_map_pool(cfg)
    assert again == pool


def test_failure_maps_that_cannot_be_found_name_the_field():
    from usv_torchrl.errors import ConfigError
    from usv_torchrl.training.factories import load_config, load_map_pool
    from usv_torchrl.training.map_pool import generator_config, map_pool

    cfg = load_config(overrides=[*FAILURE_POOL, "scenario.generator.failure_maps={share: 1.0, max_candidates: 3}"])
    with pytest.raises(ScenarioError) as info:
        load_map_pool(cfg)
    assert (info.value.source, info.value.field) == ("conf/scenario/random.yaml", "generator.failure_maps")
    assert "of 3 candidate maps, fewer than the 4 wanted" in info.value.problem
    gen = generator_config({"generator": {"n_maps": 2, "failure_maps": {}}})
    with pytest.raises(ConfigError, match="needs the run's env options"):
        map_pool(gen)


def test_failure_maps_section_errors_name_the_file_and_field():
    from usv_torchrl.training.map_pool import generator_config

    for section, field, problem in (
            ({"polcy": "vo"}, "generator.failure_maps.polcy", "unknown key"),
            ([1], "generator.failure_maps", "must be a mapping"),
            ({"policy": "apf"}, "generator.failure_maps.policy", "must be one of"),
            ({"share": 0.0}, "generator.failure_maps.share", "must lie in (0, 1]"),
            ({"share": 1.5}, "generator.failure_maps.share", "must lie in (0, 1]"),
            ({"max_candidates": 0}, "generator.failure_maps.max_candidates", "positive int")):
        with pytest.raises(ScenarioError) as info:
            generator_config({"generator": {"n_maps": 2, "failure_maps": section}}, source="conf/scenario/random.yaml")
        assert (info.value.source, info.value.field) == ("conf/scenario/random.yaml", field)
        assert problem in info.value.problem
