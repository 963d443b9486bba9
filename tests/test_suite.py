"""Held-out evaluation suite: many maps in one batched rollout, per-map and aggregate metrics,
the contact sheet, the CLI, and loading exported actor files."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.data import Bounded

from usv_torchrl.config import AlgoConfig
from usv_torchrl.evaluate import EXPORTED_ACTOR_FORMAT, evaluate_suite, load_actor, suite_scenarios
from usv_torchrl.evaluation.suite import (
    AGGREGATE_KEYS,
    PER_MAP_KEYS,
    generated_suite,
    load_scenario_dir,
    reference_suite,
    suite_evaluation,
)
from usv_torchrl.planning import shortest_path
from usv_torchrl.plotting import plot_contact_sheet
from usv_torchrl.scenario import Circle, Scenario

ROOT = Path(__file__).resolve().parents[1]
CLI_ENV = os.environ | {"CI": "true", "OMP_NUM_THREADS": "1"}
ENV = {"k_nearest": 5, "min_speed": 0.2, "max_steps": 150}
OBS_DIM = 15 + 4 * 5


class _Constant(torch.nn.Module):
    """Always the same action (steering, throttle), whatever the observation."""

    def __init__(self, steering: float, throttle: float):
        super().__init__()
        self.register_buffer("action", torch.tensor([steering, throttle]))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.action.expand(*obs.shape[:-1], 2)


def constant_policy(steering: float = 0.0, throttle: float = 1.0) -> TensorDictModule:
    return TensorDictModule(_Constant(steering, throttle), in_keys=["observation"], out_keys=["action"])


# Start and goal on one horizontal line, 16 m apart; the boat starts facing the goal.
EMPTY = Scenario(size=(20, 20), start=(2, 10), goal=(18, 10), goal_radius=0.5, name="empty").validate()
# The same line with a disc right in front of the boat (its surface 4.5 m ahead).
BLOCKED = Scenario(size=(20, 20), start=(2, 10), goal=(18, 10), obstacles=(Circle((8.0, 10.0), 1.5),),
                   goal_radius=0.5, name="blocked").validate()


@pytest.fixture(scope="module")
def maps_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("maps")
    for i, s in enumerate(generated_suite(3, seed=11, n_obstacles=(3, 6))):
        s.to_yaml(d / f"{i:02d}_{s.name}.{'yml' if i == 2 else 'yaml'}")
    (d / "notes.txt").write_text("not a scenario")
    return d


# ------------------------------------------------------------------ maps


def test_generated_suite_is_named_and_reproducible():
    a, b = generated_suite(2, seed=5, n_obstacles=(3, 4)), generated_suite(2, seed=5, n_obstacles=(3, 4))
    assert [s.name for s in a] == ["heldout_5_0", "heldout_5_1"]
    assert a == b
    with pytest.raises(ValueError, match="n_maps"):
        generated_suite(0, seed=5)


def test_load_scenario_dir_sorted_and_clear_errors(maps_dir, tmp_path):
    scenarios = load_scenario_dir(maps_dir)
    assert [s.name for s in scenarios] == ["heldout_11_0", "heldout_11_1", "heldout_11_2"]  # sorted, .yml too
    missing = tmp_path / "nowhere"
    with pytest.raises(FileNotFoundError, match="nowhere.*does not exist"):
        load_scenario_dir(missing)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(FileNotFoundError, match="empty.*no scenario file"):
        load_scenario_dir(empty)
    (empty / "bad.yaml").write_text("size: [10, 10]\nstart: [1, 1]\n")
    with pytest.raises(ValueError, match="bad.yaml"):  # ScenarioError names the file
        load_scenario_dir(empty)
    # A file without a name is named after its stem.
    unnamed = tmp_path / "unnamed"
    unnamed.mkdir()
    Scenario(size=(20, 20), start=(2, 10), goal=(18, 10)).to_yaml(unnamed / "lake.yaml")
    assert load_scenario_dir(unnamed)[0].name == "lake"


def test_suite_scenarios_rejects_conflicting_sources(maps_dir):
    assert suite_scenarios() is None
    assert len(suite_scenarios(scenario_dir=str(maps_dir))) == 3
    with pytest.raises(ValueError, match="scenario_file=.*cannot be combined with scenario_dir="):
        suite_scenarios(scenario_file="x.yaml", scenario_dir=str(maps_dir))
    with pytest.raises(ValueError, match="cannot be combined with suite.n_maps="):
        suite_scenarios(scenario_file="x.yaml", suite={"n_maps": 2})
    with pytest.raises(ValueError, match="not both"):
        suite_scenarios(scenario_dir=str(maps_dir), suite={"n_maps": 2})
    generated = suite_scenarios(suite={"n_maps": 2, "seed": 3, "n_obstacles": [2, 3]})
    assert [s.name for s in generated] == ["heldout_3_0", "heldout_3_1"]


# ------------------------------------------------------------------ metrics


def test_suite_keys_and_counts(maps_dir):
    scenarios = load_scenario_dir(maps_dir)
    result = suite_evaluation(constant_policy(0.3, 1.0), scenarios, ENV, policy_name="turning")
    assert len(result.per_map) == 3 and len(result.trajectories) == 3
    for m, traj, s in zip(result.per_map, result.trajectories, scenarios):
        assert tuple(m) == PER_MAP_KEYS
        assert m["scenario"] == s.name
        assert [m["success"], m["collision"], m["timeout"]].count(True) == 1
        assert np.allclose(traj[0], s.start) and len(traj) == m["steps"] + 1
        assert m["reference_length"] == pytest.approx(shortest_path(s)[0])
    agg = result.aggregate
    assert set(AGGREGATE_KEYS) <= set(agg)
    assert agg["maps"] == 3 and agg["policy"] == "turning"
    assert agg["success_rate"] + agg["collision_rate"] + agg["timeout_rate"] == pytest.approx(1.0)
    assert agg["successes"] + agg["collisions"] + agg["timeouts"] == 3
    json.dumps(result.per_map, allow_nan=False)
    json.dumps(agg, allow_nan=False)


def test_straight_ahead_success_and_collision_in_one_batch():
    result = suite_evaluation(constant_policy(0.0, 1.0), [EMPTY, BLOCKED], ENV, policy_name="straight")
    free, hit = result.per_map
    # Speeds 0.8, 1, 1, ...: after step k the boat is at x = 2.8 + (k - 1). It enters the goal
    # disk (x = 17.5) on step 16 (16.8 -> 17.8), cut at 17.5; the plan appends the goal (18, 10):
    # a straight 16 m path, the reference itself.
    assert free["outcome"] == "success" and free["steps"] == 16
    assert np.allclose(result.trajectories[0][-1], [17.5, 10.0], atol=1e-5)
    assert free["path_length"] == pytest.approx(16.0, abs=1e-5)
    assert free["reference_length"] == pytest.approx(16.0, abs=1e-5)
    assert free["path_ratio"] == pytest.approx(1.0, abs=1e-6)
    assert free["final_goal_distance"] == pytest.approx(0.5, abs=1e-5)
    assert free["mean_abs_heading_change_deg"] == 0.0 and free["max_heading_change_deg"] == 0.0
    assert free["min_clearance"] is None  # no obstacle: inf, written as null
    # The disc's surface is at x = 6.5: step 5 (5.8 -> 6.8) runs into it.
    assert hit["outcome"] == "collision" and hit["collision"] and hit["steps"] == 5
    assert hit["path_length"] is None and hit["path_ratio"] is None
    assert hit["min_clearance"] <= 0.0
    agg = result.aggregate
    assert (agg["success_rate"], agg["collision_rate"], agg["timeout_rate"]) == (0.5, 0.5, 0.0)
    assert agg["median_path_ratio"] == pytest.approx(1.0, abs=1e-6)
    assert agg["p90_path_ratio"] == pytest.approx(1.0, abs=1e-6)


def test_hard_turn_into_the_obstacle_is_a_collision():
    # Full left rudder from the start (facing +x) curls into a disc placed on the left.
    side = Scenario(size=(20, 20), start=(2, 10), goal=(18, 10), obstacles=(Circle((4.0, 12.5), 1.0),),
                    goal_radius=0.5, name="left").validate()
    (m,) = suite_evaluation(constant_policy(1.0, 1.0), [side], ENV).per_map
    assert m["outcome"] == "collision"


def test_tiny_max_steps_is_a_timeout():
    result = suite_evaluation(constant_policy(0.0, 1.0), [EMPTY, EMPTY], ENV, max_steps=3)
    assert [m["outcome"] for m in result.per_map] == ["timeout", "timeout"]
    assert all(m["steps"] == 3 and m["path_length"] is None for m in result.per_map)
    assert result.aggregate["timeout_rate"] == 1.0 and result.aggregate["median_path_ratio"] is None
    assert result.aggregate["max_steps"] == 3


def test_observation_size_mismatch_is_reported():
    with pytest.raises(ValueError, match="observations of size 99"):
        suite_evaluation(constant_policy(), [EMPTY], ENV, observation_dim=99)


def test_reference_suite_is_the_lower_bound(maps_dir):
    scenarios = load_scenario_dir(maps_dir)
    result = reference_suite(scenarios)
    assert result.aggregate["success_rate"] == 1.0
    assert result.aggregate["median_path_ratio"] == 1.0 and result.aggregate["policy"] == "shortest_path"
    for m, traj, s in zip(result.per_map, result.trajectories, scenarios):
        assert m["path_ratio"] == 1.0 and m["path_length"] == m["reference_length"]
        assert np.array_equal(traj, shortest_path(s)[1])
        assert m["min_clearance"] > 0


def test_apf_on_the_open_lake():
    pf = pytest.importorskip("usv_torchrl.controllers.potential_field")
    from usv_torchrl.evaluation.suite import make_suite_env

    env = make_suite_env([EMPTY], {"k_nearest": 8})
    result = suite_evaluation(pf.PotentialFieldPolicy.from_env(env), [EMPTY], {}, env=env, policy_name="apf")
    assert result.per_map[0]["outcome"] == "success"
    assert result.per_map[0]["path_ratio"] == pytest.approx(1.0, abs=1e-3)


# ------------------------------------------------------------------ figure


def test_contact_sheet_is_written(tmp_path):
    result = suite_evaluation(constant_policy(0.0, 1.0), [EMPTY, BLOCKED, EMPTY], ENV)
    outcomes = result.outcomes[:2] + ["timeout"]
    out = plot_contact_sheet([EMPTY, BLOCKED, EMPTY], result.trajectories, outcomes, tmp_path / "a" / "sheet.png",
                             columns=2, title="straight")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 1000
    with pytest.raises(ValueError, match="2 trajectories"):
        plot_contact_sheet([EMPTY, BLOCKED, EMPTY], result.trajectories[:2], outcomes, tmp_path / "b.png")
    with pytest.raises(ValueError, match="unknown outcomes"):
        plot_contact_sheet([EMPTY], result.trajectories[:1], ["lost"], tmp_path / "c.png")


# ------------------------------------------------------------------ exported actors


def _export(path: Path, family: str, actor, algo_overrides=None) -> Path:
    algo = OmegaConf.to_container(OmegaConf.structured(AlgoConfig))
    algo.update(family=family, name=f"exported_{family}", actor_hidden=[16, 16], **(algo_overrides or {}))
    torch.save({
        "format": EXPORTED_ACTOR_FORMAT,
        "config": {"algo": algo},
        "observation_dim": OBS_DIM,
        "env_options": dict(ENV),
        "actor": actor.state_dict(),
        "trained": {"episodes": 0, "note": "test"},
    }, path)
    return path


def test_exported_actor_round_trip_and_suite(tmp_path, maps_dir):
    from usv_torchrl.agents import build_ddpg_agent

    torch.manual_seed(0)
    actor, _ = build_ddpg_agent(OBS_DIM, Bounded(-1.0, 1.0, shape=(2,)), actor_hidden=(16, 16), critic_hidden=(8,))
    path = _export(tmp_path / "actor.pt", "ddpg", actor)
    loaded, state = load_actor(path)
    obs = TensorDict({"observation": torch.randn(32, OBS_DIM)}, batch_size=[32])
    with torch.no_grad():
        torch.testing.assert_close(loaded(obs.clone())["action"], actor(obs.clone())["action"], rtol=0, atol=0)
    assert state["trained"]["note"] == "test"

    result = evaluate_suite(path, load_scenario_dir(maps_dir), out_dir=tmp_path / "out")
    agg = result.aggregate
    assert agg["policy"] == "exported_ddpg" and agg["maps"] == 3 and agg["checkpoint"] == str(path)
    suite_dir = tmp_path / "out" / "suite"
    assert json.loads((suite_dir / "aggregate.json").read_text())["maps"] == 3
    assert len(json.loads((suite_dir / "per_map.json").read_text())) == 3
    assert (suite_dir / "contact_sheet.png").stat().st_size > 1000
    with pytest.raises(ValueError, match="only applies to checkpoint=apf"):
        evaluate_suite(path, [EMPTY], k_nearest=3)


def test_export_actor_output_loads(tmp_path):
    checkpoint_mod = pytest.importorskip("usv_torchrl.training.checkpoint")
    if not hasattr(checkpoint_mod, "export_actor"):
        pytest.skip("no export_actor in usv_torchrl.training.checkpoint")
    from usv_torchrl.agents import build_ddpg_agent

    torch.manual_seed(2)
    actor, _ = build_ddpg_agent(OBS_DIM, Bounded(-1.0, 1.0, shape=(2,)), actor_hidden=(16, 16), critic_hidden=(8,))
    algo = OmegaConf.to_container(OmegaConf.structured(AlgoConfig))
    algo.update(actor_hidden=[16, 16], critic_hidden=[8])
    training = {  # the parts of a training checkpoint the exporter reads
        "config": {"algo": algo, "seed": 0, "eval": {"meet_radius": 1.0}},
        "observation_dim": OBS_DIM, "env_options": dict(ENV), "scenario": EMPTY.to_dict(),
        "algorithm": {"actor": actor.state_dict()}, "counters": {"train_episodes": 3},
    }
    torch.save(training, tmp_path / "last.pt")
    path = checkpoint_mod.export_actor(tmp_path / "last.pt", tmp_path / "exported.pt")
    loaded, state = load_actor(path)
    assert state["format"] == EXPORTED_ACTOR_FORMAT
    obs = TensorDict({"observation": torch.randn(8, OBS_DIM)}, batch_size=[8])
    with torch.no_grad():
        torch.testing.assert_close(loaded(obs.clone())["action"], actor(obs.clone())["action"], rtol=0, atol=0)


@pytest.mark.e2e
def test_exported_directional_actor_and_bad_format(tmp_path):
    from usv_torchrl.algorithms.cper_maddpg import CPERAlgoConfig, DirectionalActor, build_agent_actor

    algo = CPERAlgoConfig(actor_hidden=[16, 16], critic_hidden=[8], activation="relu")
    torch.manual_seed(1)
    actor = DirectionalActor(build_agent_actor(OBS_DIM, algo, "cpu"), build_agent_actor(OBS_DIM, algo, "cpu"))
    path = _export(tmp_path / "cper.pt", "cper_maddpg", actor)
    loaded, _ = load_actor(path)
    td = TensorDict({"observation": torch.randn(4, OBS_DIM), "direction": torch.tensor([[0], [1], [0], [1]])}, [4])
    with torch.no_grad():
        torch.testing.assert_close(loaded(td.clone())["action"], actor(td.clone())["action"], rtol=0, atol=0)

    state = torch.load(path, weights_only=False)
    state["format"] = "usv_torchrl.actor/99"
    torch.save(state, tmp_path / "future.pt")
    with pytest.raises(ValueError, match="unsupported actor file format"):
        load_actor(tmp_path / "future.pt")


# ------------------------------------------------------------------ CLI


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "usv_torchrl.evaluate", *args], cwd=ROOT, env=CLI_ENV,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.e2e
def test_cli_reference_suite_end_to_end(maps_dir, tmp_path):
    proc = _cli("checkpoint=shortest_path", f"scenario_dir={maps_dir}", f"out_dir={tmp_path}")
    assert proc.returncode == 0, proc.stderr
    agg = json.loads(proc.stdout.strip().splitlines()[-1])
    assert {"maps", "success_rate", "collision_rate", "median_path_ratio"} <= set(agg)
    assert agg["maps"] == 3 and agg["success_rate"] == 1.0 and agg["median_path_ratio"] == 1.0
    suite_dir = tmp_path / "suite"
    assert json.loads((suite_dir / "aggregate.json").read_text()) == agg
    assert [m["scenario"] for m in json.loads((suite_dir / "per_map.json").read_text())] == [
        "heldout_11_0", "heldout_11_1", "heldout_11_2"]
    assert (suite_dir / "contact_sheet.png").stat().st_size > 1000


@pytest.mark.e2e
def test_cli_missing_dir_is_a_clear_error(tmp_path):
    proc = _cli("checkpoint=shortest_path", f"scenario_dir={tmp_path / 'nowhere'}", f"out_dir={tmp_path}")
    assert proc.returncode != 0
    assert "nowhere" in proc.stderr and "does not exist" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_first_done_step_is_the_end_of_each_boats_first_episode():
    from tensordict import TensorDict

    from usv_torchrl.evaluation.suite import first_done_step

    done = torch.tensor([[0, 1, 0, 1], [0, 0, 0, 0], [1, 0, 0, 0]], dtype=torch.bool).unsqueeze(-1)
    td = TensorDict({"next": TensorDict({"done": done}, [3, 4])}, [3, 4])
    assert first_done_step(td).tolist() == [1, 3, 0]  # never done: the last step


# ------------------------------------------------------------------ named suites


def _evaluate_config(*overrides: str, checkpoint: str = "apf"):
    from hydra import compose, initialize_config_dir

    from usv_torchrl.config import register_configs

    register_configs()
    with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
        return compose("evaluate", overrides=[*overrides, f"checkpoint={checkpoint}"])


def test_the_default_suite_is_todays_generated_maps():
    cfg = _evaluate_config()
    assert OmegaConf.to_container(cfg.suite) == {
        "name": "generated", "files": None, "generator": "obstacles", "n_maps": 0, "seed": 2026,
        "size": [20.0, 20.0], "n_obstacles": [20, 40], "kinds": ["circle", "rect", "triangle"],
        "radius_range": [0.4, 1.5], "traffic": None, "current": None, "max_steps": None,
        "guidance_margin": None,
    }
    assert suite_scenarios(suite=cfg.suite) is None  # off until suite.n_maps > 0
    on = _evaluate_config("suite.n_maps=2", "suite.seed=3", "suite.n_obstacles=[2,3]")
    assert suite_scenarios(suite=on.suite) == generated_suite(2, seed=3, n_obstacles=(2, 3))


def test_every_suite_file_names_itself_and_shipped_ones_follow_the_contract():
    from usv_torchrl.resources import conf_dir

    names = sorted(p.stem for p in (conf_dir() / "suite").glob("*.yaml"))
    assert names == ["currents", "generated", "imazu", "real_waters", "traffic"]
    for name in names:
        text = (conf_dir() / "suite" / f"{name}.yaml").read_text()
        assert text.startswith("# @package suite\n")
        suite = _evaluate_config(f"suite={name}").suite
        assert suite.name == name
        if suite.files is not None:
            assert suite.files == f"suites/{name}" and suite.generator is None
            assert sorted((conf_dir() / suite.files).glob("*.yaml"))


def test_named_suites_load_their_maps():
    imazu = suite_scenarios(suite=_evaluate_config("suite=imazu").suite)
    assert [s.name for s in imazu] == [f"imazu_{n:02d}" for n in range(1, 23)]
    traffic = suite_scenarios(suite=_evaluate_config("suite=traffic", "suite.n_maps=3").suite)
    assert [s.name for s in traffic] == ["traffic_2027_0", "traffic_2027_1", "traffic_2027_2"]
    assert all(2 <= len(s.vessels) <= 8 and 10 <= s.n_obstacles <= 20 and s.current is None for s in traffic)
    currents = suite_scenarios(suite=_evaluate_config("suite=currents", "suite.n_maps=3").suite)
    assert [s.name for s in currents] == ["currents_2028_0", "currents_2028_1", "currents_2028_2"]
    assert all(s.vessels == () and 1 <= len(s.current.vortices) <= 3 for s in currents)
    assert all(0.2 - 0.01 <= s.current.max_speed_bound <= 0.6 for s in currents)


def test_traffic_and_current_suites_are_laid_on_each_maps_shortest_path():
    from usv_torchrl.evaluation.suite import current_suite, still_water, traffic_suite
    from usv_torchrl.scenario import random_traffic
    from usv_torchrl.scenario.currents import random_current

    traffic = traffic_suite(2, 5, {"n_vessels": [2, 3]}, n_obstacles=(3, 5))
    assert traffic == traffic_suite(2, 5, {"n_vessels": [2, 3]}, n_obstacles=(3, 5))
    plain = [still_water(s) for s in traffic]
    assert [s.name for s in plain] == ["traffic_5_0", "traffic_5_1"] and all(s.n_obstacles >= 3 for s in plain)
    for i, (s, p) in enumerate(zip(traffic, plain)):
        assert s == random_traffic(p, [5, i, 13], n_vessels=[2, 3], track=shortest_path(p)[1])
    currents = current_suite(2, 5, {"n_vortices": 1}, n_obstacles=(3, 5))
    for i, s in enumerate(currents):
        p = still_water(s)
        assert s == random_current(p, [5, i, 17], n_vortices=1, track=shortest_path(p)[1])


@pytest.mark.parametrize("suite, message", [
    ({"name": "imazu", "files": "suites/imazu", "generator": None, "n_maps": 5},
     "suite.n_maps= only applies to generated suites: suite imazu is the files of "),
    ({"name": "mine", "files": "suites/imazu", "generator": "traffic"},
     "suite mine: give suite.files (shipped scenario files) or suite.generator (generated maps), not both"),
    ({"name": "mine", "files": None, "generator": None},
     "suite mine: give suite.files (shipped scenario files) or suite.generator (generated maps), one of them"),
    ({"name": "mine", "generator": "waves", "n_maps": 2}, "suite.generator must be one of obstacles, traffic, "
                                                         "currents, got 'waves'"),
    ({"name": "mine", "generator": "obstacles", "n_maps": 2, "traffic": {"n_vessels": 2}},
     "suite.traffic only applies to suite.generator=traffic (suite mine has generator=obstacles)"),
    ({"name": "mine", "generator": "traffic", "n_maps": 2, "traffic": {"n_vesels": 2}},
     "suite.traffic.n_vesels: unknown key (random_traffic takes n_vessels, encounters, speed_range, "
     "radius_range, boat_speed, meet_fraction)"),
    ({"name": "mine", "generator": "currents", "n_maps": 2, "current": [1]},
     "suite.current must be a mapping of random_current arguments, got [1]"),
    ({"name": "mine", "generator": "currents", "n_maps": 1, "current": {"speed_range": [0.2, 0.9]}},
     "speed_range reaches 0.9 m/s, beyond 0.6 x boat_speed 1"),
    ({"name": "mine", "generator": "traffic", "n_maps": 0}, "suite mine: suite.n_maps must be >= 1, got 0"),
])
def test_bad_suite_configs_name_the_key(suite, message):
    with pytest.raises(ValueError) as info:
        suite_scenarios(suite=suite)
    assert str(info.value).startswith(message), str(info.value)


def test_a_named_suite_conflicts_with_other_map_sources(maps_dir):
    with pytest.raises(ValueError, match="^give either scenario_dir= or suite=imazu, not both$"):
        suite_scenarios(scenario_dir=str(maps_dir), suite={"name": "imazu", "files": "suites/imazu"})
    with pytest.raises(ValueError, match="^scenario_file= evaluates one map and cannot be combined with suite=traffic"):
        suite_scenarios(scenario_file="x.yaml", suite={"name": "traffic", "generator": "traffic", "n_maps": 2})


def test_every_suite_aggregate_has_the_traffic_keys():
    agg = evaluate_suite("shortest_path", [EMPTY]).aggregate
    assert {k: agg[k] for k in ("vessel_collision_rate", "encounters", "colregs_compliance_rate",
                                "near_miss_rate")} == dict.fromkeys(("vessel_collision_rate", "encounters",
                                                                     "colregs_compliance_rate", "near_miss_rate"))


def test_contact_sheet_draws_each_maps_vessel_tracks_for_its_episode(tmp_path, monkeypatch):
    from usv_torchrl.plotting import contact_sheet
    from usv_torchrl.scenario import Vessel

    lane = Scenario(size=(20, 20), start=(2, 10), goal=(18, 10), vessels=(Vessel((2, 2), 0.0, 0.5, 0.5),),
                    name="lane").validate()
    with pytest.raises(ValueError, match="1 scenarios but 2 vessel_seconds"):
        plot_contact_sheet([lane], [np.array([[2.0, 10.0]])], ["timeout"], tmp_path / "x.png", vessel_seconds=[1, 2])
    drawn, real = [], contact_sheet.draw_scenario
    monkeypatch.setattr(contact_sheet, "draw_scenario",
                        lambda ax, s, **kw: drawn.append(kw["vessel_seconds"]) or real(ax, s, **kw))
    result = evaluate_suite("apf_route", [lane, lane], out_dir=tmp_path, max_steps=7)
    assert [m["steps"] for m in result.per_map] == [7, 7] and drawn == [7.0, 7.0]  # dt 1 s


@pytest.mark.e2e
def test_cli_named_suite_end_to_end_and_an_unknown_name(tmp_path):
    proc = _cli("checkpoint=shortest_path", "suite=imazu", f"out_dir={tmp_path}")
    assert proc.returncode == 0, proc.stderr
    agg = json.loads(proc.stdout.strip().splitlines()[-1])
    assert {"maps", "success_rate", "collision_rate", "near_miss_rate", "colregs_compliance_rate",
            "median_path_ratio"} <= set(agg)
    assert agg["maps"] == 22 and agg["success_rate"] == 1.0 and agg["source"].startswith("suite=imazu: the files of")
    assert (tmp_path / "suite" / "contact_sheet.png").stat().st_size > 1000
    proc = _cli("checkpoint=shortest_path", "suite=nope", f"out_dir={tmp_path}")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == ("usv_torchrl.evaluate: error: In 'evaluate': Could not find 'suite/nope' Available "
                           "options in 'suite': currents generated imazu real_waters traffic\n")


def test_a_suite_may_carry_its_rollout_length_and_max_steps_overrides_it():
    from usv_torchrl.evaluate import _suite_max_steps

    assert _evaluate_config("suite=real_waters").suite.max_steps == 4000  # km-long paths at 1 m/s
    assert _suite_max_steps(_evaluate_config("suite=real_waters")) == 4000
    assert _suite_max_steps(_evaluate_config("suite=real_waters", "max_steps=50")) == 50
    assert _suite_max_steps(_evaluate_config("suite=imazu")) is None  # the env options' own


def test_a_suite_may_carry_its_route_margin_and_guidance_margin_overrides_it():
    from usv_torchrl.errors import ConfigError
    from usv_torchrl.evaluate import _guidance_margin

    assert _evaluate_config("suite=real_waters").suite.guidance_margin == 1.0  # the prior's repulsion range
    assert _guidance_margin(_evaluate_config("suite=real_waters")) == 1.0
    assert _guidance_margin(_evaluate_config("suite=imazu")) is None  # the policy's own
    assert _guidance_margin(_evaluate_config("suite=real_waters", "guidance_margin=0.4", checkpoint="apf_route")) == 0.4
    assert _guidance_margin(_evaluate_config("guidance_margin=2", checkpoint="generalist")) == 2.0
    with pytest.raises(ConfigError, match=r"^guidance_margin= only applies to route-guided policies \(apf_route, a "
                       r"checkpoint trained with env.guidance=route\): checkpoint=path_follower plans no route$"):
        _guidance_margin(_evaluate_config("suite=real_waters", "guidance_margin=1", checkpoint="path_follower"))
    with pytest.raises(ConfigError, match=r"^guidance_margin= must be >= 0, got -0.5$"):
        _guidance_margin(_evaluate_config("guidance_margin=-0.5", checkpoint="apf_route"))


def test_the_route_margin_reaches_route_guided_policies_only_and_the_aggregate_names_it():
    from usv_torchrl.evaluate import with_guidance_margin

    plain = {"guidance": "none", "guidance_margin": 0.4}
    assert with_guidance_margin(plain, 1.0) is plain  # nothing to plan: unchanged
    routed = {"guidance": "route", "guidance_margin": 0.4}
    assert with_guidance_margin(routed, 1.0) == {"guidance": "route", "guidance_margin": 1.0}
    assert routed["guidance_margin"] == 0.4 and with_guidance_margin(routed, None) is routed
    assert evaluate_suite("apf_route", [EMPTY], max_steps=5, guidance_margin=1.5).aggregate["guidance_margin"] == 1.5
    assert evaluate_suite("apf_route", [EMPTY], max_steps=5).aggregate["guidance_margin"] == 0.4  # its own
    tracker = evaluate_suite("path_follower", [EMPTY], max_steps=5, guidance_margin=1.5)
    assert tracker.aggregate["guidance_margin"] is None
    assert evaluate_suite("shortest_path", [EMPTY]).aggregate["guidance_margin"] is None


def test_the_shipped_generalist_grazes_vancouver_2_on_the_training_margin_and_arrives_on_the_suites():
    # The real-waters suite's one collision at the training maps' 0.4 m (docs/scenarios.md, "Real
    # waters"): the route hugs the narrow mouth of False Creek; at the suite's 1.0 m it arrives.
    vancouver_2 = Scenario.from_yaml(ROOT / "conf/suites/real_waters/vancouver_2.yaml")
    tight = evaluate_suite("generalist", [vancouver_2], max_steps=1200, guidance_margin=0.4).per_map[0]
    assert (tight["outcome"], tight["steps"]) == ("collision", 721) and -0.05 < tight["min_clearance"] < 0
    wide = evaluate_suite("generalist", [vancouver_2], max_steps=1200, guidance_margin=1.0).per_map[0]
    assert wide["outcome"] == "success" and wide["min_clearance"] > 0.3 and wide["path_ratio"] < 1.01


def test_the_aggregate_source_names_the_suite():
    from usv_torchrl.evaluate import _suite_source

    assert _suite_source(_evaluate_config("suite.n_maps=200")) == (
        "generated: n_maps=200 seed=2026 size=[20.0, 20.0] n_obstacles=[20, 40] kinds=['circle', 'rect', "
        "'triangle'] radius_range=[0.4, 1.5]")  # as before the suite group
    assert _suite_source(_evaluate_config("suite=currents")) == (
        "suite=currents: generated currents n_maps=100 seed=2028 size=[20.0, 20.0] n_obstacles=[10, 20] "
        "kinds=['circle', 'rect', 'triangle'] radius_range=[0.4, 1.5] current={'n_vortices': [1, 3], "
        "'speed_range': [0.2, 0.6]}")
    assert _suite_source(_evaluate_config("suite=imazu")) == f"suite=imazu: the files of {ROOT / 'conf/suites/imazu'}"


@pytest.mark.e2e
def test_the_currents_suite_defeats_the_route_following_field_on_a_fifth_of_its_maps():
    # the suite's contract (issue 13): strong enough that checkpoint=apf_route fails on >= 20%
    agg = evaluate_suite("apf_route", suite_scenarios(suite=_evaluate_config("suite=currents").suite)).aggregate
    assert agg["maps"] == 100 and agg["success_rate"] <= 0.8


def test_a_shipped_suite_needs_only_its_name_and_files(maps_dir):
    from usv_torchrl.config import SuiteConfig

    minimal = dict(dataclasses.asdict(SuiteConfig()), name="mine", files=str(maps_dir))  # what suite=mine composes
    assert [s.name for s in suite_scenarios(suite=minimal)] == ["heldout_11_0", "heldout_11_1", "heldout_11_2"]


def test_named_suite_config_replaces_a_generated_suites_count_and_seed():
    from usv_torchrl.evaluation.suite import named_suite_config, suite_maps

    plain = named_suite_config("traffic")
    assert (plain["n_maps"], plain["seed"]) == (200, 2027)
    small = named_suite_config("traffic", n_maps=3, seed=7002)
    assert {k: v for k, v in small.items() if k not in ("n_maps", "seed")} == \
        {k: v for k, v in plain.items() if k not in ("n_maps", "seed")}
    assert [s.name for s in suite_maps(small)] == ["traffic_7002_0", "traffic_7002_1", "traffic_7002_2"]
    # a suite of shipped files has no count or seed to replace: all 22 cases
    assert named_suite_config("imazu", n_maps=3, seed=1) == named_suite_config("imazu")
