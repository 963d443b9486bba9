"""What ``random_scenario(min_passage=W)`` buys: the planner + tracker on generated maps with and without it.

    .venv/bin/python benchmarks/min_passage.py                       # 100 maps, W = 0.8
    .venv/bin/python benchmarks/min_passage.py --maps 200 --width 0.8 1.0 --policy path_follower apf_route

Draws ``--maps`` maps of ``benchmarks/unseen_maps.py``'s distribution (20 x 20 m, start (0, 0), goal
(19, 19), 20-40 circles, rects and triangles, ``--map-seed``) once with ``min_passage=0`` and once per
``--width``; the check runs after the draws, so only the maps it redraws differ. Evaluates each
``--policy`` (a builtin ``checkpoint=`` name or a model file) on every set, forward boat only, 150
steps, and prints per set: the maps redrawn, success / collisions / timeouts, and which maps failed
(by name: ``unseen_<seed>_<i>`` is map ``i`` of every set).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

sys.path.insert(0, str(ROOT / "benchmarks"))

from unseen_maps import MAP_SEED, unseen_scenarios  # noqa: E402

from usv_torchrl.evaluate import evaluate_suite  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--maps", type=int, default=100)
    ap.add_argument("--map-seed", type=int, default=MAP_SEED)
    ap.add_argument("--width", type=float, nargs="+", default=[0.8], help="min_passage values beside 0 (m)")
    ap.add_argument("--policy", nargs="+", default=["path_follower"])
    args = ap.parse_args()
    torch.set_grad_enabled(False)
    torch.set_num_threads(1)
    base = unseen_scenarios(args.maps, args.map_seed, 0.0)
    sets = [(0.0, base)] + [(w, unseen_scenarios(args.maps, args.map_seed, w)) for w in args.width]
    print(f"command: {' '.join(sys.argv)}")
    print("\n| policy | min_passage (m) | maps redrawn | success | collisions | timeouts | failed maps |")
    print("|---|---|---|---|---|---|---|")
    for policy in args.policy:
        for w, scenarios in sets:
            redrawn = sum(a != b for a, b in zip(base, scenarios))
            result = evaluate_suite(policy, scenarios, source=f"min_passage={w:g}")
            a = result.aggregate
            failed = [f"{m['scenario']} ({m['outcome']})" for m in result.per_map if m["outcome"] != "success"]
            print(f"| {policy} | {w:g} | {redrawn} | {a['successes']} / {a['maps']} | {a['collisions']} | "
                  f"{a['timeouts']} | {', '.join(failed) or '-'} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
