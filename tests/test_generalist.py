"""Training on generated maps (issue 5): the map pool, its curriculum, TD3, the generalist preset, export."""

from __future__ import annotations

import json

import pytest
import torch

from usv_torchrl.envs import USVEnv
from usv_torchrl.errors import ConfigError
from usv_torchrl.scenario import Circle, Scenario, ScenarioError
from usv_torchrl.train import train
from usv_torchrl.training.checkpoint import ACTOR_FORMAT, export_actor, load_checkpoint
from usv_torchrl.training.factories import load_config, load_map_pool, load_scenario, load_validation_maps
from usv_torchrl.training.map_pool import (
    GeneratorConfig,
    curriculum_limit,
    generator_config,
    map_pool,
    validation_maps,
)

from conftest import TINY_RUN

SMALL = GeneratorConfig(n_maps=12, seed=3, n_obstacles=[2, 8])


# ---------------------------------------------------------------------------------- map pool
def test_pool_is_ordered_by_obstacle_count_and_reproducible():
    a, b = map_pool(SMALL), map_pool(SMALL)
    counts = [len(s.obstacles) for s in a]
    assert counts == sorted(counts)
    assert min(counts) >= 2 and max(counts) <= 8 and len(a) == 12
    assert [s.to_dict() for s in a] == [s.to_dict() for s in b]  # same seed: same maps, bit for bit
    other = map_pool(GeneratorConfig(n_maps=12, seed=4, n_obstacles=[2, 8]))
    assert [s.to_dict()["obstacles"] for s in a] != [s.to_dict()["obstacles"] for s in other]


def test_held_out_maps_never_repeat_a_training_map():
    pool = {json.dumps(s.to_dict()["obstacles"]) for s in map_pool(SMALL)}
    held_out = [json.dumps(s.to_dict()["obstacles"]) for s in validation_maps(SMALL, 12)]
    assert len(held_out) == 12 and not pool & set(held_out)


def test_generator_section_errors_name_the_file_and_field():
    with pytest.raises(ScenarioError, match=r"random\.yaml.*generator\.n_mpas|generator\.n_mpas.*random\.yaml"):
        generator_config({"generator": {"n_mpas": 10}}, source="conf/scenario/random.yaml")
    with pytest.raises(ScenarioError, match="generator.n_maps"):
        generator_config({"generator": {"n_maps": 0}}, source="conf/scenario/random.yaml")
    with pytest.raises(ScenarioError, match="generator"):
        generator_config({"generator": {"kinds": ["hexagon"]}}, source="x.yaml")
    with pytest.raises(ScenarioError, match=r"x\.yaml.*generator.*min_passage must lie in \[0, 2"):
        generator_config({"generator": {"min_passage": -1.0}}, source="x.yaml")
    assert generator_config({"generator": {"n_maps": 3, "min_passage": 0.8}}).generator_kwargs()["min_passage"] == 0.8


def test_random_scenario_config_gives_a_pool_not_one_map():
    cfg = load_config(overrides=["scenario=random", "scenario.generator.n_maps=5",
                                 "scenario.generator.n_obstacles=[1,3]", "eval.suite_maps=4"])
    pool, held_out, gen = load_map_pool(cfg)
    assert len(pool) == 5 and len(held_out) == 4 and gen.n_maps == 5
    with pytest.raises(ValueError, match="load_map_pool"):
        load_scenario(cfg)
    assert load_map_pool(load_config()) is None  # a fixed-map run
    # the held-out maps alone, without building the pool: the same maps
    assert [m.to_dict() for m in load_validation_maps(cfg)] == [m.to_dict() for m in held_out]
    assert load_validation_maps(load_config()) is None


# ---------------------------------------------------------------------------------- curriculum
@pytest.mark.parametrize(
    "progress, expected",
    [(0.0, 20), (0.25, 60), (0.5, 100), (1.0, 100), (0.1, 36)],  # 20 + 80 * progress / 0.5
)
def test_curriculum_limit_grows_linearly_over_the_ramp(progress, expected):
    assert curriculum_limit(100, progress, start_fraction=0.2, ramp=0.5) == expected


def test_curriculum_limit_off_and_bad_values():
    assert curriculum_limit(7, 0.0, start_fraction=1.0, ramp=0.5) == 7
    assert curriculum_limit(7, 0.0, start_fraction=0.01, ramp=0.5) == 1  # never empty
    with pytest.raises(ValueError, match="start_fraction"):
        curriculum_limit(7, 0.0, start_fraction=0.0, ramp=0.5)
    with pytest.raises(ValueError, match="ramp"):
        curriculum_limit(7, 0.0, start_fraction=0.5, ramp=0.0)


def _two_maps():
    free = Scenario(size=(10.0, 10.0), start=(1.0, 1.0), goal=(9.0, 9.0), obstacles=(), name="free")
    one = Scenario(size=(10.0, 10.0), start=(2.0, 1.0), goal=(9.0, 9.0),
                   obstacles=(Circle(center=(5.0, 5.0), radius=1.0),), name="one")
    return [free, one]


def test_pool_limit_restricts_per_reset_draws_and_survives_a_sim_state_round_trip():
    pool = _two_maps()
    env = USVEnv(pool, batch_size=[32], map_sampling="per_reset", k_nearest=1)
    env.set_seed(0)
    assert env.map_pool_limit == 2
    env.set_map_pool_limit(1)
    for _ in range(3):
        td = env.reset()
        assert (td["position"] == torch.tensor([1.0, 1.0])).all()  # only the first map's start
    state = env.get_sim_state()
    env.set_map_pool_limit(2)
    starts = {tuple(p) for p in env.reset()["position"].tolist()}
    assert starts == {(1.0, 1.0), (2.0, 1.0)}
    env.set_sim_state(state)
    assert env.map_pool_limit == 1
    with pytest.raises(ValueError, match=r"map pool limit must lie in \[1, 2\]"):
        env.set_map_pool_limit(3)


# ---------------------------------------------------------------------------------- training
TINY = [*TINY_RUN, "logger=none"]


@pytest.mark.e2e
def test_td3_trains_and_delays_the_actor(tmp_path):
    cfg = load_config(overrides=["algo.family=td3", "algo.td3.policy_delay=3", "episodes=6",
                                 "eval.interval_episodes=100", f"run_dir={tmp_path}", *TINY])
    from usv_torchrl.algorithms import make_algorithm
    from usv_torchrl.training.factories import make_environment

    scenario = load_scenario(cfg)
    algo = make_algorithm(cfg, [make_environment(cfg, scenario)])
    from torchrl.collectors import Collector

    batch = next(iter(Collector(algo.envs[0], algo.policy, frames_per_batch=64, total_frames=-1)))
    algo.store([batch])
    actor_before = [p.detach().clone() for p in algo.actor.parameters()]
    algo.update(0.0)
    algo.update(0.0)  # updates 1 and 2: critic only
    assert all(torch.equal(a, b) for a, b in zip(actor_before, algo.actor.parameters()))
    algo.update(0.0)  # update 3: the actor steps
    assert any(not torch.equal(a, b) for a, b in zip(actor_before, algo.actor.parameters()))

    result = train(cfg)
    assert result["algo"] == "improved_ddpg" and result["updates"] > 0
    assert load_checkpoint(tmp_path)["algorithm"]["updates"] == result["updates"]


@pytest.mark.parametrize("preset, name", [("generalist", "generalist_route"), ("generalist_local", "generalist")])
def test_generalist_preset_composes(preset, name):
    cfg = load_config(overrides=[f"+experiment={preset}"])
    assert cfg.algo.name == name and cfg.scenario.name == "random"
    assert cfg.env.k_nearest == 8 and cfg.frames is not None
    assert cfg.scenario.generator.n_obstacles == [20, 40]
    assert cfg.algo.residual.enabled and cfg.algo.warmup_frames == 0
    assert not cfg.algo.imitation.enabled  # the critic trains the correction: no cloning term
    paper = load_config()
    assert not paper.algo.residual.enabled  # improved_ddpg unchanged


def test_the_default_cloning_weight_falls_to_its_floor_in_a_run_and_is_logged(tmp_path):
    # improved DDPG's default (labels, cloning weight 1 -> 0.01 over bc_decay_updates), with the tiny
    # run's sizes: 2 collectors x 4 boats x 4 steps = 32 frames a batch, 16 updates a batch
    cfg = load_config(overrides=[*(o for o in TINY if not o.startswith("algo.imitation.enabled")),
                                 "algo.warmup_frames=0", "algo.imitation.bc_decay_updates=20", "logger=csv",
                                 "frames=128", "eval.interval_episodes=1000", f"run_dir={tmp_path}"])
    assert cfg.algo.imitation.enabled
    train(cfg)
    rows = [line.split(",") for line in
            (tmp_path / "logs" / "scalars" / "train" / "bc_weight.csv").read_text().splitlines()]
    # one row per batch, the weight of its last update: update 16 -> 0.01 + 0.99 * (1 - 15/20), then
    # the floor 0.01 from update 21 on
    assert [float(w) for _, w in rows] == pytest.approx([0.2575, 0.01, 0.01, 0.01])


def test_imitation_fills_the_buffer_with_labelled_demonstrations_and_learns_from_them(tmp_path):
    cfg = load_config(overrides=[
        "algo.imitation.enabled=true", "algo.imitation.demo_frames=128", "algo.imitation.pretrain_updates=3",
        "episodes=4", "eval.interval_episodes=100", f"run_dir={tmp_path}", *TINY, "algo.warmup_frames=0",
        "algo.imitation.demo_frames=128", "algo.imitation.enabled=true",
    ])
    from usv_torchrl.algorithms import make_algorithm
    from usv_torchrl.training.factories import make_environment

    scenario = load_scenario(cfg)
    envs = [make_environment(cfg, scenario, direction=d) for d in ("forward", "backward")]
    algo = make_algorithm(cfg, envs)
    before = [p.detach().clone() for p in algo.actor.parameters()]
    metrics = algo.pretrain()
    assert metrics["demo_frames"] == 128 and len(algo.buffer) == 128 and "bc_error" in metrics
    sample = algo.buffer.sample()
    assert sample["expert_action"].shape == sample["action"].shape
    assert not torch.equal(sample["expert_action"], sample["action"])  # executed with noise, labelled clean
    assert any(not torch.equal(a, b) for a, b in zip(before, algo.actor.parameters()))
    # The collectors label their states too, so every stored transition has the expert's answer.
    from usv_torchrl.training.factories import make_collectors

    batch = next(iter(make_collectors(cfg, [algo.collector_policy(i) for i in range(2)], scenario, envs=envs)[0]))
    assert "expert_action" in batch.keys()
    assert "bc_error" in algo.update(0.0)
    # algo.imitation.bc_decay_updates: the weight the update used, falling to bc_final_weight (the
    # run's first update above)
    algo.imitation.cfg.bc_decay_updates, algo.imitation.cfg.bc_final_weight = 3, 0.0
    assert [algo.update(0.0)["bc_weight"] for _ in range(3)] == [pytest.approx(2 / 3), pytest.approx(1 / 3), 0.0]

    bad = load_config(overrides=["algo.imitation.enabled=true", "algo.warmup_frames=64"])
    with pytest.raises(ValueError, match="warmup_frames=0"):
        make_algorithm(bad, [make_environment(bad, scenario)])


@pytest.mark.e2e
def test_generalist_trains_on_a_pool_with_curriculum_evaluates_held_out_maps_and_exports(tmp_path):
    pytest.importorskip("usv_torchrl.evaluation.suite")
    run = tmp_path / "run"
    cfg = load_config(overrides=[
        "+experiment=generalist", "scenario.generator.n_maps=6", "scenario.generator.n_obstacles=[1,6]",
        "eval.suite_maps=3", "eval.interval_episodes=6", "checkpoint.interval_episodes=1000",
        "curriculum.start_fraction=0.2", "curriculum.ramp=1.0", "frames=2000", "episodes=100000",
        f"run_dir={run}", *TINY, "algo.warmup_frames=0", "algo.actor_start_updates=4",
    ])
    result = train(cfg)
    assert result["maps"] == 3 and 0.0 <= result["success_rate"] <= 1.0
    assert (run / "figures" / "contact_sheet.png").stat().st_size > 0
    evals = (run / "evals.csv").read_text().splitlines()
    header = evals[0].split(",")
    rows = [dict(zip(header, line.split(","))) for line in evals[1:]]
    limits = [int(r["map_pool_limit"]) for r in rows]
    assert limits == sorted(limits) and limits[0] < 6  # the pool grew from its easy prefix
    assert all(r["success_rate"] != "" for r in rows)

    out = export_actor(run, tmp_path / "actor.pt", note="test")
    exported = torch.load(out, weights_only=False)
    assert exported["format"] == ACTOR_FORMAT and exported["trained"]["note"] == "test"
    assert "loss" not in exported and "collectors" not in exported
    assert out.stat().st_size < (run / "checkpoints" / "last.pt").stat().st_size

    from usv_torchrl.evaluate import load_actor

    actor, state = load_actor(out)
    assert state["env_options"]["guidance"] == "route"  # the evaluation env is route-guided too
    assert actor.prior.repulsive_gain == 0.2 and actor.prior.influence_distance == 1.0  # the preset's prior
    trained, _ = load_actor(run)
    obs = torch.randn(5, exported["observation_dim"])
    from tensordict import TensorDict

    a = actor(TensorDict({"observation": obs}, [5]))["action"]
    b = trained(TensorDict({"observation": obs}, [5]))["action"]
    assert torch.equal(a, b)
    with pytest.raises(ValueError, match="already an exported actor"):
        export_actor(out, tmp_path / "again.pt")


def test_random_start_and_goal_pairs_through_the_config():
    cfg = load_config(overrides=["scenario=random", "scenario.generator.n_maps=6",
                                 "scenario.generator.n_obstacles=[1,3]", "scenario.generator.start=random",
                                 "scenario.generator.goal=random", "eval.suite_maps=2"])
    pool, _, _ = load_map_pool(cfg)
    starts = {s.start for s in pool}
    assert len(starts) == 6 and (1.0, 1.0) not in starts
    for s in pool:  # the generator keeps them at least half the diagonal apart
        assert ((s.start[0] - s.goal[0]) ** 2 + (s.start[1] - s.goal[1]) ** 2) ** 0.5 >= 0.5 * (2 * 20.0**2) ** 0.5


def test_the_ddpg_family_starts_from_demonstrations_and_td3_takes_them_too():
    from usv_torchrl.algorithms import make_algorithm
    from usv_torchrl.training.factories import make_environment

    default, original, generalist, td3 = (load_config(overrides=o) for o in
                                          ([], ["algo=ddpg"], ["algo=generalist"], ["algo=td3"]))
    assert (default.algo.warmup_frames, default.algo.imitation.demo_frames) == (0, 4000)
    # labels and a cloning term that falls to 0.01 over the first 4000 updates (of 8064)
    assert default.algo.imitation.enabled and default.algo.imitation.bc_decay_updates == 4000
    assert default.algo.imitation.bc_final_weight == pytest.approx(0.01)
    assert (original.algo.warmup_frames, original.algo.imitation.demo_frames) == (2000, 0)  # the paper's baseline
    assert not original.algo.imitation.enabled
    assert generalist.algo.imitation.demo_frames == 0  # the residual actor starts from its controller
    assert not generalist.algo.imitation.enabled and not td3.algo.imitation.enabled
    assert td3.algo.imitation.demo_frames == 4000  # TD3 takes the demonstrations alone
    for family in ("ddpg", "td3"):
        cfg = load_config(overrides=[*TINY, f"algo.family={family}", "algo.imitation.demo_frames=64",
                                     "algo.warmup_frames=0"])
        scenario = load_scenario(cfg)
        envs = [make_environment(cfg, scenario, direction=d) for d in ("forward", "backward")]
        algo = make_algorithm(cfg, envs)
        assert algo.collector_policy(0) is algo.policy  # nothing labels the collected states
        assert algo.pretrain() == {"demo_frames": 64.0}  # 2 envs x 4 boats x 8 steps
        assert len(algo.buffer) == 64
        sample = algo.buffer.sample()
        assert "expert_action" not in sample.keys()
        assert sample["direction"].unique().numel() == 2  # both directions are demonstrated
    with pytest.raises(ConfigError, match=r"algo.imitation.enabled .* is DDPG's"):
        cfg = load_config(overrides=[*TINY, "algo=td3", "algo.imitation.enabled=true", "algo.warmup_frames=0"])
        make_algorithm(cfg, [make_environment(cfg, load_scenario(cfg), direction="forward")])
    # the family switched on improved DDPG's default (labels on) says what to turn off
    cfg = load_config(overrides=[*(o for o in TINY if not o.startswith("algo.imitation.enabled")),
                                 "algo.family=td3", "algo.warmup_frames=0"])
    with pytest.raises(ConfigError, match=r"with algo.family=td3 set algo.imitation.enabled=false, as algo=td3 does$"):
        make_algorithm(cfg, [make_environment(cfg, load_scenario(cfg), direction="forward")])


def _tiny_preset_config(run, preset: str, *overrides: str):
    """``+experiment=preset`` on a 4-map pool with 2 held-out maps, for 600 frames of the tiny run."""
    return load_config(overrides=[
        f"+experiment={preset}", "scenario.generator.n_maps=4", "eval.suite_maps=2", *overrides,
        "eval.interval_episodes=1000", "checkpoint.interval_episodes=1000", "frames=600", "episodes=100000",
        f"run_dir={run}", *TINY, "algo.warmup_frames=0", "algo.actor_start_updates=4",
    ])


@pytest.mark.e2e
def test_the_traffic_generalist_trains_among_vessels_and_its_model_keeps_the_moving_prior(tmp_path):
    from usv_torchrl.controllers.moving_potential_field import MovingPotentialFieldPolicy
    from usv_torchrl.evaluate import load_actor

    run = tmp_path / "run"
    cfg = _tiny_preset_config(run, "generalist_traffic")
    pool, held_out, _ = load_map_pool(cfg)
    assert all(2 <= len(s.vessels) <= 8 for s in [*pool, *held_out])  # the traffic suite's vessel counts
    assert all(10 <= len(s.obstacles) <= 20 for s in pool)
    result = train(cfg)
    assert result["maps"] == 2 and result["encounters"] is not None  # the held-out maps have vessels
    actor, state = load_actor(export_actor(run, tmp_path / "actor.pt", note="test"))
    assert state["env_options"]["k_vessels"] == 3 and state["env_options"]["guidance"] == "route"
    assert isinstance(actor.prior, MovingPotentialFieldPolicy) and (actor.prior.k, actor.prior.k_vessels) == (8, 3)
    assert actor.prior.repulsive_gain == 0.2  # the route-guided gains, as apf_moving


@pytest.mark.e2e
def test_the_traffic_generalist_trains_among_currents_with_the_flow_sensor(tmp_path):
    from usv_torchrl.evaluate import load_actor

    run = tmp_path / "run"
    cfg = _tiny_preset_config(run, "generalist_traffic", "scenario.generator.current={speed_range:[0.2,0.6]}",
                              "env.observe_current=true")
    pool, held_out, _ = load_map_pool(cfg)
    assert all(s.current is not None and s.current.max_speed_bound <= 0.6 for s in [*pool, *held_out])
    assert all(2 <= len(s.vessels) <= 8 for s in pool)
    result = train(cfg)
    assert result["maps"] == 2 and result["encounters"] is not None
    actor, state = load_actor(export_actor(run, tmp_path / "actor.pt", note="test"))
    assert state["env_options"]["observe_current"] is True and state["env_options"]["k_vessels"] == 3
    assert actor.prior.observe_current and actor.prior.observation_dim == state["observation_dim"]


@pytest.mark.e2e
def test_the_water_generalist_trains_on_the_vo_prior_from_cached_priors_and_its_model_keeps_it(tmp_path):
    from usv_torchrl.controllers.velocity_obstacle import VelocityObstaclePolicy
    from usv_torchrl.evaluate import load_actor

    run = tmp_path / "run"
    cfg = _tiny_preset_config(run, "generalist_water")
    pool, held_out, _ = load_map_pool(cfg)
    assert all(s.current is not None and 2 <= len(s.vessels) <= 8 for s in [*pool, *held_out])
    result = train(cfg)
    assert result["maps"] == 2 and result["updates"] > 0
    actor, state = load_actor(export_actor(run, tmp_path / "actor.pt", note="test"))
    assert state["env_options"]["k_vessels"] == 8 and state["env_options"]["observe_current"] is True
    assert isinstance(actor.prior, VelocityObstaclePolicy) and (actor.prior.k, actor.prior.k_vessels) == (8, 8)
    assert actor.in_keys == ["observation"]  # the exported actor computes its prior itself
