"""The planner + tracker baseline and demonstrator (``usv_torchrl.controllers.path_follower``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from usv_torchrl.algorithms.imitation import EXPERT_KEY, Demonstrator, Imitation, ImitationConfig, NoisyExpert
from usv_torchrl.controllers.path_follower import PathFollowerPolicy
from usv_torchrl.envs import USVEnv, USVEnvConfig
from usv_torchrl.planning.route import planned_paths
from usv_torchrl.scenario import Circle, Rect, Scenario
from usv_torchrl.scenario.generator import random_scenarios

OPEN = Scenario(size=(20.0, 20.0), start=(1.0, 1.0), goal=(19.0, 1.0), obstacles=(), name="open")
WALL = Scenario(size=(20.0, 20.0), start=(1.0, 10.0), goal=(19.0, 10.0),
                obstacles=(Rect(min=(9.0, 4.0), max=(11.0, 16.0)),), name="wall")


def _first_outcomes(td):
    nxt = td["next"]
    first = nxt["done"][..., 0].float().argmax(1)
    rows = torch.arange(first.shape[0])
    return nxt["success"][rows, first, 0], nxt["collision"][rows, first, 0], first + 1


def test_target_point_is_lookahead_metres_along_the_plan():
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    pol = PathFollowerPolicy([path], lambda: torch.tensor([0, 0, 0]), lambda: torch.tensor([0, 0, 1]),
                             USVEnvConfig().kinematics, lookahead=2.0)
    pos = torch.tensor([[3.0, 1.0], [9.5, 0.0], [10.0, 9.0]])
    target = pol.target_points(pos)
    # nearest point (3, 0) + 2 m -> (5, 0); (9.5, 0) + 2 m turns the corner -> (10, 1.5);
    # the third boat follows the plan backwards: nearest (10, 9), 2 m back toward (10, 0) -> (10, 7).
    torch.testing.assert_close(target, torch.tensor([[5.0, 0.0], [10.0, 1.5], [10.0, 7.0]]))
    # near the end of the plan the target is its last point
    end = PathFollowerPolicy([path], lambda: torch.tensor([0]), lambda: torch.tensor([0]),
                             USVEnvConfig().kinematics, lookahead=2.0)
    torch.testing.assert_close(end.target_points(torch.tensor([[10.0, 9.5]])), torch.tensor([[10.0, 10.0]]))


def test_hand_checked_actions():
    lim = USVEnvConfig().kinematics
    pol = PathFollowerPolicy([np.array([[0.0, 0.0], [10.0, 0.0]])], lambda: torch.tensor([0]),
                             lambda: torch.tensor([0]), lim, lookahead=1.0)
    td = TensorDict({"position": torch.tensor([[0.0, 0.0]]), "heading": torch.tensor([[0.0]]),
                     "speed": torch.tensor([[0.0]]), "angular_velocity": torch.tensor([[0.0]])}, [1])
    a = pol(td)["action"][0]
    assert a[0].item() == pytest.approx(0.0)  # on course: no steering
    assert a[1].item() == pytest.approx(1.0)  # (1.0 * max_speed - 0) / max_acceleration = 1.25, clipped
    td["heading"] = torch.tensor([[-math.radians(10.0)]])  # the plan is 10 deg to port
    a = pol(td)["action"][0]
    # dead-beat: omega' = 10 deg/s needs 10 deg/s^2 = half the 20 deg/s^2 limit
    assert a[0].item() == pytest.approx(0.5, abs=1e-5)
    # speed fraction 1 - 10/45, minus the current speed 0, over the 0.8 m/s^2 limit (clipped to 1)
    assert a[1].item() == pytest.approx(min(1.0, (1 - 10 / 45) / 0.8), abs=1e-5)


def test_follows_the_plan_around_a_wall_both_ways_within_the_limits():
    env = USVEnv([WALL, OPEN], batch_size=[2], direction="both", k_nearest=2, min_speed=0.2, max_steps=120)
    # boat 0 goes forward on WALL, boat 1 backward on OPEN
    td = env.rollout(120, PathFollowerPolicy.from_env(env), break_when_any_done=False, break_when_all_done=True)
    success, collision, steps = _first_outcomes(td)
    assert success.all() and not collision.any()
    assert td["action"].abs().max() <= 1.0
    dpsi = td["next", "heading_change"].abs().max().item()
    assert dpsi <= math.radians(20.0) + 1e-6  # the angular-velocity limit per 1 s step
    speed = td["next", "speed"]
    assert speed.min() >= 0.2 - 1e-6 and speed.max() <= 1.0 + 1e-6
    assert td["next", "position"][1, steps[1] - 1].tolist()[0] < 2.0  # boat 1 came back to x ~ 1


def test_plans_grow_the_obstacles_and_fall_back_where_a_passage_closes():
    gap = Scenario(size=(10.0, 10.0), start=(1.0, 5.0), goal=(9.0, 5.0), name="gap",
                   obstacles=(Rect(min=(4.0, 0.0), max=(6.0, 4.7)), Rect(min=(4.0, 5.3), max=(6.0, 10.0))))
    circle = Scenario(size=(10.0, 10.0), start=(1.0, 5.0), goal=(9.0, 5.0), name="c",
                      obstacles=(Circle(center=(5.0, 5.0), radius=1.0),))
    (gap_path, circle_path) = planned_paths([gap, circle], margin=0.4)
    assert gap_path[:, 1].min() == pytest.approx(5.0, abs=0.05)  # through the 0.6 m gap anyway
    # around the circle with the margin: every waypoint at least 1.4 m from its centre (minus polygon error)
    assert np.linalg.norm(circle_path[1:-1] - [5.0, 5.0], axis=1).min() >= 1.38


def test_demonstrator_succeeds_on_random_maps():
    maps = random_scenarios(12, seed=7, n_obstacles=(20, 40))
    env = USVEnv(maps, batch_size=[12], k_nearest=8, min_speed=0.2, max_steps=150)
    td = env.rollout(150, PathFollowerPolicy.from_env(env), break_when_any_done=False, break_when_all_done=True)
    success, _, _ = _first_outcomes(td)
    assert success.float().mean() >= 0.9


def test_noisy_expert_keeps_the_clean_label():
    torch.manual_seed(0)
    td = TensorDict({EXPERT_KEY: torch.full((1000, 2), 0.5)}, [1000])
    out = NoisyExpert(0.3)(td)
    assert torch.equal(out[EXPERT_KEY], torch.full((1000, 2), 0.5))
    assert out["action"].std().item() == pytest.approx(0.3, rel=0.1)
    assert out["action"].abs().max() <= 1.0
    with pytest.raises(ValueError, match="demo_noise"):
        NoisyExpert(-1.0)


def test_demonstrations_split_over_the_collectors_by_demo_split():
    envs = [USVEnv(OPEN, batch_size=[4], k_nearest=1), USVEnv(OPEN, batch_size=[4], k_nearest=1)]

    def frames(split):
        demos = Demonstrator(ImitationConfig(demo_frames=64, demo_split=split), envs)
        return [d.numel() for d in demos.demonstrations(envs, 64, ["observation", "action"])]

    assert frames(None) == [32, 32]  # equal shares: 8 steps of 4 boats each
    assert frames([1, 3]) == [16, 48]  # shares are normalised: a quarter and three quarters
    assert frames([0.5, 1.0]) == [20, 40]  # 64/3 = 21 and 2*64/3 = 42 frames, whole steps of 4 boats
    for bad in ([1.0], [1.0, -1.0], [0.0, 0.0], [float("nan"), 1.0]):
        # refused when the run is built, before any demonstration is sailed
        with pytest.raises(ValueError, match=r"algo.imitation.demo_split must be 2 shares >= 0 \(one per "
                                             r"collector: origin, goal\) with a positive sum, got "):
            Demonstrator(ImitationConfig(demo_frames=64, demo_split=bad), envs)


def test_pure_behaviour_cloning_loss_is_the_squared_action_error():
    from omegaconf import OmegaConf
    from torchrl.data import Bounded

    from usv_torchrl.agents import build_ddpg_agent

    env = USVEnv(OPEN, batch_size=[2], k_nearest=1)
    actor, _ = build_ddpg_agent(env.observation_dim, Bounded(-1.0, 1.0, shape=(2,)), actor_hidden=(8,),
                                critic_hidden=(8,))
    cfg = OmegaConf.structured(ImitationConfig(demo_noise=0.1, bc_weight=2.0, rl_weight=0.0))
    im = Imitation(cfg, [env], actor)
    obs = torch.randn(4, env.observation_dim)
    batch = TensorDict({"observation": obs, EXPERT_KEY: torch.zeros(4, 2)}, [4])
    pred = actor(TensorDict({"observation": obs}, [4]))["action"]
    loss = im.actor_loss(TensorDict({}, []), batch)
    assert loss.item() == pytest.approx(2.0 * pred.pow(2).sum(-1).mean().item(), rel=1e-6)


def test_cloning_weight_falls_linearly_to_zero_over_bc_decay_updates():
    from omegaconf import OmegaConf
    from torchrl.data import Bounded

    from usv_torchrl.agents import build_ddpg_agent
    from usv_torchrl.errors import ConfigError

    env = USVEnv(OPEN, batch_size=[2], k_nearest=1)
    actor, _ = build_ddpg_agent(env.observation_dim, Bounded(-1.0, 1.0, shape=(2,)), actor_hidden=(8,),
                                critic_hidden=(8,))
    constant = Imitation(OmegaConf.structured(ImitationConfig(bc_weight=2.0)), [env], actor)
    assert [constant.bc_weight(u) for u in (1, 10, 10_000)] == [2.0, 2.0, 2.0]
    decaying = Imitation(OmegaConf.structured(ImitationConfig(bc_weight=2.0, bc_decay_updates=4)), [env], actor)
    # updates 1..5: 2 * (1 - 0/4), 2 * (1 - 1/4), ... 0, and 0 from then on
    assert [decaying.bc_weight(u) for u in (1, 2, 3, 4, 5, 6, 100)] == [2.0, 1.5, 1.0, 0.5, 0.0, 0.0, 0.0]
    # bc_final_weight: the same line, from 2 down to the floor 0.4, which it keeps
    floored = Imitation(OmegaConf.structured(ImitationConfig(bc_weight=2.0, bc_decay_updates=4,
                                                             bc_final_weight=0.4)), [env], actor)
    assert [floored.bc_weight(u) for u in (1, 2, 3, 4, 5, 6, 100)] == pytest.approx([2.0, 1.6, 1.2, 0.8, 0.4, 0.4, 0.4])
    for bad in (-0.1, 2.5):
        with pytest.raises(ConfigError, match=rf"algo.imitation.bc_final_weight must be in \[0, bc_weight = 2.0\], "
                                              rf"got {bad}"):
            Imitation(OmegaConf.structured(ImitationConfig(bc_weight=2.0, bc_final_weight=bad)), [env], actor)
    obs = torch.randn(4, env.observation_dim)
    batch = TensorDict({"observation": obs, EXPERT_KEY: torch.zeros(4, 2)}, [4])
    assert decaying.actor_loss(TensorDict({}, []), batch, rl_weight=0.0, bc_weight=0.0).item() == 0.0
    for bad in (0, -3):
        with pytest.raises(ConfigError, match=rf"algo.imitation.bc_decay_updates must be a number of updates "
                                              rf"> 0 or null, got {bad}"):
            Imitation(OmegaConf.structured(ImitationConfig(bc_decay_updates=bad)), [env], actor)


def test_q_filter_clones_only_where_the_critic_prefers_the_expert():
    from omegaconf import OmegaConf
    from tensordict.nn import TensorDictModule
    from torchrl.data import Bounded

    from usv_torchrl.agents import build_ddpg_agent

    class MinusSteer(torch.nn.Module):  # Q(s, a) = -a_0: a smaller first action component is better
        def forward(self, observation, action):
            return -action[..., :1]

    critic = TensorDictModule(MinusSteer(), in_keys=["observation", "action"], out_keys=["state_action_value"])
    env = USVEnv(OPEN, batch_size=[2], k_nearest=1)
    actor, _ = build_ddpg_agent(env.observation_dim, Bounded(-1.0, 1.0, shape=(2,)), actor_hidden=(8,),
                                critic_hidden=(8,))
    cfg = OmegaConf.structured(ImitationConfig(bc_weight=2.0, rl_weight=0.0, q_filter=True))
    im = Imitation(cfg, [env], actor, critic)
    obs = torch.randn(4, env.observation_dim)
    pred = actor(TensorDict({"observation": obs}, [4]))["action"].detach()
    # the expert's first component is 0.5 below the actor's on samples 0-1 (Q higher: cloned),
    # 0.5 above on samples 2-3 (Q lower: left to the critic)
    expert = pred + torch.tensor([[-0.5, 0.0], [-0.5, 0.0], [0.5, 0.0], [0.5, 0.0]])
    batch = TensorDict({"observation": obs, EXPERT_KEY: expert}, [4])
    loss = im.actor_loss(TensorDict({}, []), batch)
    assert loss.item() == pytest.approx(2.0 * (0.25 + 0.25 + 0 + 0) / 4, rel=1e-5)  # mean over the whole batch
    assert im.last_bc_active == 0.5
    assert im.expert_preferred(obs, pred, expert).tolist() == [True, True, False, False]
    with pytest.raises(ValueError, match="algo.imitation.q_filter needs the critic"):
        Imitation(cfg, [env], actor)


def test_evaluate_runs_it_as_a_builtin_planner():
    from usv_torchrl.evaluate import evaluate_suite

    agg = evaluate_suite("path_follower", [WALL, OPEN]).aggregate
    assert agg["policy"] == "path_follower" and agg["maps"] == 2
    assert agg["success_rate"] == 1.0 and agg["collision_rate"] == 0.0
    assert 1.0 <= agg["median_path_ratio"] < 1.1
