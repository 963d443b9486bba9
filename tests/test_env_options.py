"""Every env option has one home (``USVEnvConfig``) and no key of ``env`` is silently overwritten.

* The kinematic limits and the reward weights are written once, as fields of ``USVEnvConfig``;
  ``KinematicLimits`` and ``RewardConfig`` only validate what it builds.
* The search direction is no option: ``env.direction=...`` is refused, each collector's env gets
  its own (``make_environment(cfg, maps, direction=...)``).
* The reward's ``shaping_gamma`` is ``${algo.gamma}`` in ``conf/config.yaml``: ``algo.gamma`` reaches
  the env through ``env_options(cfg.env)``, and ``env.shaping_gamma`` set by hand is kept.
* Option dicts written before (checkpoints' ``env_options`` hold ``direction`` and ``shaping_gamma``)
  still build an env.
"""

from __future__ import annotations

import dataclasses

import pytest
import torch
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from usv_torchrl.config import EnvConfig, env_options
from usv_torchrl.envs import KinematicLimits, RewardConfig, USVEnv, USVEnvConfig
from usv_torchrl.errors import ConfigError
from usv_torchrl.training.factories import load_config, load_scenario, make_environment


def test_kinematics_and_reward_defaults_are_written_once():
    for cls in (KinematicLimits, RewardConfig):
        missing = dataclasses.MISSING
        with_default = [f.name for f in dataclasses.fields(cls)
                        if f.default is not missing or f.default_factory is not missing]
        assert not with_default, f"{cls.__name__} restates defaults of USVEnvConfig: {with_default}"
        with pytest.raises(TypeError):
            cls()
    options = {f.name for f in dataclasses.fields(USVEnvConfig)}
    assert {f.name for f in dataclasses.fields(KinematicLimits)} <= options
    assert {f.name for f in dataclasses.fields(RewardConfig)} - {"kind"} <= options
    cfg = USVEnvConfig()
    names = [f.name for f in dataclasses.fields(KinematicLimits)]
    assert cfg.kinematics == KinematicLimits(**{name: getattr(cfg, name) for name in names})
    assert cfg.reward_config.kind == cfg.reward == "paper"
    # The paper's limits (Section 3.1) and reward weights (Table 1) are those defaults.
    limits = cfg.kinematics
    assert (limits.max_speed, limits.max_acceleration, limits.max_heading_change_deg) == (1.0, 0.8, 30.0)
    assert (cfg.reward_config.goal_reward, cfg.reward_config.collision_penalty) == (10.0, -5.0)


def test_the_dataclasses_still_validate_what_they_are_given():
    with pytest.raises(ValueError, match="kinematics.max_speed"):
        USVEnvConfig(max_speed=-1.0)
    with pytest.raises(ValueError, match="shaping_gamma"):
        USVEnvConfig(shaping_gamma=1.5)
    with pytest.raises(ValueError, match="reward must be one of"):
        USVEnvConfig(reward="dense")


def test_env_direction_is_rejected_by_the_schema():
    assert "direction" not in {f.name for f in dataclasses.fields(EnvConfig)}
    with pytest.raises(ConfigCompositionException, match=r"env\.direction") as info:
        load_config(overrides=["env.direction=backward"])
    assert "not in 'EnvConfig'" in str(info.value.__cause__) or "not in 'EnvConfig'" in str(info.value)


def test_env_direction_added_past_the_schema_is_refused_not_ignored():
    cfg = load_config(overrides=["+env.direction=backward"])  # Hydra's + adds keys a schema does not have
    with pytest.raises(ConfigError, match=r"env\.direction=backward is not an option.*collector"):
        env_options(cfg.env)
    with pytest.raises(ConfigError, match=r"env\.direction"):
        make_environment(cfg, load_scenario(cfg), direction="forward", num_envs=2)


def test_each_collector_env_gets_its_direction_from_the_factory():
    cfg = load_config()
    scenario = load_scenario(cfg)
    forward, backward = (make_environment(cfg, scenario, direction=d, num_envs=2)
                         for d in ("forward", "backward"))
    assert forward.direction.tolist() == [0, 0] and backward.direction.tolist() == [1, 1]
    assert torch.equal(backward.reset()["position"][0], torch.tensor(scenario.goal, dtype=torch.float32))
    with pytest.raises(ValueError, match="direction must be one of"):
        make_environment(cfg, scenario, direction="sideways", num_envs=2)


def test_algo_gamma_reaches_the_shaping_gamma():
    cfg = load_config(overrides=["algo.gamma=0.9"])
    assert env_options(cfg.env)["shaping_gamma"] == pytest.approx(0.9)
    env = make_environment(cfg, load_scenario(cfg), direction="forward", num_envs=2)
    assert env.reward_cfg.shaping_gamma == pytest.approx(0.9)
    assert env.options()["shaping_gamma"] == pytest.approx(0.9)  # what a checkpoint's env holds too


def test_env_shaping_gamma_set_by_hand_is_kept():
    cfg = load_config(overrides=["algo.gamma=0.9", "env.shaping_gamma=0.5"])
    env = make_environment(cfg, load_scenario(cfg), direction="forward", num_envs=2)
    assert env.reward_cfg.shaping_gamma == pytest.approx(0.5)


def test_options_round_trip_with_the_direction():
    scenario = load_scenario(load_config())
    env = USVEnv(scenario, batch_size=[4], direction="both", k_nearest=3, max_steps=50)
    again = USVEnv(scenario, batch_size=[4], **env.options())
    assert again.direction.tolist() == [0, 1, 0, 1] and again.options() == env.options()


def test_env_options_saved_before_still_build_an_env():
    # A checkpoint's env_options from before this change: every option, plus direction and shaping_gamma.
    cfg = load_config()
    saved = dict(OmegaConf.to_container(cfg.env, resolve=True), direction="forward", shaping_gamma=0.99)
    for key in ("num_envs", "steps_per_batch"):
        saved.pop(key)
    env = USVEnv(load_scenario(cfg), batch_size=[2], **saved)
    assert env.direction.tolist() == [0, 0] and env.reward_cfg.shaping_gamma == pytest.approx(0.99)
    suite_style = dict(saved, direction="both")  # what greedy_evaluation passes
    assert USVEnv(load_scenario(cfg), batch_size=[2], **suite_style).direction.tolist() == [0, 1]
