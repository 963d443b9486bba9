"""The training entry point end to end: ``usv_torchrl.train.train`` and the two CLIs, on tiny settings.

What a run must leave behind, that bad settings fail before any training, and that a stopped
run (finished, or killed with SIGTERM) continues with ``resume=`` as if it had never stopped.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

import usv_torchrl.algorithms.ddpg as ddpg_mod
import usv_torchrl.train as train_mod
from usv_torchrl.agents import get_noise_module
from usv_torchrl.envs.rewards import REWARD_TERMS
from usv_torchrl.evaluation.greedy import EVAL_KEYS
from usv_torchrl.training.checkpoint import (
    load_checkpoint,
    rng_state,
    save_checkpoint,
    seed_everything,
    set_rng_state,
)
from usv_torchrl.training.factories import (
    load_config,
    load_scenario,
    make_collectors,
    make_ddpg_agent,
    make_environment,
    make_exploration,
)
from usv_torchrl.training.run import collector_state, restore_collector

from conftest import TINY_RUN

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.e2e  # every test here trains or runs a CLI

TINY = [*TINY_RUN, "episodes=10", "eval.interval_episodes=5", "logger=csv"]
EPISODE_HEADER = (
    ["episode", "phase", "direction", "return", "steps", "success", "collision"]
    + [f"term_{k}" for k in REWARD_TERMS]
    + ["frames", "updates", "wall_time"]
)
MODES = ("joined", "forward", "backward", "failed")
FIGURES = ("path", "returns", "steering_distance", "xy_per_step")
CLI_ENV = os.environ | {"CI": "true", "OMP_NUM_THREADS": "1"}


def _cfg(*overrides: str):
    return load_config(overrides=TINY + list(overrides))


def _rows(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _header(path: Path) -> list[str]:
    with path.open(newline="") as f:
        return next(csv.reader(f))


def _without_wall_time(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rows]


def _check_metrics(m: dict) -> None:
    assert set(EVAL_KEYS) <= set(m), set(EVAL_KEYS) - set(m)
    assert m["mode"] in MODES
    assert isinstance(m["success"], bool)
    assert m["success"] == (m["mode"] != "failed")
    assert m["reference_length"] > 0
    if m["success"]:
        assert m["path_length"] >= m["reference_length"] - 1e-6
        assert m["path_ratio"] == pytest.approx(m["path_length"] / m["reference_length"])
    else:
        assert m["path_length"] is None and m["path_ratio"] is None


def _cli(module: str, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", module, *args], cwd=ROOT, env=CLI_ENV, capture_output=True, text=True,
        timeout=timeout,
    )


def _last_json_line(stdout: str) -> dict:
    return json.loads(stdout.strip().splitlines()[-1])


def _same_tensors(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


# ------------------------------------------------------------------ end to end, from Python


@pytest.fixture(scope="module", params=["open_20x20", "paper_20x20"])
def run(request, tmp_path_factory):
    run_dir = tmp_path_factory.mktemp(f"run_{request.param}")
    final = train_mod.train(_cfg(f"scenario={request.param}", f"run_dir={run_dir}"))
    return request.param, run_dir, final


def test_train_returns_the_evaluation_metrics(run):
    scenario, _, final = run
    _check_metrics(final)
    assert final["scenario"] == scenario
    assert isinstance(final["convergence"], dict)
    assert final["convergence"]["train_episodes"] == final["episodes"] >= 10
    assert final["frames"] > 0 and final["updates"] > 0
    json.dumps(final)  # the CLI prints it as JSON


def test_run_directory_holds_every_output(run):
    scenario, run_dir, final = run
    for name in ("config.yaml", "episodes.csv", "evals.csv", "eval.json", "checkpoints/last.pt"):
        assert (run_dir / name).is_file(), name
    assert not list(run_dir.rglob("*.tmp"))
    saved = OmegaConf.load(run_dir / "config.yaml")
    assert saved.scenario.name == scenario and saved.env.num_envs == 4 and saved.episodes == 10
    assert json.loads((run_dir / "eval.json").read_text()) == json.loads(json.dumps(final))
    for name in FIGURES:
        png = run_dir / "figures" / f"{name}.png"
        assert png.is_file() and png.stat().st_size > 1000, name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # TorchRL's CSVLogger: one "step,value" file per scalar.
    scalars = run_dir / "logs" / "scalars"
    for name in ("train/episode_return", "train/exploration", "train/loss_value", "eval/max_heading_change_deg"):
        f = scalars / f"{name}.csv"
        assert f.is_file() and f.read_text().strip(), name
    state = load_checkpoint(run_dir)
    assert state["counters"]["frames"] == final["frames"]
    assert state["counters"]["updates"] == final["updates"]
    assert state["counters"]["train_episodes"] == final["episodes"]


def test_best_checkpoint_is_the_best_evaluation_and_apart_from_the_last(run):
    _, run_dir, final = run
    best = final["best_evaluation"]
    rows = _rows(run_dir / "evals.csv")
    chosen = next(r for r in rows if int(r["frames"]) == best["frames"])

    def rank(r):  # the forward boat alone arriving first, then its path
        arrived = r["forward_outcome"] == "success"
        return (arrived, -float(r["forward_path_ratio"]) if arrived else -float("inf"))

    assert rank(chosen) == max(rank(r) for r in rows)
    assert all(rank(r) < rank(chosen) for r in rows[: rows.index(chosen)])  # a tie keeps the earlier one
    state = load_checkpoint(best["checkpoint"])
    assert state["counters"]["frames"] == best["frames"] and state["best"]["frames"] == best["frames"]
    assert load_checkpoint(run_dir)["counters"]["frames"] == final["frames"]  # last.pt: the end of the run
    assert all(r["forward_outcome"] in ("success", "collision", "timeout") for r in rows)


def test_episodes_csv(run):
    _, run_dir, final = run
    path = run_dir / "episodes.csv"
    assert _header(path) == EPISODE_HEADER
    rows = _rows(path)
    assert [int(r["episode"]) for r in rows] == list(range(len(rows)))
    phases = [r["phase"] for r in rows]
    assert set(phases) == {"warmup", "train"}
    first_train = phases.index("train")
    assert set(phases[first_train:]) == {"train"}  # warm-up first, then training
    assert phases.count("train") == final["episodes"] and phases.count("warmup") == final["warmup_episodes"]
    assert all(int(r["updates"]) == 0 for r in rows[:first_train])
    assert all(int(r["updates"]) > 0 for r in rows[first_train:])
    assert all(int(r["frames"]) <= 64 for r in rows[:first_train])
    frames = [int(r["frames"]) for r in rows]
    assert frames == sorted(frames) and frames[-1] == final["frames"]
    assert {r["direction"] for r in rows} == {"forward", "backward"}
    for r in rows:
        assert 1 <= int(r["steps"]) <= 30
        assert r["success"] in ("True", "False") and r["collision"] in ("True", "False")
        assert float(r["return"]) == pytest.approx(sum(float(r[f"term_{k}"]) for k in REWARD_TERMS), abs=1e-3)
        # Each episode ends in exactly one way: goal, collision or the step limit.
        ended_early = (r["success"] == "True") + (r["collision"] == "True")
        assert ended_early == 1 or int(r["steps"]) == 30


def test_evals_csv(run):
    _, run_dir, final = run
    rows = _rows(run_dir / "evals.csv")
    assert len(rows) >= 2  # every 5 training episodes, and the final one
    assert {"episode", "frames", "updates", "success", "mode", "path_length", "path_ratio"} <= set(rows[0])
    assert all(r["mode"] in MODES for r in rows)
    assert [int(r["frames"]) for r in rows] == sorted(int(r["frames"]) for r in rows)
    last = rows[-1]
    assert int(last["frames"]) == final["frames"] and last["mode"] == final["mode"]
    assert last["success"] == str(final["success"])


def test_one_collector_searches_forward_only(tmp_path):
    final = train_mod.train(_cfg("scenario=open_20x20", "algo.collectors=1", f"run_dir={tmp_path}"))
    _check_metrics(final)
    rows = _rows(tmp_path / "episodes.csv")
    assert rows and {r["direction"] for r in rows} == {"forward"}


# ------------------------------------------------------------------ the CLIs


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cli")
    run_dir = tmp / "run"
    proc = _cli("usv_torchrl.train", *TINY, "scenario=paper_20x20", f"run_dir={run_dir}",
                f"hydra.run.dir={tmp / 'hydra'}")
    return run_dir, proc


def test_cli_train(cli_run):
    run_dir, proc = cli_run
    assert proc.returncode == 0, proc.stderr[-3000:]
    final = _last_json_line(proc.stdout)
    _check_metrics(final)
    assert "convergence" in final
    assert (run_dir / "checkpoints" / "last.pt").is_file()
    assert json.loads((run_dir / "eval.json").read_text()) == final


def test_cli_evaluate_on_a_map_it_was_not_trained_on(cli_run, tmp_path):
    run_dir, train_proc = cli_run
    assert train_proc.returncode == 0
    out = tmp_path / "eval"
    proc = _cli(
        "usv_torchrl.evaluate", f"checkpoint={run_dir}", f"scenario_file={ROOT / 'conf/scenario/map_15x15_50.yaml'}",
        f"out_dir={out}", f"hydra.run.dir={tmp_path / 'hydra'}",
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = _last_json_line(proc.stdout)
    _check_metrics(metrics)
    assert metrics["scenario"] == "map_15x15_50"
    assert json.loads((out / "eval.json").read_text()) == metrics
    assert (out / "path.png").is_file() and (out / "path.png").stat().st_size > 1000


# ------------------------------------------------------------------ bad settings fail fast


@pytest.mark.parametrize("override, key", [("algo.tua=0.1", "algo.tua"), ("algo.tau=abc", "algo.tau")])
def test_bad_override_names_the_key(override, key):
    from hydra.errors import ConfigCompositionException

    with pytest.raises(ConfigCompositionException) as info:
        _cfg(override)
    message = f"{info.value} {info.value.__cause__}"
    assert key in message


def test_bad_collector_count(tmp_path):
    with pytest.raises(ValueError, match="algo.collectors"):
        train_mod.train(_cfg("algo.collectors=3", f"run_dir={tmp_path}"))
    assert not (tmp_path / "episodes.csv").exists()


def test_missing_scenario_file(tmp_path):
    with pytest.raises((ValueError, OSError), match="missing.yaml"):
        train_mod.train(_cfg("scenario_file=missing.yaml", f"run_dir={tmp_path}"))
    assert not (tmp_path / "episodes.csv").exists()


def test_a_run_directory_is_not_overwritten(tmp_path):
    train_mod.train(_cfg("scenario=open_20x20", "episodes=2", f"run_dir={tmp_path}"))
    names = ("config.yaml", "episodes.csv", "evals.csv", "eval.json")
    before = {name: (tmp_path / name).read_bytes() for name in names}
    with pytest.raises(FileExistsError, match="resume="):
        train_mod.train(_cfg("scenario=paper_20x20", "episodes=3", f"run_dir={tmp_path}"))
    assert {name: (tmp_path / name).read_bytes() for name in before} == before


# ------------------------------------------------------------------ resume


def test_resume_loads_the_checkpoint(tmp_path):
    """Resuming a finished run with the same episode budget trains nothing more: the weights,
    counters and episode log it saves again are the ones it loaded."""
    first = train_mod.train(_cfg("scenario=open_20x20", f"run_dir={tmp_path}"))
    state = load_checkpoint(tmp_path)
    episodes = (tmp_path / "episodes.csv").read_text()
    again = train_mod.train(_cfg(f"resume={tmp_path}"))
    resumed = load_checkpoint(tmp_path)
    assert _same_tensors(resumed["algorithm"]["actor"], state["algorithm"]["actor"])
    assert _same_tensors(resumed["algorithm"]["noise"], state["algorithm"]["noise"])
    counters = {k: v for k, v in state["counters"].items() if k != "wall_time"}
    assert {k: resumed["counters"][k] for k in counters} == counters
    assert (tmp_path / "episodes.csv").read_text() == episodes
    for k in EVAL_KEYS:
        assert again[k] == first[k], k


# The replay buffer is checkpointed too, so that a resumed run can equal an uninterrupted one.
EXACT = ["scenario=paper_20x20", "episodes=25", "checkpoint.save_buffer=true"]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("uninterrupted")
    final = train_mod.train(_cfg(*EXACT, f"run_dir={run_dir}"))
    return run_dir, final


def test_resume_continues_like_an_uninterrupted_run(tmp_path, uninterrupted):
    """A run stopped by its frame budget and resumed without it equals a run never stopped:
    same episode log (counters and episode numbers continue, no gap, no duplicate) and weights."""
    a, (b, straight) = tmp_path / "a", uninterrupted
    train_mod.train(_cfg(*EXACT, "frames=160", f"run_dir={a}"))
    stopped = load_checkpoint(a)["counters"]
    assert stopped["frames"] == 160 and stopped["train_episodes"] < 25
    n_before = len(_rows(a / "episodes.csv"))
    assert n_before == stopped["episodes"]

    resumed = train_mod.train(_cfg(*EXACT, "frames=null", f"resume={a}"))
    rows = _rows(a / "episodes.csv")
    assert [int(r["episode"]) for r in rows] == list(range(len(rows)))
    new = rows[n_before:]
    assert new and int(new[0]["frames"]) > stopped["frames"] and int(new[0]["updates"]) >= stopped["updates"]
    assert resumed["frames"] > stopped["frames"] and resumed["episodes"] >= 25

    assert _without_wall_time(rows) == _without_wall_time(_rows(b / "episodes.csv"))
    for k in ("frames", "updates", "episodes", "warmup_episodes"):
        assert resumed[k] == straight[k], k
    assert _same_tensors(load_checkpoint(a)["algorithm"]["actor"], load_checkpoint(b)["algorithm"]["actor"])


def _pieces(cfg, seed: int):
    """Environments, actor, noise and collectors built as ``train`` builds them."""
    seed_everything(seed)
    scenario = load_scenario(cfg)
    envs = [make_environment(cfg, scenario, direction=d) for d in ("forward", "backward")]
    for i, env in enumerate(envs):
        env.set_seed(seed * 1000 + i)
    actor, _ = make_ddpg_agent(cfg, envs[0])
    policy = make_exploration(cfg, actor, envs[0])
    return envs, actor, get_noise_module(policy), make_collectors(cfg, policy, scenario, envs=envs)


def test_resume_reproduces_the_next_collector_batch(tmp_path):
    # Short episodes and a random initial heading: resets and the env's own RNG are exercised.
    cfg = _cfg("scenario=paper_20x20", "env.max_steps=3", "env.initial_heading_noise_deg=20")
    envs, actor, noise, collectors = _pieces(cfg, seed=0)
    iters = [iter(c) for c in collectors]
    for _ in range(3):  # two random warm-up batches per collector, then the noisy policy
        for it in iters:
            next(it)
        noise.step(int(cfg.env.steps_per_batch))
    # What a run's checkpoint saves for the collectors.
    save_checkpoint(tmp_path / "last.pt", {
        "actor": actor.state_dict(), "noise": noise.state_dict(), "rng": rng_state(),
        "collectors": [collector_state(c, e) for c, e in zip(collectors, envs)],
    })
    reference = [next(it).clone() for it in iters]
    assert all(bool(r["next", "done"].any(1).all()) for r in reference)  # every boat resets in it
    for c in collectors:
        c.shutdown()

    # Fresh pieces (another seed), restored the way a resumed run restores them.
    state = load_checkpoint(tmp_path / "last.pt")
    envs, actor, noise, collectors = _pieces(cfg, seed=7)
    actor.load_state_dict(state["actor"])
    noise.load_state_dict(state["noise"])
    for env, coll, st in zip(envs, collectors, state["collectors"]):
        restore_collector(coll, env, st)
    set_rng_state(state["rng"])
    got = [next(iter(c)).clone() for c in collectors]
    for c in collectors:
        c.shutdown()
    for ref, batch in zip(reference, got):
        for key in ("observation", "action", "position", "step_count", ("next", "reward"),
                    ("next", "observation"), ("next", "done"), ("next", "position")):
            torch.testing.assert_close(batch[key], ref[key], rtol=0, atol=0, msg=lambda m, k=key: f"{k}: {m}")


def test_sigterm_mid_iteration_checkpoints_a_consistent_state(tmp_path, monkeypatch, uninterrupted):
    """SIGTERM arriving in the middle of an iteration (here: during the gradient updates, after
    the batches were collected) still leaves a checkpoint from which the run continues exactly."""
    a, (b, _) = tmp_path / "a", uninterrupted
    real_update = ddpg_mod.update_step
    calls = []

    def update_then_sigterm(*args, **kwargs):
        calls.append(1)
        if len(calls) == 20:  # in the third learning iteration (8 updates each)
            os.kill(os.getpid(), signal.SIGTERM)
        return real_update(*args, **kwargs)

    monkeypatch.setattr(ddpg_mod, "update_step", update_then_sigterm)
    with pytest.raises(SystemExit) as info:
        train_mod.train(_cfg(*EXACT, f"run_dir={a}"))
    assert info.value.code == 130
    monkeypatch.setattr(ddpg_mod, "update_step", real_update)
    state = load_checkpoint(a)
    assert len(_rows(a / "episodes.csv")) == state["counters"]["episodes"]
    assert not list(a.rglob("*.tmp"))

    train_mod.train(_cfg(*EXACT, f"resume={a}"))
    assert _without_wall_time(_rows(a / "episodes.csv")) == _without_wall_time(_rows(b / "episodes.csv"))
    assert _same_tensors(load_checkpoint(a)["algorithm"]["actor"], load_checkpoint(b)["algorithm"]["actor"])


def test_cli_sigterm_then_resume(tmp_path):
    run_dir = tmp_path / "run"
    cmd = [sys.executable, "-m", "usv_torchrl.train", *TINY, "scenario=open_20x20", "episodes=100000",
           f"run_dir={run_dir}", f"hydra.run.dir={tmp_path / 'hydra'}"]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=CLI_ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not (run_dir / "episodes.csv").exists():  # the training loop runs
            assert proc.poll() is None and time.monotonic() < deadline, "the run did not start"
            time.sleep(0.1)
        time.sleep(1.0)
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr[-3000:]
    assert "resume=" in stderr
    assert not list(run_dir.rglob("*.tmp"))
    state = load_checkpoint(run_dir)
    stopped = state["counters"]
    assert stopped["frames"] > 0
    before = _rows(run_dir / "episodes.csv")
    assert len(before) == stopped["episodes"]

    target = stopped["train_episodes"] + 5
    proc = _cli("usv_torchrl.train", f"resume={run_dir}", f"episodes={target}", f"hydra.run.dir={tmp_path / 'hydra2'}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    final = _last_json_line(proc.stdout)
    _check_metrics(final)
    assert final["episodes"] >= target and final["frames"] > stopped["frames"]
    rows = _rows(run_dir / "episodes.csv")
    assert rows[: len(before)] == before
    assert [int(r["episode"]) for r in rows] == list(range(len(rows)))
    assert int(rows[len(before)]["frames"]) > stopped["frames"]
    assert load_checkpoint(run_dir)["counters"]["train_episodes"] == final["episodes"]
