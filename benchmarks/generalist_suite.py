"""The generalist against the classical baselines on held-out maps, and zero-shot on the presets.

    .venv/bin/python benchmarks/generalist_suite.py --checkpoint models/generalist.pt
    .venv/bin/python benchmarks/generalist_suite.py --checkpoint A.pt --checkpoint B.pt --maps 200 --seed 2026

Rows: every ``--checkpoint`` (a run directory, a checkpoint or an exported actor), then the
built-in planners ``apf`` (artificial potential field, reactive, sees what the local actor sees),
``apf_route`` (the same field steering along the planned route: sees what the route-guided actor
sees, and is its prior), ``path_follower`` (shortest path on the grown map + pure pursuit: knows the whole map) and
``shortest_path`` (the reference itself: the lower bound, no boat). Suite: ``--maps`` generated
20 x 20 maps with 20-40 mixed obstacles from ``--seed`` (training pools use other seeds, see
``usv_torchrl/training/map_pool.py``); then each preset of ``conf/scenario/`` as a one-map suite
(forward boat only, no bidirectional join). Prints two markdown tables; ``--out DIR`` also
writes each suite's JSON and contact sheet there.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from usv_torchrl.evaluate import evaluate_suite  # noqa: E402
from usv_torchrl.evaluation.suite import generated_suite  # noqa: E402
from usv_torchrl.scenario import Scenario  # noqa: E402

PRESETS = ("paper_20x20", "paper_20x20_dense", "paper_triangles", "map_15x15_50", "map_25x25_80")
BUILTINS = ("apf", "apf_route", "path_follower", "shortest_path")
CONF = Path(__file__).resolve().parents[1] / "conf" / "scenario"


def _fmt(x, pct=False):
    if x is None:
        return "-"
    return f"{100 * x:.1f}%" if pct else f"{x:.3f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", action="append", default=[], help="a learned policy (repeatable)")
    parser.add_argument("--maps", type=int, default=200)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--max-steps", type=int, default=None, help="episode limit (default: the policy's)")
    parser.add_argument("--out", default=None, help="write suite files under this directory")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.set_grad_enabled(False)

    policies = list(args.checkpoint) + list(BUILTINS)
    t = time.perf_counter()
    maps = generated_suite(args.maps, args.seed, size=(20.0, 20.0), n_obstacles=(20, 40))
    print(f"{args.maps} held-out maps (seed {args.seed}, 20x20, 20-40 circles/rects/triangles) "
          f"generated in {time.perf_counter() - t:.1f} s\n")
    print("| policy | maps | success | collision | timeout | median path / shortest | p90 "
          "| mean turn (deg/step) | eval s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in policies:
        t = time.perf_counter()
        out = Path(args.out) / Path(name).stem if args.out else None
        agg = evaluate_suite(name, maps, out_dir=out, max_steps=args.max_steps, source=f"seed {args.seed}").aggregate
        print(f"| {agg['policy']} | {agg['maps']} | {_fmt(agg['success_rate'], True)} "
              f"| {_fmt(agg['collision_rate'], True)} "
              f"| {_fmt(agg['timeout_rate'], True)} | {_fmt(agg['median_path_ratio'])} | {_fmt(agg['p90_path_ratio'])} "
              f"| {_fmt(agg['mean_abs_heading_change_deg'])} | {time.perf_counter() - t:.1f} |")

    print("\nZero-shot on the presets (forward boat; path / shortest path, or the outcome):\n")
    print("| policy | " + " | ".join(PRESETS) + " |")
    print("|---|" + "---|" * len(PRESETS))
    presets = [Scenario.from_yaml(CONF / f"{p}.yaml") for p in PRESETS]
    for name in policies:
        cells, label = [], name
        for sc in presets:
            res = evaluate_suite(name, [sc], max_steps=args.max_steps)
            m = res.per_map[0]
            label = res.aggregate["policy"]
            cells.append(_fmt(m["path_ratio"]) if m["success"] else m["outcome"])
        print(f"| {label} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
