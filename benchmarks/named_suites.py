"""Every policy on the named suites (``suite=imazu|traffic|currents``): one markdown table.

    .venv/bin/python benchmarks/named_suites.py                                  # the built-ins + generalist
    .venv/bin/python benchmarks/named_suites.py --checkpoint A.pt --suite traffic --maps 20

Rows: each suite (``conf/suite/<name>.yaml``, read as ``python -m usv_torchrl.evaluate suite=<name>``
reads it) x each policy: the built-in planners ``shortest_path`` (the reference, no boat),
``apf``, ``apf_route``, ``path_follower``, the traffic baselines ``vo``, ``vo_colregs``,
``apf_moving``, ``path_follower_replan``, then every ``--checkpoint`` (default
``models/generalist.pt``). Columns: success, collision, near-miss and COLREG-compliance rates
(``docs/metrics.md``; ``-`` where the maps have no vessels or the policy simulates no boat),
median path / shortest path, and the seconds each evaluation took (maps built once per suite,
not counted). ``--maps N`` takes the first N maps of a generated suite (a shipped one is whole).
``--policies`` replaces the list of policies; ``--failures`` then prints each policy's compliant /
all encounters by kind and its COLREG failures by count (``traffic_baselines.py``'s breakdown).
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
from usv_torchrl.evaluate import BUILTIN_POLICIES, evaluate_suite  # noqa: E402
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
    args = parser.parse_args()
    assert set(BUILTINS) == set(BUILTIN_POLICIES)
    torch.set_num_threads(args.threads)
    torch.set_grad_enabled(False)
    policies = args.policies or [*BUILTINS, *(args.checkpoint or ["models/generalist.pt"])]
    failures = []

    print("| suite | policy | maps | success | collision | near miss | COLREG compliant | median path ratio | s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in args.suite or SUITES:
        config = named_suite_config(name)
        if args.maps is not None and config.get("generator"):
            config["n_maps"] = args.maps
        maps = suite_maps(config)
        for policy in policies:
            t = time.perf_counter()
            result = evaluate_suite(policy, maps)
            agg = result.aggregate
            if args.failures and agg["encounters"]:
                failures.append((name, policy, *_failures(result.per_map)))
            ratio = agg["median_path_ratio"]
            print(f"| {name} | {policy} | {agg['maps']} | {_pct(agg['success_rate'])} | {_pct(agg['collision_rate'])} "
                  f"| {_pct(agg['near_miss_rate'])} | {_pct(agg['colregs_compliance_rate'])} "
                  f"| {'-' if ratio is None else f'{ratio:.3f}'} | {time.perf_counter() - t:.1f} |", flush=True)
    for name, policy, kinds, reasons in failures:
        print(f"{name} {policy}: compliant/encounters {kinds}; failures {reasons}")


if __name__ == "__main__":
    main()
