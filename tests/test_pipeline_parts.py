"""The pieces of the training pipeline, one at a time: collectors, episode bookkeeping, greedy
evaluation, exploration noise over a run, and loading a trained actor back from its checkpoint."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule

import usv_torchrl.train as train_mod
from usv_torchrl.agents import get_noise_module
from usv_torchrl.config import env_options
from usv_torchrl.envs.rewards import REWARD_TERMS
from usv_torchrl.evaluate import load_actor
from usv_torchrl.evaluation.greedy import EVAL_KEYS, greedy_evaluation
from usv_torchrl.training.checkpoint import load_checkpoint, seed_everything
from usv_torchrl.training.episodes import EpisodeTracker
from usv_torchrl.training.factories import (
    load_config,
    load_scenario,
    make_collectors,
    make_ddpg_agent,
    make_environment,
    make_exploration,
)

from conftest import TINY_RUN

TINY = [*TINY_RUN, "episodes=10", "eval.interval_episodes=5", "logger=csv"]
STRAIGHT_DIAGONAL = math.hypot(19.0, 19.0)  # open_20x20: start (0, 0), goal (19, 19)


def _tiny_cfg(*extra: str):
    return load_config(overrides=TINY + list(extra))


# ------------------------------------------------------------------ collectors


def _pieces(cfg):
    seed_everything(int(cfg.seed))
    scenario = load_scenario(cfg)
    envs = [make_environment(cfg, scenario, direction=d) for d in ("forward", "backward")]
    actor, _ = make_ddpg_agent(cfg, envs[0])
    policy = make_exploration(cfg, actor, envs[0])
    collectors = make_collectors(cfg, policy, scenario, envs=envs)
    return scenario, actor, policy, collectors


def test_collectors_start_forward_boats_at_start_and_backward_boats_at_goal():
    cfg = _tiny_cfg("scenario=paper_20x20")
    scenario, _, policy, collectors = _pieces(cfg)
    assert len(collectors) == 2
    start, goal = torch.tensor(scenario.start), torch.tensor(scenario.goal)
    try:
        for coll, origin, direction in ((collectors[0], start, 0), (collectors[1], goal, 1)):
            batch = next(iter(coll))
            n, t = int(cfg.env.num_envs), int(cfg.env.steps_per_batch)
            assert batch.batch_size == torch.Size([n, t])
            assert (batch["direction"] == direction).all()
            assert (batch["next", "direction"] == direction).all()
            steps = batch["step_count"][..., 0]
            assert (steps[:, 0] == 0).all()
            fresh = steps == 0  # every boat that just (re)started sits on its origin
            pos = batch["position"][fresh]
            torch.testing.assert_close(pos, origin.expand_as(pos).to(pos.dtype))
            # The observation agrees: at rest, the far end of the map at the start-goal distance.
            obs = batch["observation"][fresh]
            assert (obs[:, 0] == 0).all() and (obs[:, 1] == 0).all()  # speed, angular velocity
            distance = float((goal - start).norm()) / float(cfg.env.obs_scale)
            torch.testing.assert_close(obs[:, 4], torch.full_like(obs[:, 4], distance))
    finally:
        for c in collectors:
            c.shutdown()


def test_make_collectors_without_backward_search_and_bad_count():
    cfg = _tiny_cfg("scenario=open_20x20", "algo.collectors=1")
    scenario = load_scenario(cfg)
    env = make_environment(cfg, scenario)
    actor, _ = make_ddpg_agent(cfg, env)
    policy = make_exploration(cfg, actor, env)
    collectors = make_collectors(cfg, policy, scenario)
    assert len(collectors) == 1
    batch = next(iter(collectors[0]))
    assert (batch["direction"] == 0).all()
    collectors[0].shutdown()
    with pytest.raises(ValueError, match="algo.collectors"):
        make_collectors(_tiny_cfg("scenario=open_20x20", "algo.collectors=3"), policy, scenario)


def test_both_collectors_act_with_the_one_shared_policy():
    # No warm-up and no noise: the collected actions are the actor's own.
    cfg = _tiny_cfg("scenario=open_20x20", "algo.warmup_frames=0", "algo.noise.scale=0", "algo.noise.floor=0")
    _, actor, policy, collectors = _pieces(cfg)
    assert collectors[0].policy is collectors[1].policy
    last_linear = [m for m in actor.modules() if isinstance(m, torch.nn.Linear)][-1]
    iters = [iter(c) for c in collectors]
    try:
        for pre_tanh in ((0.3, 0.8), (-0.5, 0.1)):
            # "An update to the actor": one in-place change of its parameters.
            with torch.no_grad():
                last_linear.weight.zero_()
                last_linear.bias.copy_(torch.tensor(pre_tanh))
            expected = torch.tanh(torch.tensor(pre_tanh))
            for it in iters:
                action = next(it)["action"]
                torch.testing.assert_close(action, expected.expand_as(action))
    finally:
        for c in collectors:
            c.shutdown()


# ------------------------------------------------------------------ episode bookkeeping


def _batch(direction: int, reward, done, success, collision, steps) -> TensorDict:
    """A hand-built [N, T] collector batch; reward term k is ``(k + 1) * reward``."""
    reward = torch.tensor(reward, dtype=torch.float32).unsqueeze(-1)
    n, t = reward.shape[:2]
    flag = lambda x: torch.tensor(x, dtype=torch.bool).unsqueeze(-1)  # noqa: E731
    terms = {k: reward * (j + 1) for j, k in enumerate(REWARD_TERMS)}
    return TensorDict(
        {
            "direction": torch.full((n, t, 1), direction, dtype=torch.long),
            "next": {
                "reward": reward,
                "done": flag(done),
                "success": flag(success),
                "collision": flag(collision),
                "step_count": torch.tensor(steps, dtype=torch.long).unsqueeze(-1),
                "reward_terms": terms,
            },
        },
        batch_size=[n, t],
    )


def test_episode_tracker_sums_episodes_across_batches():
    tracker = EpisodeTracker(2)
    # Boat 0: a 2-step episode that reaches the goal, then one running over into batch 2.
    # Boat 1: one 5-step episode spanning both batches, ending in a collision.
    b1 = _batch(
        1,
        reward=[[1.0, 2.0, 4.0], [0.5, 0.5, 0.5]],
        done=[[False, True, False], [False, False, False]],
        success=[[False, True, False], [False, False, False]],
        collision=[[False, False, False], [False, False, False]],
        steps=[[1, 2, 1], [1, 2, 3]],
    )
    rows = tracker.update(b1)
    assert len(rows) == 1
    r = rows[0]
    assert r["direction"] == "backward" and r["steps"] == 2 and r["success"] and not r["collision"]
    assert r["return"] == pytest.approx(3.0)
    for j, k in enumerate(REWARD_TERMS):
        assert r[f"term_{k}"] == pytest.approx(3.0 * (j + 1))

    b2 = _batch(
        1,
        reward=[[8.0, -1.0], [0.25, -5.0]],
        done=[[True, False], [False, True]],
        success=[[False, False], [False, False]],
        collision=[[True, False], [False, True]],
        steps=[[2, 1], [4, 5]],
    )
    rows = tracker.update(b2)
    assert [(r["steps"], r["collision"], r["success"]) for r in rows] == [(2, True, False), (5, True, False)]
    assert rows[0]["return"] == pytest.approx(4.0 + 8.0)
    assert rows[1]["return"] == pytest.approx(0.5 * 3 + 0.25 - 5.0)
    for j, k in enumerate(REWARD_TERMS):
        assert rows[0][f"term_{k}"] == pytest.approx(12.0 * (j + 1))
        assert rows[1][f"term_{k}"] == pytest.approx(-3.25 * (j + 1))
    assert {r["direction"] for r in rows} == {"backward"}
    # Boat 0's third episode is still running: only its first step is in the sums.
    assert float(tracker.state_dict()["returns"][0]) == pytest.approx(-1.0)
    assert float(tracker.state_dict()["returns"][1]) == pytest.approx(0.0)


def test_episode_tracker_state_round_trip():
    a = EpisodeTracker(2)
    a.update(_batch(0, [[1.0, 2.0], [3.0, 4.0]], [[False, False]] * 2, [[False, False]] * 2,
                    [[False, False]] * 2, [[1, 2], [1, 2]]))
    b = EpisodeTracker(2)
    b.load_state_dict(a.state_dict())
    finish = _batch(0, [[1.0], [1.0]], [[True], [True]], [[True], [False]], [[False], [True]], [[3], [3]])
    assert a.update(finish.clone()) == b.update(finish.clone())


# ------------------------------------------------------------------ greedy evaluation


class _Straight(torch.nn.Module):
    """Full throttle, no steering: action (0, 1) whatever the observation."""

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return torch.tensor([0.0, 1.0]).expand(*observation.shape[:-1], 2).clone()


def _straight_actor() -> TensorDictModule:
    return TensorDictModule(_Straight(), in_keys=["observation"], out_keys=["action"])


def _eval_options(cfg) -> dict:
    return env_options(cfg.env) | {"shaping_gamma": float(cfg.algo.gamma)}


def test_greedy_straight_line_on_open_water():
    cfg = load_config(overrides=["scenario=open_20x20"])
    scenario = load_scenario(cfg)
    result = greedy_evaluation(_straight_actor(), scenario, _eval_options(cfg), cfg.eval.meet_radius)
    m = result.metrics
    assert set(EVAL_KEYS) <= set(m)
    assert m["success"] is True
    assert m["mode"] in ("joined", "forward")
    assert result.forward_outcome == "success" and result.backward_outcome == "success"
    assert m["reference_length"] == pytest.approx(STRAIGHT_DIAGONAL, abs=1e-3)
    assert m["path_length"] == pytest.approx(STRAIGHT_DIAGONAL, abs=0.1)
    assert m["path_ratio"] == pytest.approx(1.0, abs=0.005)
    assert m["max_heading_change_deg"] == pytest.approx(0.0, abs=1e-3)
    # The forward boat runs from the start to the goal disk.
    assert result.forward[0].tolist() == [0.0, 0.0]
    assert math.dist(result.forward[-1], scenario.goal) <= scenario.goal_radius + 1e-4


def test_greedy_straight_line_hits_the_paper_map_obstacles():
    cfg = load_config(overrides=["scenario=paper_20x20"])
    scenario = load_scenario(cfg)
    result = greedy_evaluation(_straight_actor(), scenario, _eval_options(cfg), cfg.eval.meet_radius)
    m = result.metrics
    assert set(EVAL_KEYS) <= set(m)
    assert result.forward_outcome == "collision" and result.backward_outcome == "collision"
    assert m["success"] is False and m["mode"] == "failed"
    assert m["path_length"] is None and m["path_ratio"] is None
    assert m["reference_length"] > STRAIGHT_DIAGONAL


# ------------------------------------------------------------------ a short run: noise and checkpointed actor


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """One tiny training run on open water, with the actor its evaluations sailed captured (the
    target actor: ``algo.eval_actor``'s default)."""
    run_dir = tmp_path_factory.mktemp("parts_run")
    captured = {}
    real = train_mod.make_algorithm

    def spy(*args, **kwargs):
        captured["algorithm"] = real(*args, **kwargs)
        return captured["algorithm"]

    mp = pytest.MonkeyPatch()
    mp.setattr(train_mod, "make_algorithm", spy)
    try:
        final = train_mod.train(_tiny_cfg("scenario=open_20x20", f"run_dir={run_dir}"))
    finally:
        mp.undo()
    algorithm = captured["algorithm"]
    assert algorithm.evaluated_actor is not algorithm.actor
    return run_dir, final, algorithm.evaluated_actor


@pytest.mark.e2e
def test_noise_sigma_decays_over_training(tiny_run):
    run_dir, _, _ = tiny_run
    cfg = _tiny_cfg("scenario=open_20x20")
    env = make_environment(cfg, load_scenario(cfg))
    fresh = get_noise_module(make_exploration(cfg, make_ddpg_agent(cfg, env)[0], env)).state_dict()
    saved = load_checkpoint(run_dir)["algorithm"]["noise"]
    assert int(saved["step_count"]) > int(fresh["step_count"]) == 0
    assert float(saved["sigma"].reshape(-1)[0]) < float(fresh["sigma"].reshape(-1)[0]) == pytest.approx(0.5)
    # TorchRL's CSVLogger writes "step,value" lines.
    lines = (run_dir / "logs" / "scalars" / "train" / "exploration.csv").read_text().split()
    logged = [float(line.split(",")[1]) for line in lines]
    assert len(logged) >= 2
    assert all(b <= a for a, b in zip(logged, logged[1:]))
    assert logged[-1] < logged[0]


@pytest.mark.e2e
def test_load_actor_reproduces_the_trained_actor(tiny_run):
    run_dir, final, trained = tiny_run
    actor, state = load_actor(run_dir)
    obs = torch.randn(64, int(state["observation_dim"]), generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        a = actor(TensorDict({"observation": obs}, batch_size=[64]))["action"]
        b = trained(TensorDict({"observation": obs}, batch_size=[64]))["action"]
    torch.testing.assert_close(a, b, rtol=0, atol=0)
    assert a.abs().max() <= 1.0 and a.std() > 0  # a real (trained) network, not a constant
    # And its greedy rollout is the run's final evaluation.
    from usv_torchrl.evaluate import evaluate_checkpoint

    again = evaluate_checkpoint(run_dir)
    for k in EVAL_KEYS + ("steps", "forward_outcome", "backward_outcome"):
        assert again[k] == final[k], k
