"""benchmarks/reproduce_results.py: one multirun per RESULTS.md experiment, reported, resumable."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from conftest import TINY_RUN

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("reproduce_results", ROOT / "benchmarks" / "reproduce_results.py")
reproduce = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(reproduce)


def test_every_experiment_of_the_results_has_a_command(tmp_path, capsys):
    shipped = {p.stem for p in (ROOT / "conf" / "experiment").glob("*.yaml")}
    # the generalist experiments have their own benchmarks (generalist_suite.py, named_suites.py)
    generalists = {"generalist", "generalist_local", "generalist_traffic", "generalist_water"}
    assert set(reproduce.EXPERIMENTS) == shipped - generalists
    assert reproduce.main(["--dry-run", "--out", str(tmp_path), "--seeds", "3", "4", "--", "frames=500"]) == 0
    printed = capsys.readouterr().out
    for name in reproduce.EXPERIMENTS:
        cmd = reproduce.train_command(name, [3, 4], tmp_path / name, 2, ["frames=500"])
        assert cmd[:5] == [sys.executable, "-m", "usv_torchrl.train", "-m", f"+experiment={name}"]
        assert {"seed=3,4", f"hydra.sweep.dir={tmp_path / name}", "hydra/launcher=joblib",
                "hydra.launcher.n_jobs=2", "threads=1"} <= set(cmd)
        assert cmd[-1] == "frames=500"  # the user's overrides come last, so they win
        # ... and stay out of the run directories' names (common to every run)
        assert "hydra.job.config.override_dirname.exclude_keys=[experiment,resume,progress,threads,frames]" in cmd
        assert " ".join(cmd) in printed
    assert not any(tmp_path.iterdir())  # a dry run writes nothing
    assert "hydra/launcher=joblib" not in reproduce.train_command("table4", [0], tmp_path, 1, [])


@pytest.mark.e2e
def test_an_experiment_is_trained_reported_and_not_run_twice(tmp_path, capsys):
    args = ["--only", "noise_tau", "--seeds", "0", "--jobs", "1", "--out", str(tmp_path), "--",
            *TINY_RUN, "episodes=8", "eval.interval_episodes=4", "logger=none"]
    assert reproduce.main(args) == 0
    first = capsys.readouterr().out
    rows = [line for line in first.splitlines() if line.startswith("| Improved DDPG")]
    assert [r.split(" | ")[0] for r in rows] == ["| Improved DDPG", "| Improved DDPG (noise 0.2, tau 0.009)"]
    assert all(r.split(" | ")[2] == "1" for r in rows)  # one seed each
    runs = sorted(p.name for p in (tmp_path / "noise_tau").iterdir() if p.is_dir() and p.name != "report")
    assert runs == ["algo=improved_ddpg,scenario=paper_20x20,seed=0",
                    "algo=improved_ddpg_paper,scenario=paper_20x20,seed=0"]  # what the experiment sweeps
    report = tmp_path / "noise_tau" / "report" / "report.md"
    assert f"report: {report}" in first
    mtime = report.stat().st_mtime_ns
    assert reproduce.main(args) == 0
    assert "already reported" in capsys.readouterr().out and report.stat().st_mtime_ns == mtime
