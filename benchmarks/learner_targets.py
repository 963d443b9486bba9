"""Does the learner drive? Train several seeds and check them against the learner issue's targets.

    .venv/bin/python benchmarks/learner_targets.py --seeds 0 1 2 3 4 5 6 7 8 9 --jobs 2
    .venv/bin/python benchmarks/learner_targets.py --seeds 0 1 2 --out runs/td3 -- algo=td3
    .venv/bin/python benchmarks/learner_targets.py --runs runs/td3      # only check runs made before

Each seed is one ``python -m usv_torchrl.train seed=S threads=1 progress=false`` process (``--jobs``
at a time) writing ``<out>/s<S>``; a seed whose ``eval.json`` is already there is not run again, so
an interrupted benchmark continues where it stopped. Then ``usv_torchrl.report`` writes its
report (``report.md``, per-seed values, 95% bootstrap intervals, figures) to ``<out>/report`` and
this script prints, per target, the per-seed values, their summary and ``met`` / ``missed``.

The targets (paper_20x20, default command, 10 seeds): the forward boat alone reaches the goal at the
final evaluation in >= 90% of the seeds, its path <= 1.06 x the shortest (median over seeds), the
reported plan <= 1.05 x (median); the forward-alone stably-solved episode median <= 300, none later
than 600 (a seed never stably solved counts as later); no 100-episode training window below 70%
success after that point, in either direction (a direction with fewer than 100 episodes after
it has no window and counts as missed); last-100 training success >= 0.90 in each direction
(mean over seeds); <= 120 s of wall-clock per seed (median; 1 torch thread, the machine's other
jobs included: read it beside ``--jobs``).

Below the targets, one diagnostic row (no target): how far the actor is from the planner at the end,
the mean of the last 10 logged ``train/bc_error`` values (squared action distance to the planner's
label on replayed states, summed over the 2 action components; only runs with the planner's labels).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from usv_torchrl.evaluation.convergence import convergence_report  # noqa: E402
from usv_torchrl.report import bootstrap_ci, build_report  # noqa: E402
from usv_torchrl.training.progress import SCALAR_LOG_DIR  # noqa: E402
from usv_torchrl.training.run_log import EPISODES_FILE, EVALS_FILE, read_rows  # noqa: E402

END_WINDOW = 10  # logged values averaged for the actor's final distance to the planner


def run_seed(seed: int, overrides: list[str], out: Path) -> Path:
    run_dir = out / f"s{seed}"
    if (run_dir / "eval.json").is_file():
        return run_dir
    cmd = [sys.executable, "-m", "usv_torchrl.train", f"seed={seed}", f"run_dir={run_dir}", "threads=1",
           "progress=false", *overrides]
    log = out / f"s{seed}.log"
    with log.open("w") as f:
        proc = subprocess.run(cmd, cwd=ROOT, stdout=f, stderr=subprocess.STDOUT, env=dict(os.environ, CI="true"))
    if proc.returncode != 0:
        print(f"seed {seed} failed (exit {proc.returncode}), see {log}", file=sys.stderr)
    return run_dir


def _values(evals: list[dict], *path: str) -> list:
    out = []
    for e in evals:
        v = e
        for k in path:
            v = v.get(k) if isinstance(v, dict) else None
        out.append(v)
    return out


def _summary(values: list, how: str) -> str:
    v = [float(x) for x in values if x is not None]
    if not v:
        return "-"
    if how == "median":
        return f"median {statistics.median(v):.3f}"
    lo, hi = bootstrap_ci(v)
    ci = f" [{lo:.3f}, {hi:.3f}]" if lo is not None else ""
    return f"mean {statistics.mean(v):.3f}{ci}"


def _worst_window(forward, backward, sailed_backward: bool):
    """A seed's worst 100-episode window after the solved point, both directions. A direction that
    sailed but has fewer than 100 episodes after that point has no window: ``None`` (the cell "-",
    counted as missed: a run too short to show the row). A run without a backward boat (one
    collector) has the forward window only."""
    if forward is None or (backward is None and sailed_backward):
        return None
    return forward if backward is None else min(forward, backward)


def targets(evals: list[dict]) -> list[tuple[str, list, str, bool]]:
    """``(target, per-seed values, summary, met)`` for each target of the learner issue."""
    n = len(evals)
    fwd = [e.get("forward_outcome") == "success" for e in evals]
    fpr = _values(evals, "forward_path_ratio")
    pr = _values(evals, "path_ratio")
    solved = _values(evals, "convergence", "forward_solved_episode")
    l100f = _values(evals, "convergence", "last100_success_forward")
    l100b = _values(evals, "convergence", "last100_success_backward")
    worst = [_worst_window(w_f, w_b, sailed_backward=b is not None)
             for w_f, w_b, b in zip(_values(evals, "convergence", "worst100_success_forward"),
                                    _values(evals, "convergence", "worst100_success_backward"), l100b)]
    wall = _values(evals, "wall_time")

    def med(values):
        v = [float(x) for x in values if x is not None]
        return statistics.median(v) if v else float("inf")

    def mean(values):
        v = [float(x) for x in values if x is not None]
        return statistics.mean(v) if len(v) == n and v else float("-inf")

    solved_sorted = sorted(float("inf") if s is None else float(s) for s in solved)
    solved_median = statistics.median(solved_sorted) if solved_sorted else float("inf")
    return [
        ("forward boat alone arrives (>= 90% of seeds)", ["yes" if f else "no" for f in fwd],
         f"{sum(fwd)} / {n}", sum(fwd) >= 0.9 * n),
        ("forward-alone path / shortest (median <= 1.06)", fpr, _summary(fpr, "median"),
         sum(fwd) >= 0.9 * n and med(fpr) <= 1.06),
        ("reported plan / shortest (median <= 1.05)", pr, _summary(pr, "median"), med(pr) <= 1.05),
        ("stably solved episode (median <= 300, none > 600)", solved,
         f"median {solved_median:g}", solved_median <= 300 and solved_sorted[-1] <= 600),
        ("worst 100-episode success after solved, both directions (>= 0.70)", worst,
         f"min {min((w for w in worst if w is not None), default=float('nan')):.2f}",
         all(w is not None and w >= 0.70 for w in worst)),
        ("last-100 training success, forward (>= 0.90)", l100f, _summary(l100f, "mean"), mean(l100f) >= 0.90),
        ("last-100 training success, backward (>= 0.90)", l100b, _summary(l100b, "mean"), mean(l100b) >= 0.90),
        ("wall-clock per seed, s (median <= 120)", wall, _summary(wall, "median"), med(wall) <= 120),
    ]


def final_action_error(run_dir: Path) -> float | None:
    """The mean of the last ``END_WINDOW`` logged ``train/bc_error`` values of a run (None without labels)."""
    path = run_dir / SCALAR_LOG_DIR / "train" / "bc_error.csv"
    if not path.is_file():
        return None
    values = [float(line.split(",")[1]) for line in path.read_text().splitlines() if line.strip()]
    return statistics.mean(values[-END_WINDOW:]) if values else None


def _cell(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3f}" if v < 10 else f"{v:.0f}"
    return str(v)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(10)))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default=None, help="run directory root (default outputs/learner_targets/<time>)")
    parser.add_argument("--runs", default=None, help="check the runs under this root; train nothing")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides passed to every run")
    args = parser.parse_args()
    if args.runs:
        out = Path(args.runs)
        run_dirs = sorted((d for d in out.iterdir() if (d / "eval.json").is_file()), key=lambda d: d.name)
    else:
        out = Path(args.out) if args.out else ROOT / "outputs" / "learner_targets" / time.strftime("%Y%m%d-%H%M%S")
        out.mkdir(parents=True, exist_ok=True)
        print(f"command: {' '.join(sys.argv)}\nruns: {out}", flush=True)
        with ThreadPoolExecutor(args.jobs) as pool:
            run_dirs = list(pool.map(lambda s: run_seed(s, args.overrides, out), args.seeds))
    evals, seeds, action_errors = [], [], []
    for d in run_dirs:
        if (d / "eval.json").is_file():
            action_errors.append(final_action_error(d))
            evals.append(json.loads((d / "eval.json").read_text()))
            # from the run's logs, so that runs made before a convergence metric existed get it too
            evals[-1]["convergence"] = convergence_report(read_rows(d / EPISODES_FILE), read_rows(d / EVALS_FILE))
            seeds.append(evals[-1].get("seed", d.name))
    if not evals:
        print("no finished run", file=sys.stderr)
        return 1
    report = build_report([out], out / "report")
    print(f"report: {report['report_md']}\n")
    print("| target | " + " | ".join(f"seed {s}" for s in seeds) + " | summary | |")
    print("|---" * (len(seeds) + 3) + "|")
    for name, values, summary, met in targets(evals):
        print(f"| {name} | " + " | ".join(_cell(v) for v in values) + f" | {summary} | {'met' if met else 'missed'} |")
    if any(v is not None for v in action_errors):
        print(f"| diagnostic: actor's squared action error to the planner, last {END_WINDOW} logged | "
              + " | ".join(_cell(v) for v in action_errors) + f" | {_summary(action_errors, 'median')} | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
