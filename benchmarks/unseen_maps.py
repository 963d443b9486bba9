"""Per-map training on maps nobody tuned the learner on: does the default work there as on the presets?

    .venv/bin/python benchmarks/unseen_maps.py --maps 6 --seeds 0 1 --jobs 2
    .venv/bin/python benchmarks/unseen_maps.py --maps 6 --seeds 0 1 --out runs/unseen -- algo=td3
    .venv/bin/python benchmarks/unseen_maps.py --maps 6 --seeds 0 1 --min-passage 0.8 --out runs/unseen_08

Draws ``--maps`` maps with ``random_scenario`` from ``--map-seed`` (the paper's frame: 20 x 20 m,
start (0, 0), goal (19, 19), 20-40 circles, rects and triangles; a seed that no preset, suite or
test uses; ``--min-passage W``: only maps with a route through gaps >= W m, ``random_scenario``'s
``min_passage``), writes them as scenario files under ``<out>/maps``, and trains the default command on
each (``python -m usv_torchrl.train scenario_file=<map> seed=S threads=1``, ``--jobs`` at a time,
through ``learner_targets.run_seed``: a finished run is not run again). Then it prints, per map and
seed, what the preset table of the learner issue reports: whether the forward boat alone reaches
the goal at the final evaluation, its path / the shortest path, the stably solved episode, and the
last-100 training success of each direction; the last lines sum them up over all runs.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from learner_targets import run_seed  # noqa: E402

from usv_torchrl.evaluation.convergence import convergence_report  # noqa: E402
from usv_torchrl.scenario.generator import random_scenarios  # noqa: E402
from usv_torchrl.training.run_log import EPISODES_FILE, EVALS_FILE, read_rows  # noqa: E402

#: Not a seed of any preset (scripts/make_presets.py), suite (2026-2028, 7) or test.
MAP_SEED = 5151


def unseen_scenarios(n: int, seed: int, min_passage: float = 0.0):
    """``n`` maps in the paper's frame (20 x 20 m, (0, 0) -> (19, 19), 20-40 mixed obstacles)."""
    return random_scenarios(n, seed, size=(20.0, 20.0), n_obstacles=(20, 40), start=(0.0, 0.0),
                            goal=(19.0, 19.0), min_passage=min_passage, name=f"unseen_{seed}")


def write_maps(n: int, seed: int, out: Path, min_passage: float = 0.0) -> list[Path]:
    maps = unseen_scenarios(n, seed, min_passage)
    out.mkdir(parents=True, exist_ok=True)
    passage = f", min_passage={min_passage:g}" if min_passage > 0 else ""
    header = f"benchmarks/unseen_maps.py: random_scenarios({n}, seed={seed}{passage}), 20-40 circles/rects/triangles"
    return [m.to_yaml(out / f"{m.name}.yaml", header=header) for m in maps]


def run_row(map_file: Path, run_dir: Path) -> dict | None:
    if not (run_dir / "eval.json").is_file():
        return None
    final = json.loads((run_dir / "eval.json").read_text())
    conv = convergence_report(read_rows(run_dir / EPISODES_FILE), read_rows(run_dir / EVALS_FILE))
    return {"map": map_file.stem, "seed": final.get("seed"), "alone": final.get("forward_outcome") == "success",
            "ratio": final.get("forward_path_ratio"), "solved": conv.get("forward_solved_episode"),
            "l100f": conv.get("last100_success_forward"), "l100b": conv.get("last100_success_backward"),
            "wall": final.get("wall_time")}


def _f(v, fmt: str = ".3f") -> str:
    return "-" if v is None else format(v, fmt)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--maps", type=int, default=6)
    parser.add_argument("--map-seed", type=int, default=MAP_SEED)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--min-passage", type=float, default=0.0,
                        help="only maps with a route through gaps at least this wide (m); 0: any route")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default=None, help="default outputs/unseen_maps/<time>")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides passed to every run")
    args = parser.parse_args()
    out = Path(args.out) if args.out else ROOT / "outputs" / "unseen_maps" / time.strftime("%Y%m%d-%H%M%S")
    files = write_maps(args.maps, args.map_seed, out / "maps", args.min_passage)
    print(f"command: {' '.join(sys.argv)}\nruns: {out}", flush=True)
    jobs = [(f, s) for f in files for s in args.seeds]

    def one(job):
        f, s = job
        runs = out / f.stem
        runs.mkdir(parents=True, exist_ok=True)
        return f, run_seed(s, [f"scenario_file={f}", *args.overrides], runs)

    with ThreadPoolExecutor(args.jobs) as pool:
        rows = [run_row(f, d) for f, d in pool.map(one, jobs)]
    done = [r for r in rows if r is not None]
    if not done:
        print("no finished run", file=sys.stderr)
        return 1
    print("\n| map | seed | forward alone | path / shortest | stably solved ep. | last-100 fwd | last-100 bwd "
          "| wall (s) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in done:
        print(f"| {r['map']} | {r['seed']} | {'yes' if r['alone'] else 'no'} | {_f(r['ratio'])} | "
              f"{_f(r['solved'], 'g')} | {_f(r['l100f'], '.2f')} | {_f(r['l100b'], '.2f')} | {_f(r['wall'], '.0f')} |")
    solved = [r for r in done if r["solved"] is not None]
    ratios = [r["ratio"] for r in done if r["alone"] and r["ratio"] is not None]
    print(f"\nruns: {len(done)} of {len(jobs)}; stably solved: {len(solved)}; forward alone at the end: "
          f"{sum(r['alone'] for r in done)}; median path / shortest: "
          f"{_f(statistics.median(ratios) if ratios else None)}; median stably solved episode: "
          f"{_f(statistics.median(r['solved'] for r in solved) if solved else None, 'g')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
