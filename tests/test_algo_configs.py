"""Algorithm presets compose to what their files promise and train through Hydra's compose API."""

import json

import pytest

from usv_torchrl.train import train
from usv_torchrl.training.factories import load_config

TINY = [
    "env.num_envs=4", "env.steps_per_batch=4", "env.max_steps=30", "algo.warmup_frames=64",
    "algo.batch_size=32", "algo.actor_hidden=[32,32]", "algo.critic_hidden=[32,32]", "episodes=8",
    "eval.interval_episodes=4", "progress=false", "threads=1", "logger=none",
]


def test_improved_ddpg_is_the_default_and_the_paper_variant_is_one_override_away():
    cfg = load_config()
    assert cfg.algo.name == "improved_ddpg"
    assert cfg.algo.collectors == 2 and cfg.env.k_nearest == 5 and cfg.env.reward == "paper"
    assert cfg.algo.per.alpha > 0 and cfg.algo.noise.schedule == "inverse_step"
    paper = load_config(overrides=["algo=improved_ddpg_paper"])
    assert paper.algo.tau == pytest.approx(0.009) and paper.algo.noise.scale == pytest.approx(0.2)
    assert paper.algo.per.alpha == cfg.algo.per.alpha  # everything else inherited


def test_ddpg_baseline_removes_every_improvement():
    cfg = load_config(overrides=["algo=ddpg"])
    assert cfg.algo.name == "ddpg"
    assert cfg.env.reward == "sparse"
    assert cfg.env.k_nearest is None  # all obstacles: no region restriction
    assert cfg.algo.per.alpha == 0.0  # uniform replay
    assert cfg.algo.collectors == 1
    assert cfg.algo.noise.schedule == "constant"
    base = load_config()
    for key in ("actor_hidden", "critic_hidden", "actor_lr", "critic_lr", "gamma", "batch_size"):
        assert cfg.algo[key] == base.algo[key], key  # a fair comparison


def test_ddpg_baseline_trains(tmp_path):
    cfg = load_config(overrides=["algo=ddpg", f"run_dir={tmp_path}", *TINY])
    result = train(cfg)
    assert result["algo"] == "ddpg"
    assert result["mode"] in ("joined", "forward", "failed")
    header = (tmp_path / "episodes.csv").read_text().splitlines()[0].split(",")
    rows = [dict(zip(header, line.split(","))) for line in (tmp_path / "episodes.csv").read_text().splitlines()[1:]]
    assert {r["direction"] for r in rows} == {"forward"}
    # Sparse reward: every episode's return is +5 (arrival), -2 (hit) or 0 (timeout).
    assert {float(r["return"]) for r in rows} <= {5.0, -2.0, 0.0}
    json.dumps(result)
