"""Every policy on the named suites (``suite=imazu|traffic|currents``): one markdown table.

    .venv/bin/python benchmarks/named_suites.py                                  # the built-ins + generalist
    .venv/bin/python benchmarks/named_suites.py --checkpoint A.pt --suite traffic --maps 20

Rows: each suite (``conf/suite/<name>.yaml``, read as ``python -m usv_torchrl.evaluate suite=<name>``
reads it) x each policy: the built-in planners ``shortest_path`` (the reference, no boat),
``apf``, ``apf_route``, ``path_follower``, the traffic baselines ``vo``, ``vo_colregs``, ``vo_current``,
``apf_moving``, ``path_follower_replan``, then every ``--checkpoint`` (default
``models/generalist.pt``). Columns: success, collision, near-miss and COLREG-compliance rates
(``docs/metrics.md``; ``-`` where the maps have no vessels or the policy simulates no boat),
median path / shortest path, and the seconds each evaluation took (maps built once per suite,
not counted). ``--maps N`` takes the first N maps of a generated suite (a shipped one is whole).
``--policies`` replaces the list of policies; ``--failures`` then prints each policy's compliant /
all encounters by kind and its COLREG failures by count (``traffic_baselines.py``'s breakdown).
The route-guided policies sail the suite's route margin (``guidance_margin`` of its config; the
policy's own where it has none); ``--guidance-margin M ...`` gives one row per margin instead, and
``--seed S`` draws a generated suite's maps from another seed (maps to choose a setting on, apart
from the suite's):

    .venv/bin/python benchmarks/named_suites.py --suite currents --seed 7001 --maps 200 \
        --policies models/generalist_water.pt vo --guidance-margin 0.4 0.6 1.0
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from traffic_baselines import _failures  # noqa: E402

from usv_torchrl.controllers.traffic import TRAFFIC_BUILTINS  # noqa: E402
from usv_torchrl.evaluate import BUILTIN_POLICIES, evaluate_suite, route_guided  # noqa: E402
from usv_torchrl.evaluation.suite import named_suite_config, suite_maps  # noqa: E402

SUITES = ("imazu", "traffic", "currents")
BUILTINS = ("shortest_path", "apf", "apf_route", "path_follower", *TRAFFIC_BUILTINS)


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.1f}%"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", action="append", choices=SUITES, help="a suite (repeatable; default all)")
    parser.add_argument("--checkpoint", action="append", help="a learned policy (repeatable)")
    parser.add_argument("--maps", type=int, default=None, help="first N maps of a generated suite")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--policies", nargs="+", help="these policies only (built-in names or checkpoints)")
    parser.add_argument("--failures", action="store_true", help="print the COLREG failures by kind")
    parser.add_argument("--seed", type=int, default=None, help="a generated suite's maps from this seed")
    parser.add_argument("--guidance-margin", type=float, nargs="+",
                        help="route margins of the route-guided policies, a row each (default: the suite's)")
    args = parser.parse_args()
    assert set(BUILTINS) == set(BUILTIN_POLICIES)
    torch.set_num_threads(args.threads)
    torch.set_grad_enabled(False)
    policies = args.policies or [*BUILTINS, *(args.checkpoint or ["models/generalist.pt"])]
    failures = []

    print("| suite | policy | route margin | maps | success | collision | near miss | COLREG compliant "
          "| median path ratio | s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in args.suite or SUITES:
        config = named_suite_config(name, args.maps, args.seed)
        maps = suite_maps(config)
        for policy in policies:
            margins = args.guidance_margin if args.guidance_margin and route_guided(policy) else \
                [config.get("guidance_margin")]
            for margin in margins:
                t = time.perf_counter()
                result = evaluate_suite(policy, maps, max_steps=config.get("max_steps"), guidance_margin=margin)
                agg = result.aggregate
                if args.failures and agg["encounters"]:
                    failures.append((name, policy, *_failures(result.per_map)))
                ratio, route = agg["median_path_ratio"], agg["guidance_margin"]
                print(f"| {name} | {policy} | {'-' if route is None else f'{route:g} m'} | {agg['maps']} "
                      f"| {_pct(agg['success_rate'])} | {_pct(agg['collision_rate'])} "
                      f"| {_pct(agg['near_miss_rate'])} | {_pct(agg['colregs_compliance_rate'])} "
                      f"| {'-' if ratio is None else f'{ratio:.3f}'} | {time.perf_counter() - t:.1f} |", flush=True)
    for name, policy, kinds, reasons in failures:
        print(f"{name} {policy}: compliant/encounters {kinds}; failures {reasons}")


if __name__ == "__main__":
    main()
