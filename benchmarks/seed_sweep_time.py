"""Wall-clock of a seed sweep of the default run, as a user starts it (issue 12, target 2).

    .venv/bin/python benchmarks/seed_sweep_time.py                     # 10 seeds, 2 jobs
    .venv/bin/python benchmarks/seed_sweep_time.py --seeds 4 --jobs 2 -- scenario=map_15x15_50

Runs ``python -m usv_torchrl.train -m seed=range(S) hydra/launcher=joblib hydra.launcher.n_jobs=J
threads=1 progress=false [overrides]`` (the interface of the README's sweeps: one process per job,
one torch thread each) into a fresh sweep directory, and prints the sweep's wall-clock from start to
exit (imports, every run's demonstrations, training, evaluations, figures and checkpoints included)
next to each seed's own ``wall_time`` (from ``eval.json``: the run's clock, demonstrations to final
evaluation) and its outcome, so that a faster sweep can be checked to learn as well. Target: 10
seeds of the default run in <= 300 s on the 2-core development machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=10, help="seeds 0 .. S-1")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default=None, help="sweep directory (default outputs/seed_sweep_time/<time>)")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides passed to every run")
    args = parser.parse_args()
    out = Path(args.out) if args.out else ROOT / "outputs" / "seed_sweep_time" / time.strftime("%Y%m%d-%H%M%S")
    cmd = [sys.executable, "-m", "usv_torchrl.train", "-m", f"seed=range({args.seeds})", "hydra/launcher=joblib",
           f"hydra.launcher.n_jobs={args.jobs}", "threads=1", "progress=false", f"hydra.sweep.dir={out}",
           "hydra.sweep.subdir=s${seed}", *args.overrides]
    print(f"command: {' '.join(cmd[1:])}\nmachine: {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, load average at start {os.getloadavg()[0]:.2f}", flush=True)
    t = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                          env=dict(os.environ, CI="true"))
    seconds = time.perf_counter() - t
    if proc.returncode != 0:
        print(proc.stderr[-3000:], file=sys.stderr)
        return proc.returncode
    print(f"load average at end {os.getloadavg()[0]:.2f}\n")
    print("| seed | run wall_time (s) | frames | updates | forward alone | forward path / shortest |")
    print("|---|---:|---:|---:|---|---:|")
    for seed in range(args.seeds):
        final = json.loads((out / f"s{seed}" / "eval.json").read_text())
        ratio = final.get("forward_path_ratio")
        print(f"| {seed} | {final['wall_time']:.1f} | {final['frames']} | {final['updates']} | "
              f"{'yes' if final.get('forward_outcome') == 'success' else 'no'} | "
              f"{'-' if ratio is None else f'{ratio:.3f}'} |")
    verdict = ("met" if seconds <= 300 else "missed") if args.seeds == 10 else "n/a: not 10 seeds"
    print(f"\n{args.seeds} seeds, {args.jobs} jobs: {seconds:.0f} s of wall-clock "
          f"(target for 10 seeds <= 300 s: {verdict})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
