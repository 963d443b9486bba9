"""The residual actor (potential field + learned correction) and the critic-first schedule."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from usv_torchrl.agents.residual import ResidualActor, build_residual_actor
from usv_torchrl.controllers.potential_field import PotentialFieldPolicy
from usv_torchrl.envs import USVEnv, USVEnvConfig
from usv_torchrl.scenario.generator import random_scenarios
from usv_torchrl.train import train
from usv_torchrl.training.factories import load_config

from conftest import TINY_RUN

MAPS = random_scenarios(4, seed=5, n_obstacles=(10, 20))
LIMITS = USVEnvConfig().kinematics  # the paper's limits


def _obs(k=8, n=16):
    env = USVEnv(MAPS, batch_size=[4], k_nearest=k)
    td = env.rollout(n // 4, break_when_any_done=False)
    return td["observation"].reshape(-1, env.observation_dim), env


def test_starts_as_the_potential_field_and_stays_in_bounds():
    obs, env = _obs()
    actor = build_residual_actor(env.observation_dim, 8, 10.0, LIMITS, hidden=(32, 32), scale=1.0)
    prior = PotentialFieldPolicy(8, 10.0, LIMITS).actions(obs)
    a = actor(TensorDict({"observation": obs}, [obs.shape[0]]))["action"]
    assert (a - prior).abs().max() < 0.02  # the correction starts near zero
    actor.net[-1].bias.data.fill_(10.0)  # a saturated correction: still within the bounds
    a = actor(TensorDict({"observation": obs}, [obs.shape[0]]))["action"]
    assert a.min() >= -1.0 and a.max() <= 1.0


def test_gradient_reaches_the_correction_when_the_prior_is_on_the_bound():
    torch.manual_seed(0)  # the rollout's random actions and the weights: the same draws under any test order
    obs, env = _obs()
    actor = build_residual_actor(env.observation_dim, 8, 10.0, LIMITS, hidden=(16,), scale=2.0)
    # prior + 2 * tanh(6 + w.h) > 1 on the throttle (not so far into tanh that its own gradient is 0): clipped
    actor.net[-1].bias.data.fill_(6.0)
    td = actor(TensorDict({"observation": obs}, [obs.shape[0]]))
    assert (td["action"][:, 1] == 1.0).all()
    td["action"].sum().backward()
    assert actor.net[-1].weight.grad.abs().sum() > 0  # straight-through: a plain clamp gives 0 here


def test_bad_arguments():
    with pytest.raises(ValueError, match="scale"):
        ResidualActor(PotentialFieldPolicy(1), torch.nn.Linear(19, 2), scale=0.0)
    with pytest.raises(ValueError, match="expects 47"):
        build_residual_actor(20, 8, 10.0, LIMITS)


# Learning from the first batch: no random warm-up.
TINY = [*(o for o in TINY_RUN if not o.startswith("algo.warmup_frames=")), "algo.warmup_frames=0", "logger=none",
        "episodes=6", "eval.interval_episodes=100"]


@pytest.mark.e2e
def test_critic_first_then_actor_and_the_checkpoint_rebuilds_the_residual_actor(tmp_path):
    cfg = load_config(overrides=["algo.residual.enabled=true", "algo.actor_start_updates=2", "env.k_nearest=3",
                                 f"run_dir={tmp_path}", *TINY])
    from torchrl.collectors import Collector

    from usv_torchrl.algorithms import make_algorithm
    from usv_torchrl.training.factories import load_scenario, make_environment

    algo = make_algorithm(cfg, [make_environment(cfg, load_scenario(cfg))])
    assert isinstance(algo.actor, ResidualActor)
    algo.store([next(iter(Collector(algo.envs[0], algo.policy, frames_per_batch=64, total_frames=-1)))])
    before = [p.detach().clone() for p in algo.actor.parameters()]
    algo.update(0.0), algo.update(0.0)  # critic only
    assert all(torch.equal(a, b) for a, b in zip(before, algo.actor.parameters()))
    algo.update(0.0)
    assert any(not torch.equal(a, b) for a, b in zip(before, algo.actor.parameters()))

    train(cfg)
    from usv_torchrl.evaluate import load_actor

    actor, state = load_actor(tmp_path)
    assert isinstance(actor, ResidualActor) and state["algorithm"]["updates"] > 0
    obs = torch.randn(3, state["observation_dim"])
    a = actor(TensorDict({"observation": obs}, [3]))["action"]
    assert a.shape == (3, 2) and a.abs().max() <= 1.0

    # ... and the export CLI keeps the actor only, which rebuilds the same residual actor.
    from usv_torchrl.export import main as export_main

    out = tmp_path / "exported.pt"
    export_main([str(tmp_path), str(out), "--note", "tiny test run"])
    exported, _ = load_actor(out)
    assert isinstance(exported, ResidualActor)
    assert torch.equal(exported(TensorDict({"observation": obs}, [3]))["action"], a)
    assert torch.load(out, weights_only=False)["trained"]["note"] == "tiny test run"


@pytest.mark.e2e
@pytest.mark.parametrize("family", ["ddpg", "td3"])
@pytest.mark.parametrize("penalty", [0.0, 1.0])
def test_the_size_of_the_correction_is_logged_and_the_actor_waits_in_both_families(family, penalty, tmp_path):
    cfg = load_config(overrides=["algo.residual.enabled=true", f"algo.residual.penalty={penalty}",
                                 f"algo.family={family}", "algo.actor_start_updates=100", "env.k_nearest=3",
                                 f"run_dir={tmp_path}", *TINY])
    from torchrl.collectors import Collector

    from usv_torchrl.algorithms import make_algorithm
    from usv_torchrl.training.factories import load_scenario, make_environment

    algo = make_algorithm(cfg, [make_environment(cfg, load_scenario(cfg))])
    algo.store([next(iter(Collector(algo.envs[0], algo.policy, frames_per_batch=64, total_frames=-1)))])
    assert 0.0 <= algo.update(0.0)["residual_correction"] < 2 * 0.02**2  # starts near zero
    last = algo.actor.net[-1]
    last.weight.data.zero_(), last.bias.data.fill_(20.0)  # tanh(20) = 1 on both action dimensions
    before = [p.detach().clone() for p in algo.actor.parameters()]
    for _ in range(3):  # TD3's second update is an actor turn: it waits for algo.actor_start_updates too
        assert algo.update(0.0)["residual_correction"] == pytest.approx(2.0)
    assert all(torch.equal(a, b) for a, b in zip(before, algo.actor.parameters()))
    # the penalty term by hand: -Q / mean|Q| + penalty * |tanh(20)|^2 summed over the 2 dimensions
    obs = algo.buffer.sample().get("observation")
    loss = algo.residual_actor_loss(torch.tensor(-3.0), torch.tensor([2.0, -4.0]), obs)
    assert float(loss) == pytest.approx(-1.0 + penalty * 2.0)


def test_td3_takes_the_residual_actor_too():
    cfg = load_config(overrides=["algo.family=td3", "algo.residual.enabled=true", "env.k_nearest=3", *TINY])
    from usv_torchrl.algorithms import make_algorithm
    from usv_torchrl.training.factories import load_scenario, make_environment

    algo = make_algorithm(cfg, [make_environment(cfg, load_scenario(cfg))])
    assert isinstance(algo.actor, ResidualActor)


def test_with_vessel_slots_the_prior_is_the_moving_potential_field():
    from usv_torchrl.controllers.moving_potential_field import MovingPotentialFieldPolicy
    from usv_torchrl.scenario.traffic import random_traffic

    torch.manual_seed(0)
    maps = [random_traffic(m, seed=i, n_vessels=(2, 4)) for i, m in enumerate(MAPS)]
    env = USVEnv(maps, batch_size=[4], k_nearest=8, k_vessels=3)
    obs = env.rollout(4, break_when_any_done=False)["observation"].reshape(-1, env.observation_dim)
    actor = build_residual_actor(env.observation_dim, 8, 10.0, LIMITS, hidden=(32,), k_vessels=3,
                                 prior_gains={"repulsive_gain": 0.2, "vessel_gain": 2.0})
    assert isinstance(actor.prior, MovingPotentialFieldPolicy) and actor.prior.vessel_gain == 2.0
    reference = MovingPotentialFieldPolicy(8, 3, 10.0, LIMITS, repulsive_gain=0.2, vessel_gain=2.0).actions(obs)
    static = PotentialFieldPolicy(8, 10.0, LIMITS, repulsive_gain=0.2).actions(obs[:, :47])  # vessels come last
    assert not torch.equal(reference, static)  # the vessels push
    a = actor(TensorDict({"observation": obs}, [obs.shape[0]]))["action"]
    assert (a - reference).abs().max() < 0.02  # the correction starts near zero, on the moving field
    with pytest.raises(ValueError, match=r"k=8, k_vessels=0"):
        build_residual_actor(env.observation_dim, 8, 10.0, LIMITS)  # the vessel slots are not obstacles
    with pytest.raises(ValueError, match=r"vessel gains need env.k_vessels > 0"):
        build_residual_actor(47, 8, 10.0, LIMITS, prior_gains={"vessel_gain": 2.0})


def test_the_configured_residual_actor_reads_the_vessel_slots_off_the_layout():
    cfg = load_config(overrides=["algo.residual.enabled=true", "env.k_nearest=3", "env.k_vessels=2",
                                 "scenario_file=conf/suites/imazu/imazu_05.yaml", *TINY])
    from usv_torchrl.algorithms import make_algorithm
    from usv_torchrl.controllers.moving_potential_field import MovingPotentialFieldPolicy
    from usv_torchrl.training.factories import load_scenario, make_environment

    algo = make_algorithm(cfg, [make_environment(cfg, load_scenario(cfg))])
    prior = algo.actor.prior
    assert isinstance(prior, MovingPotentialFieldPolicy) and (prior.k, prior.k_vessels) == (3, 2)


def _traffic_obs(k_vessels=3, observe_current=False):
    from usv_torchrl.scenario.traffic import random_traffic

    torch.manual_seed(0)
    maps = [random_traffic(m, seed=i, n_vessels=(2, 4)) for i, m in enumerate(MAPS)]
    env = USVEnv(maps, batch_size=[4], k_nearest=8, k_vessels=k_vessels, observe_current=observe_current)
    return env.rollout(4, break_when_any_done=False)["observation"].reshape(-1, env.observation_dim), env


def test_the_velocity_obstacle_prior_and_its_errors():
    from usv_torchrl.controllers.velocity_obstacle import VelocityObstaclePolicy

    obs, env = _traffic_obs()
    actor = build_residual_actor(env.observation_dim, 8, 10.0, LIMITS, hidden=(32,), k_vessels=3,
                                 prior="velocity_obstacle", prior_gains={"vessel_horizon": 6.0})
    assert isinstance(actor.prior, VelocityObstaclePolicy) and actor.prior.vessel_horizon == 6.0
    reference = VelocityObstaclePolicy(8, 3, 10.0, LIMITS, vessel_horizon=6.0).actions(obs)
    a = actor(TensorDict({"observation": obs}, [obs.shape[0]]))["action"]
    assert (a - reference).abs().max() < 0.02  # the correction starts near zero, on the VO planner
    with pytest.raises(ValueError, match=r"algo.residual.vo_params: unknown key\(s\) \['repulsive_gain'\] "
                                         r"of the velocity_obstacle prior; known: \['n_headings'"):
        build_residual_actor(env.observation_dim, 8, 10.0, LIMITS, k_vessels=3, prior="velocity_obstacle",
                             prior_gains={"repulsive_gain": 0.2})
    with pytest.raises(ValueError, match=r"algo.residual.prior: unknown prior 'vo' \(known: potential_field, "
                                         r"velocity_obstacle\)"):
        build_residual_actor(env.observation_dim, 8, 10.0, LIMITS, k_vessels=3, prior="vo")
    with pytest.raises(ValueError, match=r"observation has 68 features, the velocity-obstacle planner "
                                         r"expects 47 \(k=8, k_vessels=0"):
        build_residual_actor(env.observation_dim, 8, 10.0, LIMITS, prior="velocity_obstacle")


def test_a_cached_prior_is_stored_per_transition_and_read_by_the_loss():
    """``algo.residual.cache_prior``: the buffer holds the prior's action for the observation and the
    next one, equal to computing it; the loss's actor and its target read the stored values."""
    from torchrl.collectors import Collector

    from usv_torchrl.agents.residual import PRIOR_KEY
    from usv_torchrl.algorithms import make_algorithm
    from usv_torchrl.controllers.velocity_obstacle import VelocityObstaclePolicy
    from usv_torchrl.training.factories import load_scenario, make_environment

    cfg = load_config(overrides=["algo.residual.enabled=true", "algo.residual.prior=velocity_obstacle",
                                 "algo.residual.cache_prior=true", "+algo.residual.vo_params.n_headings=11",
                                 "env.k_nearest=3", "env.k_vessels=2", "algo.n_steps=3",
                                 "scenario_file=conf/suites/imazu/imazu_05.yaml", *TINY])
    torch.manual_seed(0)
    algo = make_algorithm(cfg, [make_environment(cfg, load_scenario(cfg))])
    assert isinstance(algo.actor.prior, VelocityObstaclePolicy) and algo.actor.prior.n_headings == 11
    assert PRIOR_KEY in algo.loss.actor_in_keys  # TorchRL's loss selects the actor's in_keys
    algo.store([next(iter(Collector(algo.envs[0], algo.policy, frames_per_batch=64, total_frames=-1)))])
    batch = algo.buffer.sample()
    for key in ("observation", ("next", "observation")):  # ("next", ...): the state the 3-step target bootstraps from
        prior_key = PRIOR_KEY if key == "observation" else ("next", PRIOR_KEY)
        torch.testing.assert_close(batch[prior_key], algo.actor.prior.actions(batch[key]), rtol=0, atol=1e-6)
    plain = TensorDict({"observation": batch["observation"]}, batch.shape)
    torch.testing.assert_close(algo.actor(batch.clone())["action"], algo.actor(plain)["action"], rtol=0, atol=1e-6)
    # the loss reads the stored priors: other values there, other losses
    with torch.no_grad():
        loss = algo.loss(batch.clone())
        wrong = batch.clone()
        wrong.set(PRIOR_KEY, -wrong[PRIOR_KEY]), wrong.set(("next", PRIOR_KEY), -wrong["next", PRIOR_KEY])
        other = algo.loss(wrong)
    assert loss["loss_actor"] != other["loss_actor"] and loss["loss_value"] != other["loss_value"]
    algo.update(0.0)  # and an update runs on the stored batch


def test_the_water_generalist_preset_composes():
    cfg = load_config(overrides=["+experiment=generalist_water"])
    assert cfg.algo.name == "generalist_water" and cfg.env.k_vessels == 8 and cfg.env.observe_current
    assert cfg.algo.residual.prior == "velocity_obstacle" and cfg.algo.residual.cache_prior
    assert dict(cfg.algo.residual.vo_params) == {"current_aware": True}  # the vo_current planner
    assert dict(cfg.scenario.generator.current) == {"n_vortices": [1, 3], "speed_range": [0.2, 0.6]}
    assert dict(cfg.scenario.generator.traffic) == {"n_vessels": [2, 8]}
    assert not load_config(overrides=["+experiment=generalist_traffic"]).algo.residual.cache_prior
