"""Routes and the route-guided environment (``USVEnv(guidance="route")``, issue 5)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from usv_torchrl.agents.residual import build_residual_actor
from usv_torchrl.controllers.potential_field import ROUTE_GUIDED_GAINS, PotentialFieldPolicy
from usv_torchrl.envs import USVEnv, USVEnvConfig
from usv_torchrl.evaluate import evaluate_suite
from usv_torchrl.planning.route import Routes, planned_path
from usv_torchrl.scenario import Rect, Scenario
from usv_torchrl.scenario.generator import random_scenarios
from usv_torchrl.training.factories import load_config

OPEN = Scenario(size=(20.0, 20.0), start=(1.0, 1.0), goal=(19.0, 1.0), obstacles=(), name="open")
WALL = Scenario(size=(20.0, 20.0), start=(1.0, 10.0), goal=(19.0, 10.0),
                obstacles=(Rect(min=(9.0, 4.0), max=(11.0, 16.0)),), name="wall")


def _step(env, action):
    n = env.batch_size[0]
    a = torch.as_tensor(action, dtype=torch.float32).expand(n, 2).clone()
    return env.step(TensorDict({"action": a}, batch_size=env.batch_size))["next"]


def test_route_queries_hand_values_both_directions_and_padding():
    routes = Routes([np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]), np.array([[0.0, 0.0], [4.0, 0.0]])])
    torch.testing.assert_close(routes.lengths, torch.tensor([20.0, 4.0]))
    pos = torch.tensor([[3.0, 1.0], [10.0, 9.0], [3.5, 0.0], [9.5, 0.0]])
    maps, direction = torch.tensor([0, 0, 1, 0]), torch.tensor([0, 1, 0, 0])
    target, remaining = routes.query(pos, maps, direction, lookahead=1.5)
    # (3, 1): nearest (3, 0), 1.5 on -> (4.5, 0), 17 to go; (10, 9) on the reversed route:
    # nearest (10, 9), 1.5 on toward (10, 0) -> (10, 7.5), 19 to go; the short (padded) route
    # ends at (4, 0), 0.5 away; (9.5, 0) turns the corner -> (10, 1.0).
    torch.testing.assert_close(target, torch.tensor([[4.5, 0.0], [10.0, 7.5], [4.0, 0.0], [10.0, 1.0]]))
    torch.testing.assert_close(remaining, torch.tensor([17.0, 19.0, 0.5, 10.5]))
    torch.testing.assert_close(routes.target_points(pos, maps, direction, 1.5), target)


def test_planned_path_goes_round_the_wall_with_the_margin_and_is_cached():
    path = planned_path(WALL, 0.4)
    assert tuple(path[0]) == WALL.start and tuple(path[-1]) == WALL.goal
    assert path[:, 1].max() >= 16.4 - 1e-6 or path[:, 1].min() <= 3.6 + 1e-6  # over or under, with the margin
    assert planned_path(WALL, 0.4) is path  # one plan per map and margin
    with pytest.raises(ValueError):
        path[0, 0] = 0.0  # read-only: every user shares the cached array


def test_guided_observation_on_open_water_hand_computed():
    plain = USVEnv(OPEN, batch_size=[1], k_nearest=2).reset()["observation"][0]
    guided_env = USVEnv(OPEN, batch_size=[1], k_nearest=2, guidance="route", guidance_lookahead=1.5)
    guided = guided_env.reset()["observation"][0]
    # Facing the goal along the route: the route point 1.5 m dead ahead, 18 m of route to go.
    torch.testing.assert_close(guided[2:7], torch.tensor([0.15, 0.0, 1.8, 1.0, 0.0]), rtol=0, atol=1e-6)
    torch.testing.assert_close(guided[[0, 1, 4, 5, 6]], plain[[0, 1, 4, 5, 6]])
    torch.testing.assert_close(guided[7:], plain[7:])  # edges and obstacles are untouched


def test_guided_observation_points_along_the_route_round_the_wall():
    env = USVEnv(WALL, batch_size=[1], k_nearest=1, guidance="route")
    obs = env.reset()["observation"][0]
    path = torch.tensor(np.array(planned_path(WALL, 0.4)), dtype=torch.float32)
    length = (path[1:] - path[:-1]).norm(dim=-1).sum()
    assert obs[4].item() * 10 == pytest.approx(length.item(), rel=1e-5)  # the whole route to go
    first = (path[1] - path[0]) / (path[1] - path[0]).norm()
    # The boat faces the goal (heading 0): the route point's body offset is the first leg's
    # direction in the world frame, 1.5 m long (the first leg is longer than 1.5 m).
    torch.testing.assert_close(obs[2:4] * 10, 1.5 * first, rtol=0, atol=1e-5)
    torch.testing.assert_close(obs[5:7], first, rtol=0, atol=1e-5)
    assert abs(obs[6].item()) > 0.3  # not at the goal, which is dead ahead behind the wall


def test_guided_reward_shapes_the_route_length_to_go():
    env = USVEnv(WALL, batch_size=[1], k_nearest=1, guidance="route", shaping_gamma=0.99)
    before = env.reset()["observation"][0, 4].item() * 10
    nxt = _step(env, [0.0, 1.0])
    after = nxt["observation"][0, 4].item() * 10
    assert after < before  # progress along the route
    expected = 0.99 * 10 * math.exp(-after) - 10 * math.exp(-before)
    assert nxt["reward_terms", "distance"].item() == pytest.approx(expected, abs=1e-9)
    # the heading term pays 5 cos(bearing to the route point) * speed fraction
    assert nxt["reward_terms", "heading"].item() == pytest.approx(
        5 * nxt["observation"][0, 5].item() * nxt["speed"].item(), rel=1e-5)


def test_guided_per_reset_pool_both_directions():
    pool = random_scenarios(4, seed=5, n_obstacles=(3, 6))
    env = USVEnv(pool, batch_size=[8], map_sampling="per_reset", direction="both", k_nearest=2, guidance="route")
    env.set_seed(1)
    td = env.reset()
    lengths = Routes.plan(pool).lengths
    # every boat starts at its route's start (the goal, for the backward boats): all of it to go
    torch.testing.assert_close(td["observation"][:, 4] * 10, lengths[env.map_index], rtol=1e-5, atol=1e-4)
    _step(env, [0.0, 1.0])
    mask = torch.zeros(8, dtype=torch.bool)
    mask[:3] = True
    out = env.reset(TensorDict({"_reset": mask.unsqueeze(-1)}, batch_size=[8]))
    torch.testing.assert_close(out["observation"][:3, 4] * 10, lengths[env.map_index[:3]], rtol=1e-5, atol=1e-4)
    torch.testing.assert_close(env._goal_distance[:3], lengths[env.map_index[:3]], rtol=1e-5, atol=1e-4)


def test_potential_field_reaches_the_goal_behind_the_wall_when_guided():
    env = USVEnv(WALL, batch_size=[1], k_nearest=4, guidance="route", min_speed=0.2, max_steps=150)
    td = env.rollout(150, PotentialFieldPolicy.from_env(env), break_when_any_done=True)
    assert td["next", "success"][0, -1].item()
    assert td["next", "heading_change"].abs().max().item() <= math.radians(20.0) + 1e-5  # the turn-rate limit


def test_bad_guidance_options_and_prior_gains_are_named():
    with pytest.raises(ValueError, match="guidance must be one of"):
        USVEnv(OPEN, batch_size=[1], guidance="map")
    with pytest.raises(ValueError, match="guidance_lookahead"):
        USVEnv(OPEN, batch_size=[1], guidance="route", guidance_lookahead=0.0)
    with pytest.raises(ValueError, match="guidance_margin"):
        USVEnv(OPEN, batch_size=[1], guidance="route", guidance_margin=-1.0)
    with pytest.raises(ValueError, match=r"prior_gains.*'repulsive_gian'"):
        build_residual_actor(15 + 4 * 2, 2, 10.0, USVEnvConfig().kinematics,
                             prior_gains={"repulsive_gian": 0.2})


def test_generalist_preset_is_route_guided_and_local_preset_is_not():
    cfg = load_config(overrides=["+experiment=generalist"])
    assert cfg.env.guidance == "route" and cfg.algo.residual.enabled
    assert dict(cfg.algo.residual.prior_gains) == ROUTE_GUIDED_GAINS  # the apf_route baseline's gains
    local = load_config(overrides=["+experiment=generalist_local"])
    assert local.env.guidance == "none" and dict(local.algo.residual.prior_gains) == {}


def test_apf_route_builtin_plans_round_the_wall_on_the_suite():
    agg = evaluate_suite("apf_route", [WALL, OPEN]).aggregate
    assert agg["policy"] == "apf_route" and agg["maps"] == 2
    assert agg["success_rate"] == 1.0 and agg["collision_rate"] == 0.0
    assert 1.0 <= agg["median_path_ratio"] < 1.2
