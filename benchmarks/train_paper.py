"""Train improved_ddpg on paper_20x20 with several seeds and print the results table.

    .venv/bin/python benchmarks/train_paper.py                    # 3 seeds, 2 in parallel
    .venv/bin/python benchmarks/train_paper.py --seeds 0 1 2 --jobs 2 -- episodes=600

Each seed is one `python -m usv_torchrl.train` process (1 torch thread); its last stdout line
is the final evaluation JSON. Prints one row per seed and the mean +- std, as markdown.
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
COLUMNS = [
    ("success", "success"),
    ("path_length", "path (m)"),
    ("path_ratio", "path / shortest"),
    ("max_heading_change_deg", "max turn (deg)"),
    ("mean_heading_change_deg", "mean turn (deg)"),
    ("convergence_episode", "convergence ep."),
    ("solved_episode", "solved ep."),
    ("episodes", "episodes"),
    ("wall_time", "wall (s)"),
]


def run_seed(seed: int, extra: list[str], out_root: Path) -> dict:
    run_dir = out_root / f"seed{seed}"
    cmd = [sys.executable, "-m", "usv_torchrl.train", f"seed={seed}", f"run_dir={run_dir}", "threads=1",
           "progress=false", *extra]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=dict(os.environ, CI="true"))
    elapsed = time.perf_counter() - t0
    if proc.returncode != 0:
        return {"seed": seed, "error": proc.stderr[-2000:], "process_seconds": elapsed}
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    conv = result.get("convergence", {})
    result["convergence_episode"] = conv.get("convergence_episode")
    result["solved_episode"] = conv.get("solved_episode")
    result["seed"] = seed
    result["process_seconds"] = elapsed
    return result


def fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3f}"
    return str(v)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default=str(ROOT / "outputs" / "bench_train_paper"))
    parser.add_argument("overrides", nargs="*", help="Hydra overrides passed to every run")
    args = parser.parse_args()
    out_root = Path(args.out) / time.strftime("%Y%m%d-%H%M%S")
    print(f"command: {' '.join(sys.argv)}\noverrides: {args.overrides}\nruns: {out_root}\n")
    with ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(lambda s: run_seed(s, args.overrides, out_root), args.seeds))
    print("| seed | " + " | ".join(h for _, h in COLUMNS) + " |")
    print("|---" * (len(COLUMNS) + 1) + "|")
    for r in results:
        if "error" in r:
            print(f"| {r['seed']} | failed to run: {r['error'].splitlines()[-1] if r['error'] else '?'} |")
            continue
        print(f"| {r['seed']} | " + " | ".join(fmt(r.get(k)) for k, _ in COLUMNS) + " |")
    ok = [r for r in results if "error" not in r]
    summary = []
    for k, _ in COLUMNS:
        vals = [float(r[k]) for r in ok if isinstance(r.get(k), (int, float)) and r.get(k) is not None]
        if not vals:
            summary.append("-")
        elif len(vals) == 1:
            summary.append(f"{vals[0]:.3f} (n=1)")
        else:
            summary.append(f"{statistics.mean(vals):.3f} +- {statistics.stdev(vals):.3f} (n={len(vals)})")
    print("| mean +- std | " + " | ".join(summary) + " |")


if __name__ == "__main__":
    main()
