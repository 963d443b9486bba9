"""The real-waters suite (conf/suites/real_waters/) for every planner, and from-chart's wall time.

    .venv/bin/python benchmarks/real_waters.py                       # all four policies, max_steps 4000
    .venv/bin/python benchmarks/real_waters.py --policy apf_route --out outputs/real_waters
    .venv/bin/python benchmarks/real_waters.py --from-chart-only

First times ``python -m usv_torchrl.scenario from-chart`` on a 2 km x 2 km crop (Trondheim harbour,
the suite's ``trondheim_1``) as a user runs it (a fresh process, the reference path planned and
printed), three times with the OSM land cache warm; with ``--cold`` also once with an empty cache
(the one-off split of roaring-landmask's blob). Then evaluates each policy on the 41 maps (one boat
per map, start -> goal, ``max_steps`` 4000: twice the longest reference path, 1,986 m, at the paper
boat's 1 m/s; the route-guided policies with the suite's route margin, ``guidance_margin`` of
``conf/suite/real_waters.yaml``, unless ``--guidance-margin``) and prints a markdown table: success,
collision and timeout rates, median / p90 path ratio among successes, and the wall time. Needs the
charts extra only for the timing part.

    .venv/bin/python benchmarks/real_waters.py --skip-from-chart --guidance-margin 0.4 0.7 1.0 1.5
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from usv_torchrl.evaluate import evaluate_suite, route_guided  # noqa: E402
from usv_torchrl.evaluation.suite import load_scenario_dir, named_suite_config  # noqa: E402
from usv_torchrl.resources import conf_dir  # noqa: E402

POLICIES = ("shortest_path", "apf_route", "path_follower", "models/generalist.pt")
TRONDHEIM = ["--bbox", "10.3749", "63.4285", "10.4151", "63.4465", "--start=10.39813,63.43934",
             "--goal=10.41016,63.43933"]


def time_from_chart(cache: str | None) -> float:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    if cache is not None:
        env["USV_TORCHRL_CACHE"] = cache
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "usv_torchrl.scenario", "from-chart", *TRONDHEIM,
                              "-o", f"{tmp}/trondheim.yaml"], env=env, cwd=ROOT, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if out.returncode:
        raise SystemExit(out.stderr)
    print(f"  {out.stdout.strip()}")
    return wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", action="append", help=f"default: {', '.join(POLICIES)}")
    ap.add_argument("--max-steps", type=int, default=4000)
    ap.add_argument("--out", help="write each policy's suite files under OUT/<policy>/")
    ap.add_argument("--cold", action="store_true", help="also time from-chart with an empty OSM cache")
    ap.add_argument("--from-chart-only", action="store_true")
    ap.add_argument("--skip-from-chart", action="store_true", help="only the suite's table(s)")
    ap.add_argument("--guidance-margin", type=float, nargs="+",
                    help="route margin(s) of the route-guided policies, one table each (default: the suite's)")
    args = ap.parse_args()
    torch.set_grad_enabled(False)
    torch.set_num_threads(1)

    if not args.skip_from_chart:
        print("from-chart, 2 km x 2 km crop of Trondheim harbour, reference path included (fresh process each):")
        if args.cold:
            with tempfile.TemporaryDirectory() as cache:
                print(f"  cold cache: {time_from_chart(cache):.2f} s")
        walls = [time_from_chart(None) for _ in range(3)]
        print(f"  warm cache: median {statistics.median(walls):.2f} s of {', '.join(f'{w:.2f}' for w in walls)} s")
    if args.from_chart_only:
        return 0

    scenarios = load_scenario_dir(conf_dir() / "suites" / "real_waters")
    margins = args.guidance_margin or [named_suite_config("real_waters")["guidance_margin"]]
    for i, margin in enumerate(margins):
        print(f"\nreal_waters: {len(scenarios)} maps, max_steps {args.max_steps}, route margin of the "
              f"route-guided policies {margin:g} m\n")
        # the policies without a route sail the same at every margin: in the first table only
        policies = [p for p in args.policy or POLICIES if i == 0 or route_guided(p)]
        table(args, scenarios, margin, policies)
    return 0


def table(args, scenarios, margin: float, policies) -> None:
    print("| policy | route margin | success | collisions | timeouts | median path ratio | p90 path ratio | wall |")
    print("|---|---|---|---|---|---|---|---|")
    for policy in policies:
        t0 = time.perf_counter()
        out = Path(args.out) / f"margin_{margin:g}" / Path(policy).stem if args.out else None
        a = evaluate_suite(policy, scenarios, out, max_steps=args.max_steps, source="suite=real_waters",
                           guidance_margin=margin).aggregate
        wall = time.perf_counter() - t0

        def pct(key):
            return f"{100 * a[key]:.1f}%"

        def ratio(key):
            return "-" if a[key] is None else f"{a[key]:.3f}"

        route = "-" if a["guidance_margin"] is None else f"{a['guidance_margin']:g} m"
        print(f"| {policy} | {route} | {pct('success_rate')} ({a['successes']}/{a['maps']}) | "
              f"{pct('collision_rate')} | "
              f"{pct('timeout_rate')} | {ratio('median_path_ratio')} | {ratio('p90_path_ratio')} | {wall:.0f} s |",
              flush=True)


if __name__ == "__main__":
    sys.exit(main())
