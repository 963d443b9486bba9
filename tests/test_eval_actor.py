"""``algo.eval_actor``: the greedy evaluations sail the online actor or its Polyak average (target).

With ``target`` (the DDPG-family default) the evaluated actor holds the loss module's target actor
tensors themselves, so it follows every soft update and a checkpoint load; checkpoints carry it as
``evaluated_actor``, and ``evaluate`` and ``export`` read that one. With ``online`` (``ddpg``, the
generalists, and every config saved before the key existed) it is the online actor itself.
"""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from usv_torchrl.algorithms import make_algorithm
from usv_torchrl.errors import ConfigError
from usv_torchrl.training.factories import load_config, load_scenario, make_environment

from conftest import TINY_RUN


def _algorithm(*overrides: str):
    cfg = load_config(overrides=[*TINY_RUN, *overrides])
    scenario = load_scenario(cfg)
    algorithm = make_algorithm(cfg, [make_environment(cfg, scenario, direction=d) for d in ("forward", "backward")])
    while not algorithm.ready():
        algorithm.store([env.rollout(8, break_when_any_done=False) for env in algorithm.envs])
    return algorithm


def _weights(module) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


def _target_weights(algorithm) -> dict[str, torch.Tensor]:
    """The target actor's parameters under the actor's own parameter names."""
    flat = dict(algorithm.loss.target_actor_network_params.flatten_keys(".").items())
    return {name: flat[name].detach().clone() for name, _ in algorithm.actor.named_parameters()}


def _outputs(actor, observation) -> torch.Tensor:
    with torch.no_grad():
        return actor(observation.clone()).get("action")


@pytest.mark.parametrize("family", ["ddpg", "td3"])
def test_the_target_actor_is_evaluated_and_follows_the_soft_updates(family):
    algorithm = _algorithm(f"algo.family={family}", "algo.tau=0.5")  # eval_actor: target, the default
    evaluated = algorithm.evaluated_actor
    assert evaluated is not algorithm.actor and algorithm.evaluated_actor is evaluated  # built once
    sample = algorithm.buffer.sample().select("observation")
    assert torch.equal(_outputs(evaluated, sample), _outputs(algorithm.actor, sample))  # targets start equal
    for _ in range(4):
        algorithm.update(0.5)
    target = _target_weights(algorithm)
    mine = dict(evaluated.named_parameters())
    assert all(torch.equal(mine[k], v) for k, v in target.items())
    online = dict(algorithm.actor.named_parameters())
    assert any(not torch.equal(online[k], v) for k, v in target.items())  # tau 0.5: the average lags
    assert not torch.equal(_outputs(evaluated, sample), _outputs(algorithm.actor, sample))
    # the online actor, the one the collectors explore with, is not the evaluated one
    assert algorithm.direction_policy(0)[0] is algorithm.actor


def test_explore_actor_target_has_the_collectors_sail_the_evaluated_actor_with_their_own_noise():
    algorithm = _algorithm("algo.explore_actor=target", "algo.tau=0.5")
    for i in (0, 1):
        policy = algorithm.direction_policy(i)
        assert policy[0] is algorithm.evaluated_actor and policy[1] is algorithm.noises[i]
        assert algorithm.collector_policy(i)[0] is algorithm.evaluated_actor
    with pytest.raises(ConfigError, match=r"^algo.explore_actor: expected one of \['online', 'target'\], got 'slow'$"):
        _algorithm("algo.explore_actor=slow")


def test_online_evaluates_the_online_actor_and_checkpoints_as_before():
    algorithm = _algorithm("algo.eval_actor=online")
    assert algorithm.evaluated_actor is algorithm.actor
    assert "evaluated_actor" not in algorithm.state_dict()


@pytest.mark.parametrize("preset, evaluated", [("improved_ddpg", "target"), ("td3", "target"),
                                               ("improved_ddpg_paper", "target"), ("ddpg", "online"),
                                               ("generalist", "online")])
def test_the_presets_evaluated_actor(preset, evaluated):
    from usv_torchrl.algorithms import algorithm_class

    cfg = load_config(overrides=[f"algo={preset}"])
    assert algorithm_class(cfg.algo.family).config_class.from_dict(cfg.algo).eval_actor == evaluated


def test_a_config_saved_before_the_option_existed_evaluates_the_online_actor():
    from omegaconf import OmegaConf

    from usv_torchrl.algorithms.ddpg import DDPGAlgoConfig

    saved = OmegaConf.to_container(load_config(overrides=["algo=improved_ddpg"]).algo, resolve=True)
    assert saved.pop("eval_actor") == "target"
    assert DDPGAlgoConfig.from_dict(saved).eval_actor == "online"


def test_a_resumed_algorithm_evaluates_the_checkpoints_target_actor():
    algorithm = _algorithm("algo.eval_actor=target", "algo.tau=0.5")
    for _ in range(3):
        algorithm.update(0.5)
    state = algorithm.state_dict()
    target = _target_weights(algorithm)
    assert all(torch.equal(v, state["evaluated_actor"][k]) for k, v in target.items())
    resumed = _algorithm("algo.eval_actor=target", "algo.tau=0.5")
    evaluated = resumed.evaluated_actor  # bound before the load: the load writes the bound tensors
    resumed.load_state_dict(state)
    assert all(torch.equal(v, _weights(evaluated)[k]) for k, v in state["evaluated_actor"].items())


@pytest.mark.e2e
def test_a_run_evaluates_checkpoints_and_exports_the_target_actor(tmp_path, monkeypatch):
    import usv_torchrl.train as train_mod
    from usv_torchrl.evaluate import load_actor
    from usv_torchrl.training.checkpoint import export_actor, load_checkpoint

    sailed = []  # the weights of the actor each greedy evaluation was handed
    original = train_mod.PeriodicEvaluation.__call__
    monkeypatch.setattr(train_mod.PeriodicEvaluation, "__call__",
                        lambda self, actor: (sailed.append(_weights(actor)), original(self, actor))[1])
    cfg = load_config(overrides=[*TINY_RUN, "episodes=8", "eval.interval_episodes=4", "algo.eval_actor=target",
                                 "algo.tau=0.5", f"run_dir={tmp_path}"])
    train_mod.train(cfg)
    state = load_checkpoint(tmp_path / "checkpoints" / "last.pt")["algorithm"]
    evaluated, online = state["evaluated_actor"], state["actor"]
    assert any(not torch.equal(evaluated[k], online[k]) for k in online)
    assert len(sailed) >= 2 and all(torch.equal(v, evaluated[k]) for k, v in sailed[-1].items())  # the final one
    observation = torch.randn(16, int(load_checkpoint(tmp_path / "checkpoints" / "last.pt")["observation_dim"]))
    actor, _ = load_actor(tmp_path)
    exported, _ = load_actor(export_actor(tmp_path / "checkpoints" / "last.pt", tmp_path / "actor.pt"))
    assert all(torch.equal(v, evaluated[k]) for k, v in actor.state_dict().items())
    assert all(torch.equal(v, evaluated[k]) for k, v in exported.state_dict().items())
    with torch.no_grad():
        td = actor(TensorDict({"observation": observation}, [16])).get("action")
        assert torch.equal(td, exported(TensorDict({"observation": observation}, [16])).get("action"))


def test_eval_actor_errors_name_the_field():
    with pytest.raises(ConfigError, match=r"algo\.eval_actor: expected one of \['online', 'target'\], got 'ema'"):
        _algorithm("algo.eval_actor=ema")
