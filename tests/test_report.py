"""usv_torchrl.report: the table (mean +- std over seeds), the missing-runs listing, the figures."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from usv_torchrl.report import build_report, main
from usv_torchrl.training.factories import load_config

from conftest import TINY_RUN

TINY = [*TINY_RUN, "episodes=8", "eval.interval_episodes=4", "logger=none"]

# (algo, seed) -> eval.json numbers
EVALS = {
    ("improved_ddpg", 0): dict(success=True, forward_success=True, path_length=28.0, path_ratio=1.02,
                               max_heading_change_deg=10.0, mean_heading_change_deg=2.0, wall_time=100.0,
                               conv=40, solved=50),
    ("improved_ddpg", 1): dict(success=True, forward_success=False, path_length=30.0, path_ratio=1.10,
                               max_heading_change_deg=14.0, mean_heading_change_deg=3.0, wall_time=120.0,
                               conv=60, solved=None),
    ("ddpg", 0): dict(success=True, forward_success=False, path_length=33.0, path_ratio=1.20,
                      max_heading_change_deg=20.0, mean_heading_change_deg=5.0, wall_time=80.0, conv=None, solved=None),
    ("ddpg", 1): dict(success=False, forward_success=False, path_length=None, path_ratio=None,
                      max_heading_change_deg=30.0, mean_heading_change_deg=9.0, wall_time=90.0, conv=None, solved=None),
}


def _write_run(d: Path, algo: str, seed: int, ev: dict | None, returns=(1.0, 2.0, 3.0), raw_eval: str | None = None):
    d.mkdir(parents=True)
    cfg = load_config(overrides=[f"algo={algo}", f"seed={seed}"])
    (d / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    with (d / "episodes.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["episode", "phase", "direction", "return", "steps", "success", "collision", "frames", "wall_time"])
        w.writerow([0, "warmup", 0, -50.0, 10, False, True, 10, 0.1])  # not part of the curve
        for i, r in enumerate(returns):
            w.writerow([i + 1, "train", i % 2, r + seed, 10, False, False, 20 * (i + 1), 0.2 * (i + 1)])
    if raw_eval is not None:
        (d / "eval.json").write_text(raw_eval)
    elif ev is not None:
        conv = {"convergence_episode": ev["conv"], "solved_episode": ev["solved"]}
        data = {k: v for k, v in ev.items() if k not in ("conv", "solved")}
        data.update(algo=algo, seed=seed, scenario="paper_20x20", mode="joined" if ev["success"] else "failed",
                    convergence=conv)
        (d / "eval.json").write_text(json.dumps(data))


@pytest.fixture
def multirun(tmp_path) -> Path:
    root = tmp_path / "multirun" / "table4" / "2026-01-01_00-00-00"
    for (algo, seed), ev in EVALS.items():
        _write_run(root / f"algo={algo},scenario=paper_20x20,seed={seed}", algo, seed, ev)
    _write_run(root / "algo=improved_ddpg,scenario=paper_20x20,seed=2", "improved_ddpg", 2, None)  # crashed
    _write_run(root / "algo=ddpg,scenario=paper_20x20,seed=2", "ddpg", 2, None, raw_eval='{"success": tru')
    # a Hydra job that died before writing anything of its own
    hydra_only = root / "algo=ddpg,scenario=paper_20x20,seed=3"
    (hydra_only / ".hydra").mkdir(parents=True)
    (hydra_only / ".hydra" / "config.yaml").write_text(
        OmegaConf.to_yaml(load_config(overrides=["algo=ddpg", "seed=3"]), resolve=True))
    return root


def _std(a, b):
    return math.sqrt(((a - b) ** 2) / 2)  # sample std of two values: |a - b| / sqrt(2)


def test_table_rows_are_mean_and_sample_std_over_seeds(multirun, tmp_path):
    out = tmp_path / "report"
    result = build_report([multirun], out)
    rows = {r["algo"]: r for r in result["rows"]}
    assert set(rows) == {"Improved DDPG", "DDPG (original)"}
    imp, base = rows["Improved DDPG"], rows["DDPG (original)"]
    assert imp["scenario"] == base["scenario"] == "paper_20x20"
    assert imp["seeds"] == 2 and imp["seed_list"] == "0 1" and imp["failed"] == 1
    assert base["seeds"] == 2 and base["failed"] == 2
    assert imp["success_rate_mean"] == pytest.approx(1.0) and imp["success_rate_std"] == pytest.approx(0.0)
    assert base["success_rate_mean"] == pytest.approx(0.5) and base["success_rate_std"] == pytest.approx(_std(1, 0))
    assert imp["path_length_mean"] == pytest.approx(29.0) and imp["path_length_std"] == pytest.approx(_std(28, 30))
    assert imp["path_ratio_mean"] == pytest.approx(1.06) and imp["path_ratio_std"] == pytest.approx(_std(1.02, 1.10))
    # a failed plan has no length: averaged over the one seed that has it, no std
    assert base["path_length_mean"] == pytest.approx(33.0) and base["path_length_std"] is None
    assert base["path_length_n"] == 1
    assert imp["max_heading_change_deg_mean"] == pytest.approx(12.0)
    assert imp["max_heading_change_deg_std"] == pytest.approx(_std(10, 14))
    assert base["mean_heading_change_deg_mean"] == pytest.approx(7.0)
    assert imp["convergence_episode_mean"] == pytest.approx(50.0) and imp["convergence_episode_n"] == 2
    assert imp["solved_episode_mean"] == pytest.approx(50.0) and imp["solved_episode_n"] == 1
    assert base["convergence_episode_mean"] is None and base["convergence_episode_n"] == 0
    assert imp["wall_time_mean"] == pytest.approx(110.0) and base["wall_time_mean"] == pytest.approx(85.0)

    with (out / "report.csv").open(newline="") as f:
        csv_rows = {r["algo"]: r for r in csv.DictReader(f)}
    assert float(csv_rows["Improved DDPG"]["path_length_mean"]) == pytest.approx(29.0)
    assert csv_rows["DDPG (original)"]["path_length_std"] == ""
    md = (out / "report.md").read_text()
    assert "| Improved DDPG | paper_20x20 | 2 (+1 failed) | 1.00 ± 0.00 | 0.50 ± 0.71 | 29.00 ± 1.41 |" in md
    # Two seeds (28, 30 m): a bootstrap resample's mean is 28, 29 or 30 with chances 1/4, 1/2, 1/4,
    # so the 2.5% and 97.5% quantiles are the two values themselves.
    imp = csv_rows["Improved DDPG"]
    assert (float(imp["path_length_ci_low"]), float(imp["path_length_ci_high"])) == (28.0, 30.0)
    assert imp["path_length_values"] == "28 30" and imp["forward_success_rate_values"] == "1 0"
    assert csv_rows["DDPG (original)"]["path_length_ci_low"] == ""  # one value: no interval
    assert "  - path length (m): 28 30 [28.00, 30.00]" in md
    assert "33.00 (1/2)" in md


def test_missing_and_failed_runs_are_listed_never_dropped(multirun, tmp_path):
    out = tmp_path / "report"
    result = build_report([multirun], out)
    missing = {Path(m["path"]).name: m for m in result["missing"]}
    assert set(missing) == {"algo=improved_ddpg,scenario=paper_20x20,seed=2",
                            "algo=ddpg,scenario=paper_20x20,seed=2", "algo=ddpg,scenario=paper_20x20,seed=3"}
    crashed = missing["algo=improved_ddpg,scenario=paper_20x20,seed=2"]
    assert "no eval.json" in crashed["problem"] and crashed["algo"] == "Improved DDPG" and crashed["seed"] == 2
    assert "unparsable" in missing["algo=ddpg,scenario=paper_20x20,seed=2"]["problem"]
    assert "no episodes.csv" in missing["algo=ddpg,scenario=paper_20x20,seed=3"]["problem"]
    md = (out / "report.md").read_text()
    section = md.split("## Missing or failed runs", 1)[1].split("## Figures", 1)[0]
    for name in missing:
        assert name in section
    with (out / "missing_runs.csv").open(newline="") as f:
        assert len(list(csv.DictReader(f))) == 3


def test_figures_and_paths_without_checkpoint_are_reported(multirun, capsys):
    assert main([str(multirun)]) == 0  # default OUT: the first DIR
    assert "2 groups, 4 runs, 3 missing or failed" in capsys.readouterr().out
    assert (multirun / "figures" / "returns_paper_20x20.png").stat().st_size > 0
    assert not (multirun / "figures" / "paths_paper_20x20.png").exists()
    md = (multirun / "report.md").read_text()
    assert "not drawn: no checkpoint" in md
    assert "paths_paper_20x20.png not written" in md
    # the report's own files are not mistaken for runs on a second pass
    result = build_report([multirun], multirun)
    assert sum(r["seeds"] for r in result["rows"]) == 4 and len(result["missing"]) == 3


@pytest.mark.e2e
def test_paths_are_re_evaluated_from_checkpoints(tmp_path):
    from usv_torchrl.train import train

    root = tmp_path / "multirun"
    run = root / "algo=improved_ddpg,seed=0"
    cfg = load_config(overrides=TINY)
    cfg.run_dir = str(run)  # (a path with "=" and "," cannot be given as an override)
    train(cfg)
    result = build_report([root], tmp_path / "out")
    assert (tmp_path / "out" / "figures" / "paths_paper_20x20.png").stat().st_size > 0
    assert "paths paper_20x20" in result["figures"]
    assert not [n for n in result["notes"] if "differs" in n or "not drawn" in n]
    assert result["rows"][0]["seeds"] == 1 and result["missing"] == []
