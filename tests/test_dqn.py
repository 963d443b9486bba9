"""The DQN baseline (``algo=dqn``): preset, discretized policies, epsilon schedule, learning, checkpoints."""

import json

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from usv_torchrl.algorithms import make_algorithm
from usv_torchrl.algorithms.dqn import ACTION_INDEX, DQNAlgorithm, action_grid
from usv_torchrl.train import train
from usv_torchrl.training.factories import load_config, load_scenario, make_environment

from conftest import TINY_RUN_NO_DEMOS as TINY_RUN

# DQN has no actor network: its schema has no algo.actor_hidden.
TINY = [*(o for o in TINY_RUN if not o.startswith("algo.actor_hidden=")),
        "episodes=8", "eval.interval_episodes=4", "logger=none"]
SMALL = ["algo=dqn", "env.num_envs=4", "algo.batch_size=16", "algo.critic_hidden=[32,32]", "threads=1"]


def _algorithm(overrides=()):
    cfg = load_config(overrides=[*SMALL, *overrides])
    env = make_environment(cfg, load_scenario(cfg))
    env.set_seed(0)
    torch.manual_seed(0)
    return cfg, env, make_algorithm(cfg, [env])


def test_preset_composes():
    cfg = load_config(overrides=["algo=dqn"])
    assert cfg.algo.name == "dqn" and cfg.algo.family == "dqn" and cfg.algo.label == "DQN"
    assert cfg.env.reward == "sparse"
    assert cfg.env.k_nearest is None
    assert cfg.algo.collectors == 1
    assert cfg.algo.per.alpha == 0.0
    base = load_config()
    for key in ("critic_hidden", "gamma", "tau", "batch_size"):
        assert cfg.algo[key] == base.algo[key], key
    # DQN's own schema: no actor, no action noise, no other family's blocks.
    for key in ("actor_hidden", "noise", "cper", "td3", "imitation", "residual"):
        assert key not in cfg.algo, key


def test_policy_actions_are_grid_points_in_bounds():
    cfg, env, algo = _algorithm()
    assert isinstance(algo, DQNAlgorithm)
    grid = action_grid(cfg.algo.dqn.steering_levels, cfg.algo.dqn.throttle_levels)
    assert grid.shape == (cfg.algo.dqn.steering_levels * cfg.algo.dqn.throttle_levels, 2)
    rollout = env.rollout(20, algo.policy, break_when_any_done=False)
    action = rollout["action"].reshape(-1, 2)
    assert (action.abs() <= 1.0).all()
    index = rollout[ACTION_INDEX].reshape(-1, grid.shape[0])
    assert (index.sum(-1) == 1).all()
    assert torch.equal(action, grid[index.argmax(-1)])  # exactly the chosen grid point
    # epsilon = 1 at the start: the choices are spread over the grid
    assert index.argmax(-1).unique().numel() > 1


def test_greedy_actor_is_argmax_q():
    cfg, env, algo = _algorithm()
    obs = torch.randn(64, env.observation_dim)
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        out = algo.actor(TensorDict({"observation": obs}, batch_size=[64]))
        q = algo.qnet[0].module(obs)
        policy_out = algo.policy(TensorDict({"observation": obs}, batch_size=[64]))
    grid = algo.to_action.module.table
    assert torch.equal(out[ACTION_INDEX].argmax(-1), q.argmax(-1))
    assert torch.equal(out["action"], grid[q.argmax(-1)])
    # the exploration policy is greedy too outside RANDOM exploration mode (epsilon = 1 here)
    assert torch.equal(policy_out["action"], out["action"])


def test_epsilon_anneals_linearly():
    cfg, _, algo = _algorithm(["algo.dqn.eps_decay_steps=100", "algo.dqn.eps_end=0.1"])
    assert algo.exploration_scale() == pytest.approx(1.0)
    algo.exploration_step(25)
    assert algo.exploration_scale() == pytest.approx(1.0 - 0.9 * 0.25, abs=1e-5)
    algo.exploration_step(25)
    assert algo.exploration_scale() == pytest.approx(0.55, abs=1e-5)
    algo.exploration_step(50)
    assert algo.exploration_scale() == pytest.approx(0.1, abs=1e-5)
    algo.exploration_step(50)
    assert algo.exploration_scale() == pytest.approx(0.1, abs=1e-5)


def test_store_labels_random_warmup_actions_with_their_grid_point():
    _, env, algo = _algorithm()
    rollout = env.rollout(4, break_when_any_done=False)  # env.rand_action, as the collector's warm-up
    assert ACTION_INDEX not in rollout.keys()
    algo.store([rollout])
    data = algo.buffer[: len(algo.buffer)]
    grid = algo.to_action.module.table
    assert torch.equal(data["action"], grid[data[ACTION_INDEX].argmax(-1)])
    d = (rollout["action"].reshape(-1, 1, 2) - grid).pow(2).sum(-1)
    assert torch.equal(data[ACTION_INDEX].argmax(-1), d.argmin(-1))


def test_updates_reduce_td_loss_on_a_fixed_batch():
    _, env, algo = _algorithm(["algo.dqn.lr=1e-2", "algo.tau=0.001"])
    n = 64
    g = torch.Generator().manual_seed(0)
    k = algo.to_action.module.table.shape[0]
    batch = TensorDict({
        "observation": torch.randn(n, env.observation_dim, generator=g),
        ACTION_INDEX: torch.nn.functional.one_hot(torch.randint(k, (n,), generator=g), k),
        "next": TensorDict({
            "observation": torch.randn(n, env.observation_dim, generator=g),
            "reward": torch.randn(n, 1, generator=g),
            "done": torch.zeros(n, 1, dtype=torch.bool),
            "terminated": torch.zeros(n, 1, dtype=torch.bool),
        }, batch_size=[n]),
    }, batch_size=[n])
    before = algo.actor(batch.select("observation").clone())["action_value"].detach().clone()
    losses = [algo.update_on(batch.clone())["loss_value"] for _ in range(30)]
    assert losses[-1] < 0.5 * losses[0]
    after = algo.actor(batch.select("observation").clone())["action_value"].detach()
    assert not torch.allclose(before, after)  # the actor shares the trained Q network


@pytest.mark.e2e
def test_tiny_training_run_and_checkpoint_roundtrip(tmp_path):
    from usv_torchrl.evaluate import load_actor

    cfg = load_config(overrides=["algo=dqn", f"run_dir={tmp_path}", *TINY])
    result = train(cfg)
    assert result["algo"] == "dqn"
    assert result["updates"] > 0
    json.dumps(result)
    ckpt = tmp_path / "checkpoints" / "last.pt"
    assert ckpt.exists()
    header = (tmp_path / "episodes.csv").read_text().splitlines()[0].split(",")
    lines = (tmp_path / "episodes.csv").read_text().splitlines()[1:]
    rows = [dict(zip(header, line.split(","))) for line in lines]
    assert {float(r["return"]) for r in rows} <= {5.0, -2.0, 0.0}  # sparse reward

    actor, state = load_actor(ckpt)
    assert state["config"]["algo"]["family"] == "dqn"
    # the same weights in a freshly built algorithm (load_state_dict, as resume does)
    env = make_environment(cfg, load_scenario(cfg))
    trained = make_algorithm(cfg, [env])
    trained.load_state_dict(state["algorithm"])
    assert trained.exploration_scale() == pytest.approx(float(state["algorithm"]["egreedy"]["eps"]))
    obs = torch.randn(32, int(state["observation_dim"]))
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        a = actor(TensorDict({"observation": obs}, batch_size=[32]))["action"]
        b = trained.actor(TensorDict({"observation": obs}, batch_size=[32]))["action"]
    assert torch.equal(a, b)
    grid = trained.to_action.module.table
    assert ((a.unsqueeze(1) - grid).abs().sum(-1) == 0).any(-1).all()
