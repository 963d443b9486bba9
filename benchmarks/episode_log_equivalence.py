"""Does a refactor leave training unchanged? Compare a run's episode log with a reference log.

    # the reference, from the commit before the change (a worktree keeps it apart):
    git worktree add /tmp/base <commit>
    (cd /tmp/base && PYTHONPATH=. CI=true python -m usv_torchrl.train seed=0 episodes=200 threads=1 \
        run_dir=/tmp/reference hydra.run.dir=/tmp/reference_hydra)
    # this checkout, same command, then the comparison:
    python benchmarks/episode_log_equivalence.py --reference /tmp/reference/episodes.csv -- seed=0 episodes=200

``evals.csv`` beside the reference is compared as well. Every column of the reference but the
wall-clock ones must be equal as text, row by row (bit for bit for the same seed); columns the run
adds are listed, not compared. Prints the number of rows compared
and the first differing cells; exits 1 on a difference.
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
from pathlib import Path

WALL_CLOCK = {"wall_time"}


def read_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def differences(reference: list[dict[str, str]], candidate: list[dict[str, str]], limit: int = 10) -> list[str]:
    """Human-readable differences (missing columns, row count, first differing cells), wall clock
    aside. Columns the candidate adds are not differences (a deliberate new column)."""
    out: list[str] = []
    ref_cols = [c for c in (reference[0] if reference else {}) if c not in WALL_CLOCK]
    cand_cols = [c for c in (candidate[0] if candidate else {}) if c not in WALL_CLOCK]
    missing = [c for c in ref_cols if c not in cand_cols]
    if missing:
        out.append(f"columns missing from the run: {missing}")
        return out
    if len(reference) != len(candidate):
        out.append(f"row count differs: reference {len(reference)} vs {len(candidate)}")
    for i, (a, b) in enumerate(zip(reference, candidate)):
        for c in ref_cols:
            if a[c] != b[c]:
                out.append(f"row {i} column {c}: reference {a[c]!r} vs {b[c]!r}")
                if len(out) >= limit:
                    return out
    return out


def added_columns(reference: list[dict[str, str]], candidate: list[dict[str, str]]) -> list[str]:
    ref_cols = set(reference[0] if reference else {})
    return [c for c in (candidate[0] if candidate else {}) if c not in ref_cols]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", required=True, type=Path, help="episodes.csv of the reference run")
    parser.add_argument("--run-dir", type=Path, default=None,
                        help="compare this existing run directory instead of training a new one")
    parser.add_argument("overrides", nargs="*", help="training overrides (default: seed=0 episodes=200)")
    args = parser.parse_args()
    run_dir = args.run_dir
    if run_dir is None:
        run_dir = Path(tempfile.mkdtemp(prefix="episode_log_"))
        overrides = args.overrides or ["seed=0", "episodes=200"]
        cmd = [sys.executable, "-m", "usv_torchrl.train", *overrides, "threads=1", "progress=false",
               f"run_dir={run_dir / 'run'}", f"hydra.run.dir={run_dir / 'hydra'}"]
        print("running:", " ".join(cmd), flush=True)
        proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                              env=os.environ | {"CI": "true"})
        if proc.returncode != 0:
            raise SystemExit(f"the training run failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
        run_dir = run_dir / "run"
    diffs = []
    # evals.csv beside the reference episode log is compared too, when there is one.
    for name in ("episodes.csv", "evals.csv"):
        ref_path = args.reference if name == "episodes.csv" else args.reference.with_name(name)
        if name == "evals.csv" and not ref_path.exists():
            continue
        reference, candidate = read_rows(ref_path), read_rows(run_dir / name)
        diffs += [f"{name}: {d}" for d in differences(reference, candidate)]
        added = added_columns(reference, candidate)
        print(f"{name}: rows compared: {min(len(reference), len(candidate))} "
              f"(reference {len(reference)}, run {len(candidate)})"
              + (f"; columns new in the run (not compared): {added}" if added else ""))
    if diffs:
        print("DIFFERENT:\n  " + "\n  ".join(diffs))
        raise SystemExit(1)
    print("identical (wall-clock columns aside)")


if __name__ == "__main__":
    main()
