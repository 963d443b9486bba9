"""The seeded current generator (``usv_torchrl.scenario.currents.random_current``): exact values of a
hand-set draw, its bounds over many seeds (never faster than 0.6 x the boat), determinism, and
argument errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_torchrl.resources import conf_dir
from usv_torchrl.scenario import Current, Scenario, Vortex
from usv_torchrl.scenario.currents import MAX_CURRENT_RATIO, random_current

OPEN = Scenario.from_yaml(conf_dir() / "scenario" / "open_20x20.yaml")  # start (0, 0), goal (19, 19)


def test_one_vortex_at_the_middle_of_the_track_by_hand():
    s = random_current(OPEN, 0, n_vortices=1, speed_range=(0.5, 0.5), drift_share=(0.0, 0.0),
                       core_radius_range=(2.0, 2.0), along=(0.5, 0.5), offset=0.0)
    (v,) = s.current.vortices
    # the midpoint of (0, 0) -> (19, 19); circulation 2 pi R p = 2 pi 2 0.5 = 6.2831853 -> 6.283 (towards 0)
    assert v.center == (9.5, 9.5) and v.radius == 2.0 and abs(v.strength) == 6.283
    assert s.current.uniform == (0.0, 0.0)
    # at the core's edge the peak: 6.283 / (2 pi 2) = 0.49999 m/s, tangential
    vx, vy = s.current.velocity_at((11.5, 9.5))
    assert vx == pytest.approx(0.0, abs=1e-12) and abs(vy) == pytest.approx(6.283 / (4 * math.pi), rel=1e-12)
    assert s.current.max_speed_bound == pytest.approx(6.283 / (4 * math.pi), rel=1e-12)
    assert s.current.max_speed_bound <= 0.5
    assert s.obstacles == OPEN.obstacles and s.vessels == ()


def test_a_track_places_the_vortex_on_it_and_the_offset_moves_it_sideways():
    track = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)]  # 20 m: the middle is the corner
    s = random_current(OPEN, 3, n_vortices=1, core_radius_range=(1.5, 1.5), along=(0.75, 0.75), offset=0.0,
                       track=track)
    assert s.current.vortices[0].center == (10.0, 5.0)  # 15 m along: half-way up the second leg
    for seed in range(20):
        (v,) = random_current(OPEN, seed, n_vortices=1, core_radius_range=(1.5, 1.5), along=(0.75, 0.75),
                              offset=2.0, track=track).current.vortices
        # moved across the leg (along x) by at most 2 core radii
        assert v.center[1] == 5.0 and abs(v.center[0] - 10.0) <= 3.0 + 1e-9


def test_bounds_over_many_seeds():
    counts = set()
    for seed in range(60):
        c = random_current(OPEN, [seed, 1], n_vortices=(1, 3), speed_range=(0.2, 0.6)).current
        counts.add(len(c.vortices))
        assert 1 <= len(c.vortices) <= 3
        # rounding goes towards zero: the bound never exceeds the budget, and loses at most 1e-3
        # of drift per axis and 1e-3 / (2 pi R) per vortex
        assert 0.2 - 0.002 - 3 * 1e-3 / (2 * math.pi) <= c.max_speed_bound <= 0.6
        assert math.hypot(*c.uniform) <= 0.3 * 0.6
        for v in c.vortices:
            assert 1.0 <= v.radius <= 3.0
            # centres within the middle 60% of the diagonal (0, 0) -> (19, 19), up to one core radius off it
            along = (v.center[0] + v.center[1]) / math.sqrt(2) / OPEN.straight_line_length
            across = abs(v.center[0] - v.center[1]) / math.sqrt(2)
            assert 0.2 - 1e-3 <= along <= 0.8 + 1e-3 and across <= v.radius + 1e-3
        # nowhere faster than the bound (on a grid over the water)
        speeds = [math.hypot(*c.velocity_at((x, y))) for x in np.linspace(0, 20, 11) for y in np.linspace(0, 20, 11)]
        assert max(speeds) <= c.max_speed_bound + 1e-12
    assert counts == {1, 2, 3}


def test_same_seed_same_current_and_a_round_trip(tmp_path):
    a = random_current(OPEN, 7)
    assert a == random_current(OPEN, 7) and a != random_current(OPEN, 8)
    assert Scenario.from_yaml(a.to_yaml(tmp_path / "c.yaml")) == a
    # an existing current is replaced, not added to
    old = Scenario(size=OPEN.size, start=OPEN.start, goal=OPEN.goal,
                   current=Current(uniform=(0.1, 0.0), vortices=(Vortex((5, 5), 1.0, 1.0),))).validate()
    assert random_current(old, 7).current == a.current


def test_bad_arguments():
    assert MAX_CURRENT_RATIO == 0.6
    for kw, match in (
        ({"speed_range": (0.3, 0.7)}, r"speed_range reaches 0.7 m/s, beyond 0.6 x boat_speed 1"),
        ({"speed_range": (0.3, 1.0), "boat_speed": 2.0}, None),  # 0.6 x 2 m/s allows 1.0
        ({"n_vortices": 0}, r"n_vortices must satisfy 1 <= lo <= hi, got 0"),
        ({"n_vortices": (3, 1)}, "n_vortices"),
        ({"drift_share": (0.5, 1.5)}, r"drift_share must satisfy 0 <= lo <= hi <= 1"),
        ({"core_radius_range": (0.0, 1.0)}, "core_radius_range"),
        ({"along": (-0.1, 0.5)}, "along"),
        ({"offset": -1.0}, "offset must be a finite number >= 0"),
        ({"boat_speed": 0.0}, "boat_speed must be > 0"),
        ({"track": [[0, 0]]}, "track must be a list of >= 2"),
    ):
        if match is None:
            assert random_current(OPEN, 0, **kw).current.max_speed_bound <= 1.0
            continue
        with pytest.raises(ValueError, match=match):
            random_current(OPEN, 0, **kw)


# --------------------------------------------------------------------------------------
# currents on the training pool (scenario.generator.current)
# --------------------------------------------------------------------------------------

SMALL_POOL = ["scenario=random", "scenario.generator.n_maps=4", "scenario.generator.n_obstacles=[1,3]",
              "eval.suite_maps=3"]


def test_a_generated_pool_with_currents_and_traffic():
    import dataclasses

    from usv_torchrl.training.factories import load_config, load_map_pool

    current = "scenario.generator.current={n_vortices:[1,2],speed_range:[0.2,0.4]}"
    pool, held_out, gen = load_map_pool(load_config(overrides=[*SMALL_POOL, current]))
    assert gen.current == {"n_vortices": [1, 2], "speed_range": [0.2, 0.4]}
    for s in pool + held_out:
        assert 1 <= len(s.current.vortices) <= 2 and s.current.max_speed_bound <= 0.4
    again, _, _ = load_map_pool(load_config(overrides=[*SMALL_POOL, current]))
    assert again == pool
    assert {s.current for s in pool}.isdisjoint({s.current for s in held_out})
    # without the section: the same maps in still water
    plain, plain_held_out, _ = load_map_pool(load_config(overrides=SMALL_POOL))
    assert [dataclasses.replace(s, current=None) for s in pool] == plain
    assert [dataclasses.replace(s, current=None) for s in held_out] == plain_held_out
    # traffic switched on beside it: every map keeps its current, and gains the vessels it would have alone
    traffic = "scenario.generator.traffic={n_vessels:[1,2]}"
    both, _, _ = load_map_pool(load_config(overrides=[*SMALL_POOL, current, traffic]))
    vessels_only, _, _ = load_map_pool(load_config(overrides=[*SMALL_POOL, traffic]))
    assert [s.current for s in both] == [s.current for s in pool]
    assert [s.vessels for s in both] == [s.vessels for s in vessels_only]


def test_a_pool_env_carries_each_boat_with_its_own_maps_current():
    import torch

    from usv_torchrl.training.factories import load_config, load_map_pool, make_environment

    drift = "scenario.generator.current={drift_share:[1.0,1.0],speed_range:[0.3,0.3]}"
    cfg = load_config(overrides=[*SMALL_POOL, drift, "env.num_envs=8", "env.observe_current=true"])
    pool, _, _ = load_map_pool(cfg)
    env = make_environment(cfg, pool, direction="forward", map_sampling="per_reset")
    env.set_seed(0)
    td = env.reset()
    # a pure drift of 0.3 m/s: the flow sensor reads it in the boat frame, whatever the map drawn
    flow = td["observation"][:, -2:] * env.limits.max_speed
    assert torch.allclose(flow.norm(dim=-1), torch.full((8,), 0.3), atol=2e-3)
    drifts = {pool[i].current.uniform for i in env._map_index.tolist()}
    assert all(math.hypot(*d) == pytest.approx(0.3, abs=2e-3) for d in drifts)


def test_current_section_errors_name_the_file_and_field():
    from usv_torchrl.scenario import ScenarioError
    from usv_torchrl.training.map_pool import generator_config

    for current, field, problem in (({"n_vortex": 2}, "generator.current.n_vortex", "unknown key"),
                                    ([0.3], "generator.current", "must be a mapping"),
                                    ({"speed_range": [0.2, 0.9]}, "generator.current", "0.6 x")):
        with pytest.raises(ScenarioError) as info:
            generator_config({"generator": {"n_maps": 2, "current": current}}, source="conf/scenario/random.yaml")
        assert (info.value.source, info.value.field) == ("conf/scenario/random.yaml", field)
        assert problem in info.value.problem
