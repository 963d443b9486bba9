"""Algorithm presets compose to what their files promise and train through Hydra's compose API."""

import json
from pathlib import Path

import pytest
import torch
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from usv_torchrl.algorithms import FAMILIES, algorithm_class, make_algorithm
from usv_torchrl.algorithms.base import Algorithm
from usv_torchrl.algorithms.cper_maddpg import CPERAlgoConfig
from usv_torchrl.algorithms.ddpg import DDPGAlgoConfig, DDPGAlgorithm
from usv_torchrl.algorithms.dqn import DQNAlgoConfig
from usv_torchrl.train import train
from usv_torchrl.training.factories import load_config, load_scenario, make_environment

from conftest import TINY_RUN

TINY = [*TINY_RUN, "episodes=8", "eval.interval_episodes=4", "logger=none"]


def test_improved_ddpg_is_the_default_and_the_paper_variant_is_one_override_away():
    cfg = load_config()
    assert cfg.algo.name == "improved_ddpg"
    assert cfg.algo.collectors == 2 and cfg.env.k_nearest == 5 and cfg.env.reward == "paper"
    assert cfg.algo.per.alpha > 0 and cfg.algo.noise.schedule == "inverse_step"
    paper = load_config(overrides=["algo=improved_ddpg_paper"])
    assert paper.algo.tau == pytest.approx(0.009) and paper.algo.noise.scale == pytest.approx(0.2)
    assert paper.algo.per.alpha == cfg.algo.per.alpha  # everything else inherited
    # the release's budget (RESULTS.md "A learner that drives"): 16,000 frames, one update per two
    # frames, 4,000 demonstration transitions first, sigma^2 = 0.25 * 100 / (100 + t)
    assert cfg.frames == 16_000 and cfg.algo.updates_per_frame == 0.5 and cfg.algo.warmup_frames == 0
    assert cfg.algo.imitation.demo_frames == 4000 and cfg.algo.noise.decay_steps == 100.0
    # the planner's labels and a cloning term that falls to 0.01 over the first 4000 updates
    assert cfg.algo.imitation.enabled and cfg.algo.imitation.bc_decay_updates == 4000
    assert cfg.algo.imitation.bc_final_weight == pytest.approx(0.01)
    assert cfg.algo.imitation.bc_weight == 1.0 and cfg.algo.imitation.rl_weight == 1.0


def test_ddpg_baseline_removes_every_improvement():
    cfg = load_config(overrides=["algo=ddpg"])
    assert cfg.algo.name == "ddpg"
    assert cfg.env.reward == "sparse"
    assert cfg.env.k_nearest is None  # all obstacles: no region restriction
    assert cfg.algo.per.alpha == 0.0  # uniform replay
    assert cfg.algo.collectors == 1
    assert cfg.algo.noise.schedule == "constant"
    assert cfg.algo.updates_per_frame == 1.0 and cfg.algo.warmup_frames == 2000  # DDPG's own loop
    assert cfg.algo.imitation.demo_frames == 0
    base = load_config()
    for key in ("actor_hidden", "critic_hidden", "actor_lr", "critic_lr", "gamma", "batch_size"):
        assert cfg.algo[key] == base.algo[key], key  # a fair comparison


@pytest.mark.e2e
def test_ddpg_baseline_trains(tmp_path):
    cfg = load_config(overrides=["algo=ddpg", f"run_dir={tmp_path}", *TINY])
    result = train(cfg)
    assert result["algo"] == "ddpg"
    assert result["mode"] in ("joined", "forward", "backward", "failed")
    header = (tmp_path / "episodes.csv").read_text().splitlines()[0].split(",")
    lines = (tmp_path / "episodes.csv").read_text().splitlines()[1:]
    rows = [dict(zip(header, line.split(","))) for line in lines]
    assert {r["direction"] for r in rows} == {"forward"}
    # Sparse reward: every episode's return is +5 (arrival), -2 (hit) or 0 (timeout).
    assert {float(r["return"]) for r in rows} <= {5.0, -2.0, 0.0}
    json.dumps(result)


# ------------------------------------------------------------------ one schema per family
PRESETS = {  # conf/algo/<name>.yaml -> the family schema it extends
    "improved_ddpg": DDPGAlgoConfig, "improved_ddpg_paper": DDPGAlgoConfig, "ddpg": DDPGAlgoConfig,
    "generalist": DDPGAlgoConfig, "td3": DDPGAlgoConfig, "dqn": DQNAlgoConfig, "cper_maddpg": CPERAlgoConfig,
}
#: blocks only one family's schema has
FAMILY_BLOCKS = {"dqn": DQNAlgoConfig, "cper": CPERAlgoConfig, "td3": DDPGAlgoConfig,
                 "imitation": DDPGAlgoConfig, "residual": DDPGAlgoConfig}


def test_every_preset_file_is_tested():
    presets = {p.stem for p in (Path(__file__).resolve().parents[1] / "conf" / "algo").glob("*.yaml")}
    assert presets == set(PRESETS)


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_each_preset_composes_to_its_family_schema_and_no_other_familys_blocks(preset):
    algo = load_config(overrides=[f"algo={preset}"]).algo
    schema = PRESETS[preset]
    assert OmegaConf.get_type(algo) is schema
    for block, owner in FAMILY_BLOCKS.items():
        assert (block in algo) == (owner is schema), block
    assert algorithm_class(algo.family).config_class is schema
    with pytest.raises(ConfigCompositionException) as info:  # the schema still catches typos
        load_config(overrides=[f"algo={preset}", "algo.tua=0.1"])
    assert f"Key 'tua' not in '{schema.__name__}'" in f"{info.value} {info.value.__cause__}"


def test_only_the_original_baselines_change_the_env():
    # The documented exception to the preset rule (AlgoConfig): algo=ddpg / algo=dqn are the paper's
    # baselines, sparse reward and every obstacle observed; every other preset leaves env alone.
    default_env = load_config().env
    for preset in PRESETS:
        env = load_config(overrides=[f"algo={preset}"]).env
        changed = {k for k in default_env if env[k] != default_env[k]}
        assert changed == ({"reward", "k_nearest"} if preset in ("ddpg", "dqn") else set()), preset


def test_a_learner_needs_a_preset_of_its_own_schema():
    cfg = load_config(overrides=["algo=dqn", "algo.family=ddpg", "env.num_envs=4"])
    with pytest.raises(ValueError, match="DDPGAlgoConfig"):
        make_algorithm(cfg, [make_environment(cfg, load_scenario(cfg))])


def test_a_config_saved_with_every_familys_blocks_still_builds_its_algorithm():
    # Checkpoints written while one AlgoConfig carried every family's blocks hold all of them; resume
    # rebuilds the algorithm from that untyped dict, and evaluation its actor.
    cfg = load_config(overrides=list(TINY))
    saved = OmegaConf.to_container(cfg, resolve=True)
    saved["algo"].update(
        dqn={"steering_levels": 5, "throttle_levels": 3, "eps_init": 1.0, "eps_end": 0.05,
             "eps_decay_steps": 3000, "double_dqn": True, "lr": 1e-3},
        cper={"td_weight": 1.0, "reward_weight": 0.5, "recency_weight": 0.5, "recent_fraction": 0.25},
    )
    old = OmegaConf.create(saved)
    env = make_environment(cfg, load_scenario(cfg))
    algorithm = make_algorithm(old, [env])
    assert isinstance(algorithm, DDPGAlgorithm) and algorithm.config == DDPGAlgoConfig.from_dict(cfg.algo)
    state = {"config": saved, "observation_dim": env.observation_dim, "env_options": env.options(),
             "algorithm": algorithm.state_dict()}
    actor = DDPGAlgorithm.eval_actor_from_state(state)
    for a, b in zip(actor.parameters(), algorithm.actor.parameters()):
        assert torch.equal(a, b)


# ------------------------------------------------------------------ the Algorithm contract
def test_a_family_missing_part_of_the_contract_cannot_be_built():
    class NoUpdate(Algorithm):
        config_class = DQNAlgoConfig

        def collector_policy(self, i):
            return self.policy

        def state_dict(self, with_buffer=False):
            return {}

        def load_state_dict(self, state):
            pass

        @classmethod
        def eval_actor_from_state(cls, state, device="cpu"):
            return None

    with pytest.raises(TypeError, match="abstract method.*update"):
        NoUpdate(DQNAlgoConfig(), [])

    class Complete(NoUpdate):
        def update(self, progress):
            return {}

    assert Complete(DQNAlgoConfig(), []).update(0.0) == {}


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_every_family_implements_the_whole_contract(family):
    cls = algorithm_class(family)
    assert not cls.__abstractmethods__
    assert issubclass(cls, Algorithm) and cls.config_class.__name__.endswith("AlgoConfig")


def test_a_config_saved_before_n_step_targets_and_the_layer_norm_critic_keeps_what_it_ran_with():
    # Checkpoints written before algo.n_steps / algo.critic_layer_norm existed ran TD(0) with a plain
    # critic: rebuilding them (resume, evaluation) must not pick up today's defaults.
    saved = OmegaConf.to_container(load_config(overrides=list(TINY)).algo, resolve=True)
    for key in DDPGAlgoConfig.ADDED_LATER:
        del saved[key]
    old = DDPGAlgoConfig.from_dict(saved)
    assert (old.n_steps, old.critic_layer_norm) == (1, False)
    # ... nor a cloning weight that decays (or, once it did, one with a floor)
    assert (old.imitation.bc_decay_updates, old.imitation.bc_final_weight) == (None, 0.0)
    saved["imitation"] = {"enabled": True, "bc_decay_updates": 4000}
    assert DDPGAlgoConfig.from_dict(saved).imitation.bc_final_weight == 0.0
    assert DDPGAlgoConfig.from_dict({**saved, "n_steps": 4}).n_steps == 4  # a saved value wins
