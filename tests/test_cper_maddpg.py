"""algo=cper_maddpg: the reconstructed CPER-MADDPG baseline (two agents, centralized critics, CPER)."""

import pytest
import torch
from tensordict import TensorDict

from usv_torchrl.algorithms import algorithm_class, make_algorithm
from usv_torchrl.algorithms.cper_maddpg import (
    AGENTS,
    CPERMADDPGAlgorithm,
    cper_priority,
    joint_transitions,
    recency,
)
from usv_torchrl.training.factories import load_config, load_scenario, make_environment

from conftest import TINY_RUN_NO_DEMOS as TINY_RUN

TINY = [*TINY_RUN, "episodes=8", "eval.interval_episodes=4", "logger=none"]


def _algorithm(*overrides):
    cfg = load_config(overrides=["algo=cper_maddpg", *TINY, *overrides])
    scenario = load_scenario(cfg)
    envs = [make_environment(cfg, scenario, direction=d) for d in ("forward", "backward")]
    return make_algorithm(cfg, envs), envs


def _batch(n, t, obs_dim, offset, direction):
    """A synthetic collector batch whose entries encode (boat k, step t): value = offset + 100k + t."""
    code = offset + 100.0 * torch.arange(n)[:, None] + torch.arange(t)[None, :]  # [N, T]
    return TensorDict({
        "observation": code[..., None].expand(n, t, obs_dim).clone(),
        "action": code[..., None].expand(n, t, 2).clone(),
        "direction": torch.full((n, t, 1), direction, dtype=torch.long),
        "next": {
            "observation": (code + 0.5)[..., None].expand(n, t, obs_dim).clone(),
            "reward": code[..., None].clone(),
            "done": (code[..., None] % 3 == 0),
            "terminated": (code[..., None] % 3 == 0),
        },
    }, batch_size=[n, t])


def test_config_composes():
    cfg = load_config(overrides=["algo=cper_maddpg"])
    assert cfg.algo.name == "cper_maddpg" and cfg.algo.family == "cper_maddpg"
    assert cfg.algo.label == "CPER-MADDPG (reconstructed)" and cfg.algo.collectors == 2
    assert cfg.algo.cper.recent_fraction == pytest.approx(0.25)
    assert cfg.env.reward == "paper"
    base = load_config()
    for key in ("actor_hidden", "critic_hidden", "actor_lr", "critic_lr", "gamma", "tau", "batch_size"):
        assert cfg.algo[key] == base.algo[key], key
    assert algorithm_class("cper_maddpg") is CPERMADDPGAlgorithm


def test_needs_two_collectors():
    cfg = load_config(overrides=["algo=cper_maddpg", "algo.collectors=1", *TINY])
    env = make_environment(cfg, load_scenario(cfg), direction="forward")
    with pytest.raises(ValueError, match="algo.collectors"):
        make_algorithm(cfg, [env])


def test_directional_actor_uses_each_agents_actor():
    algo, envs = _algorithm()
    obs = torch.randn(6, envs[0].observation_dim)
    direction = torch.tensor([0, 1, 0, 1, 1, 0])[:, None]
    td = TensorDict({"observation": obs, "direction": direction}, batch_size=[6])
    before = algo.actor(td.clone()).get("action")
    with torch.no_grad():
        for p in algo.actors["backward"].parameters():
            p.add_(0.5 * torch.randn_like(p))
    after = algo.actor(td.clone()).get("action")
    fwd = direction[:, 0] == 0
    assert torch.equal(before[fwd], after[fwd])
    assert (before[~fwd] - after[~fwd]).abs().min() > 0
    # each row is exactly its own agent's action
    own = algo.actors["forward"](TensorDict({"observation": obs}, [6])).get("action")
    assert torch.equal(after[fwd], own[fwd])


def test_joint_transitions_pair_the_same_boat_and_step():
    n, t, d = 3, 4, 5
    joint = joint_transitions(_batch(n, t, d, 0.0, 0), _batch(n, t, d, 1000.0, 1))
    assert joint.shape == (n * t,)
    for k in range(n):
        for s in range(t):
            row = joint[k * t + s]
            code = 100.0 * k + s
            assert float(row["forward", "observation"][0]) == code
            assert float(row["backward", "observation"][0]) == 1000.0 + code
            assert float(row["backward", "action"][1]) == 1000.0 + code
            assert float(row["next", "forward", "observation"][0]) == code + 0.5
            assert float(row["next", "backward", "reward"][0]) == 1000.0 + code
            # each agent keeps its own terminated flag
            assert bool(row["next", "forward", "terminated"]) == (code % 3 == 0)
            assert bool(row["next", "backward", "terminated"]) == ((1000.0 + code) % 3 == 0)
    with pytest.raises(ValueError, match="same"):
        joint_transitions(_batch(3, 4, d, 0.0, 0), _batch(2, 4, d, 0.0, 1))


def test_priority_formula_on_hand_made_numbers():
    rec = recency(torch.tensor([9, 4, 0]), newest_id=9, size=10)  # newest, middle, oldest
    assert torch.allclose(rec, torch.tensor([1.0, 1.0 - 5 / 9, 0.0]))
    p = cper_priority(torch.tensor([2.0, 0.0, 1.0]), torch.tensor([10.0, 0.5, 0.0]), rec, 1.0, 0.5, 0.5)
    assert torch.allclose(p, torch.tensor([2.0 + 5.0 + 0.5, 0.25 + 0.5 * (1 - 5 / 9), 1.0]))


def test_store_writes_the_formula_and_batches_hold_the_newest():
    algo, envs = _algorithm("algo.batch_size=16", "algo.cper.recent_fraction=0.25")
    d = envs[0].observation_dim
    algo.store([_batch(2, 4, d, 0.0, 0), _batch(2, 4, d, 1000.0, 1)])
    # new items: td part = max |delta| so far (1.0), reward = mean |r| of the two boats, recency
    sampler = algo.buffer.sampler
    code = (100.0 * torch.arange(2)[:, None] + torch.arange(4)[None, :]).reshape(-1)
    r_abs = (code + (1000.0 + code)) / 2
    rec = torch.arange(8) / 7.0
    expect = (1.0 * 1.0 + 0.5 * r_abs + 0.5 * rec + sampler._eps) ** sampler._alpha
    got = torch.as_tensor([sampler._sum_tree[i] for i in range(8)])
    assert torch.allclose(got, expect.to(got.dtype), rtol=1e-4)
    for step in range(1, 4):
        algo.store([_batch(2, 4, d, 10.0 * step, 0), _batch(2, 4, d, 1000.0 + 10 * step, 1)])
        newest = set(range(algo._inserted - algo.n_recent, algo._inserted))
        for _ in range(3):
            batch = algo.sample()
            assert batch.shape == (16,)
            assert newest <= set(batch.get("step_id").tolist())
    assert algo.ready()
    before = {a: [p.detach().clone() for p in algo.actors[a].parameters()] for a in AGENTS}
    target_before = algo.loss.target_critic_forward_params.clone()
    metrics = algo.update(0.5)
    assert all(torch.isfinite(torch.tensor(v)) for v in metrics.values())
    for a in AGENTS:  # the loss trains the very actors the collectors' policy runs
        assert any(not torch.equal(p0, p) for p0, p in zip(before[a], algo.actors[a].parameters())), a
    changed = (target_before - algo.loss.target_critic_forward_params).abs().apply(lambda x: x.max())
    assert any(float(v) > 0 for v in changed.values(True, True))  # SoftUpdate moved the target


def test_central_critic_sees_the_other_agents_action():
    algo, envs = _algorithm()
    d = envs[0].observation_dim
    td = TensorDict({
        a: {"observation": torch.randn(8, d), "action": torch.rand(8, 2) * 2 - 1} for a in AGENTS
    }, batch_size=[8])
    td["backward", "action"].requires_grad_(True)
    q_f = algo.critics["forward"](td).get(("forward", "state_action_value"))
    (grad,) = torch.autograd.grad(q_f.sum(), td["backward", "action"])
    assert grad.abs().sum() > 0


@pytest.mark.e2e
def test_tiny_training_run_and_reload(tmp_path):
    from usv_torchrl.evaluate import load_actor
    from usv_torchrl.train import train

    cfg = load_config(overrides=["algo=cper_maddpg", f"run_dir={tmp_path}", *TINY])
    result = train(cfg)
    assert result["algo"] == "cper_maddpg" and result["updates"] > 0
    assert (tmp_path / "checkpoints" / "last.pt").exists()
    actor, state = load_actor(tmp_path)
    algo, envs = _algorithm()
    algo.load_state_dict(state["algorithm"])
    obs = torch.randn(4, envs[0].observation_dim)
    td = TensorDict({"observation": obs, "direction": torch.tensor([[0], [1], [0], [1]])}, [4])
    with torch.no_grad():
        a1 = actor(td.clone()).get("action")
        a2 = algo.actor(td.clone()).get("action")
    assert torch.allclose(a1, a2)
    # the trained actors differ from each other (two agents, not one shared network)
    backward = algo.actors["backward"](TensorDict({"observation": obs[0::2]}, [2]))["action"]
    assert not torch.allclose(a1[0::2], backward)


def test_an_exported_directional_actor_is_split_into_the_two_agents_actors():
    algo, _ = _algorithm()
    state = CPERMADDPGAlgorithm.algorithm_state_from_actor(algo.actor.state_dict())
    assert set(state) == {f"actor_{agent}" for agent in AGENTS}
    for agent in AGENTS:
        own = algo.actors[agent].state_dict()
        assert state[f"actor_{agent}"].keys() == own.keys()
        assert all(torch.equal(state[f"actor_{agent}"][k], v) for k, v in own.items())
    again = CPERMADDPGAlgorithm.algorithm_state_from_actor(state)  # already in the checkpoint layout
    assert again.keys() == state.keys() and all(again[k] is state[k] for k in state)
