"""``algo.noise.arrived_scale``: each search direction's noise scaled while its greedy boat arrives.

The noise modules' gain (``ScheduledGaussianNoise.set_gain``), one module per direction on the
shared actor, the gain following the latest periodic evaluation, checkpoints (old ones without a
gain too), the errors, and the training loop handing every periodic evaluation to the algorithm.
"""

from __future__ import annotations

import math

import pytest
import torch
from torchrl.data import Bounded

from usv_torchrl.agents import build_ddpg_agent, build_exploration_policy
from usv_torchrl.algorithms import make_algorithm
from usv_torchrl.errors import ConfigError
from usv_torchrl.training.factories import load_config, load_scenario, make_environment

from conftest import TINY_RUN, TINY_RUN_NO_DEMOS

SPEC = Bounded(-1, 1, (2,))
SUCCESS, MISSED = {"forward_outcome": "success", "backward_outcome": "collision"}, {}


def _noise(scale=0.5, floor=0.1, decay=100.0):
    actor, _ = build_ddpg_agent(6, SPEC, actor_hidden=(8,), critic_hidden=(8,))
    return build_exploration_policy(actor, SPEC, "inverse_step", scale=scale, floor=floor, decay_steps=decay)[-1]


def test_gain_scales_the_schedule_and_survives_steps_and_state_dicts():
    noise = _noise()
    noise.step(300)
    assert noise.sigma.item() == pytest.approx(0.5 * math.sqrt(100 / 400), rel=1e-6)  # 0.25
    noise.set_gain(0.5)
    assert noise.sigma.item() == pytest.approx(0.125, rel=1e-6)
    noise.step(500)  # the gain stays: 0.5 * sqrt(100 / 900) = 1/6, halved
    assert noise.sigma.item() == pytest.approx(0.5 / 6, rel=1e-6)
    restored = _noise()
    restored.load_state_dict(noise.state_dict())
    assert float(restored.gain) == 0.5 and int(restored.step_count) == 800
    restored.step(0)
    assert restored.sigma.item() == pytest.approx(noise.sigma.item())
    noise.set_gain(1.0)
    assert noise.sigma.item() == pytest.approx(1 / 6, rel=1e-6)
    noise.step(100_000)
    noise.set_gain(0.5)  # a factor on sigma after the floor: below it
    assert noise.sigma.item() == pytest.approx(0.05, rel=1e-6)
    with pytest.raises(ValueError, match="gain >= 0"):
        noise.set_gain(-1.0)


def test_a_state_dict_from_before_the_gain_loads_with_gain_one():
    old = _noise()
    old.step(50)
    state = {k: v for k, v in old.state_dict().items() if k != "gain"}
    restored = _noise()
    restored.set_gain(0.25)
    restored.load_state_dict(state)
    assert float(restored.gain) == 1.0 and restored.sigma.item() == pytest.approx(old.sigma.item())


def _algorithm(*overrides: str, directions=("forward", "backward")):
    cfg = load_config(overrides=[*TINY_RUN, *overrides])
    scenario = load_scenario(cfg)
    return make_algorithm(cfg, [make_environment(cfg, scenario, direction=d) for d in directions])


@pytest.mark.parametrize("preset, factor", [("improved_ddpg", 0.5), ("td3", 0.5), ("improved_ddpg_paper", 0.5),
                                            ("ddpg", 1.0), ("generalist", 1.0)])
def test_the_presets_factor(preset, factor):
    from usv_torchrl.algorithms import algorithm_class

    cfg = load_config(overrides=[f"algo={preset}"])
    assert algorithm_class(cfg.algo.family).config_class.from_dict(cfg.algo).noise.arrived_scale == factor


def test_a_config_saved_before_the_factor_existed_ran_without_it():
    """A checkpoint's config without ``noise.arrived_scale`` resumes as it ran: ungated."""
    from omegaconf import OmegaConf

    from usv_torchrl.algorithms.ddpg import DDPGAlgoConfig

    saved = OmegaConf.to_container(load_config(overrides=[]).algo, resolve=True)
    assert DDPGAlgoConfig.from_dict(saved).noise.arrived_scale == 0.5
    del saved["noise"]["arrived_scale"]
    old = DDPGAlgoConfig.from_dict(saved)
    assert old.noise.arrived_scale == 1.0 and old.noise.decay_steps == 100.0


def test_each_direction_has_its_own_noise_following_its_greedy_boat():
    algo = _algorithm("algo.noise.arrived_scale=0.25")
    a, b = algo.noises
    assert a is not b and algo.noise is a
    assert algo.collector_policy(0)[-1] is a and algo.collector_policy(1)[-1] is b
    algo.exploration_step(100)
    base = a.sigma.item()
    assert base == pytest.approx(0.5 * math.sqrt(100 / 200), rel=1e-6) and b.sigma.item() == base
    algo.adapt_to_evaluation(SUCCESS)  # forward arrived, backward hit something
    assert a.sigma.item() == pytest.approx(0.25 * base, rel=1e-6) and b.sigma.item() == base
    algo.adapt_to_evaluation({"forward_outcome": "timeout", "backward_outcome": "success"})
    assert a.sigma.item() == base and b.sigma.item() == pytest.approx(0.25 * base, rel=1e-6)
    algo.adapt_to_evaluation(MISSED)  # no outcome reported: the schedule's own sigma
    assert a.sigma.item() == base == b.sigma.item()
    # a generated-map run's evaluation: the held-out suite's verdict for both directions
    algo.adapt_to_evaluation({"mode": "suite", "success": True, "success_rate": 0.96})
    assert a.sigma.item() == b.sigma.item() == pytest.approx(0.25 * base, rel=1e-6)
    algo.adapt_to_evaluation({"mode": "suite", "success": False, "success_rate": 0.9})
    assert a.sigma.item() == base == b.sigma.item()


def test_ungated_noise_is_one_module_and_evaluations_leave_it_alone():
    algo = _algorithm("algo.noise.arrived_scale=1.0")
    assert len(algo.noises) == 1 and algo.direction_policy(1) is algo.policy
    assert algo.collector_policy(0)[-1] is algo.collector_policy(1)[-1] is algo.noise
    algo.exploration_step(100)
    before = algo.noise.sigma.item()
    algo.adapt_to_evaluation(SUCCESS)
    assert algo.noise.sigma.item() == before and "other_noises" not in algo.state_dict()


def test_gated_modules_draw_what_the_shared_module_draws():
    """Two modules at gain 1 give the very actions one shared module gives (same generator, same order)."""
    shared, gated = _algorithm("algo.noise.arrived_scale=1.0"), _algorithm("algo.noise.arrived_scale=0.5")
    gated.actor.load_state_dict(shared.actor.state_dict())
    obs = torch.randn(4, shared.envs[0].observation_dim)
    actions = []
    for algo in (shared, gated):
        torch.manual_seed(3)
        actions.append([algo.direction_policy(i)(_td(obs)).get("action") for i in (0, 1, 0)])
    assert all(torch.equal(x, y) for x, y in zip(*actions))


def _td(obs):
    from tensordict import TensorDict

    return TensorDict({"observation": obs.clone()}, batch_size=[obs.shape[0]])


def test_checkpoint_round_trip_restores_each_gain():
    algo = _algorithm("algo.noise.arrived_scale=0.5")
    algo.exploration_step(40)
    algo.adapt_to_evaluation(SUCCESS)
    state = algo.state_dict()
    assert len(state["other_noises"]) == 1  # the first module is the checkpoint's usual "noise"
    again = _algorithm("algo.noise.arrived_scale=0.5")
    again.load_state_dict(state)
    assert [float(n.gain) for n in again.noises] == [0.5, 1.0]
    assert [n.sigma.item() for n in again.noises] == [n.sigma.item() for n in algo.noises]
    with pytest.raises(ConfigError, match="arrived_scale differs"):
        _algorithm("algo.noise.arrived_scale=1.0").load_state_dict(state)


@pytest.mark.parametrize("overrides, message", [
    (("algo.noise.arrived_scale=-0.5",), r"algo\.noise\.arrived_scale must be >= 0, got -0\.5"),
    (("algo.noise.arrived_scale=0.5", "algo.noise.schedule=ou"), r"arrived_scale .*schedule .*got ou"),
])
def test_arrived_scale_errors_name_the_field(overrides, message):
    from usv_torchrl.training.run import make_environments, make_maps

    cfg = load_config(overrides=[*TINY_RUN, *overrides])
    with pytest.raises(ConfigError, match=message):
        make_algorithm(cfg, make_environments(cfg, make_maps(cfg)))


def test_cper_maddpg_refuses_arrived_scale():
    cfg = load_config(overrides=[*TINY_RUN_NO_DEMOS, "algo=cper_maddpg", "algo.noise.arrived_scale=0.5"])
    scenario = load_scenario(cfg)
    with pytest.raises(ConfigError, match=r"algo\.noise\.arrived_scale .*CPER-MADDPG .*leave it at 1"):
        make_algorithm(cfg, [make_environment(cfg, scenario, direction=d) for d in ("forward", "backward")])


@pytest.mark.e2e
def test_training_hands_every_periodic_evaluation_to_the_algorithm(tmp_path, monkeypatch):
    import usv_torchrl.train as train_mod
    from usv_torchrl.algorithms.base import ActionNoiseMixin
    from usv_torchrl.training.run_log import EVALS_FILE, read_rows

    heard = []
    original = ActionNoiseMixin.adapt_to_evaluation
    monkeypatch.setattr(ActionNoiseMixin, "adapt_to_evaluation",
                        lambda self, metrics: (heard.append(metrics["forward_outcome"]), original(self, metrics)))
    cfg = load_config(overrides=[*TINY_RUN, "episodes=12", "eval.interval_episodes=4",
                                 "algo.noise.arrived_scale=0.5", f"run_dir={tmp_path}"])
    train_mod.train(cfg)
    evals = read_rows(tmp_path / EVALS_FILE)
    assert len(heard) >= 2 and heard == [row["forward_outcome"] for row in evals][:len(heard)]
    assert len(heard) in (len(evals), len(evals) - 1)  # the final evaluation is nobody's to hear
