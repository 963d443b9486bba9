"""The classical baselines on a small random-traffic suite (docs/baselines.md, "Traffic baselines").

    python benchmarks/traffic_baselines.py                      # 50 maps, seed 7
    python benchmarks/traffic_baselines.py --maps 100 --seed 11 --policies vo apf

Maps: ``generated_suite(maps, seed)`` (the evaluation suite's generator), each with
``random_traffic(map, seed=(seed, i), n_vessels=(2, 8), track=planned_path(map))`` (vessels on
collision courses with the boat's planned route, all five encounter kinds equally likely).
``--give-way`` makes every vessel a ``give_way`` one. Each policy runs through
``usv_torchrl.evaluate.evaluate_suite``; prints one row per policy and the wall time, and with
``--failures`` then each policy's compliant / all encounters by kind and its failures by count.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import time

import torch

from usv_torchrl.evaluate import evaluate_suite
from usv_torchrl.evaluation.suite import generated_suite
from usv_torchrl.planning.route import planned_path
from usv_torchrl.scenario import random_traffic

POLICIES = ("apf", "apf_route", "path_follower", "vo", "vo_colregs", "apf_moving", "path_follower_replan")


def traffic_suite(n_maps: int, seed: int, give_way: bool = False):
    maps = []
    for i, sc in enumerate(generated_suite(n_maps, seed)):
        sc = random_traffic(sc, seed=(seed, i), n_vessels=(2, 8), track=planned_path(sc).tolist())
        if give_way:
            sc = dataclasses.replace(sc, vessels=tuple(dataclasses.replace(v, behaviour="give_way")
                                                       for v in sc.vessels))
            sc.validate()
        maps.append(sc)
    return maps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--maps", type=int, default=50)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--give-way", action="store_true", help="every vessel a give_way vessel")
    ap.add_argument("--policies", nargs="+", default=list(POLICIES))
    ap.add_argument("--failures", action="store_true", help="print the COLREG failures by kind")
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.set_grad_enabled(False)
    maps = traffic_suite(args.maps, args.seed, args.give_way)
    kind = "give_way" if args.give_way else "constant"
    print(f"{args.maps} maps, seed {args.seed}, {sum(len(m.vessels) for m in maps)} {kind} vessels")
    print("| policy | success | collision | vessel collision | timeout | encounters | compliance | near misses "
          "| median path ratio | s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    failures = {}
    for name in args.policies:
        t0 = time.perf_counter()
        result = evaluate_suite(name, maps)
        agg = result.aggregate
        dt = time.perf_counter() - t0
        failures[name] = _failures(result.per_map)

        def pct(key):
            v = agg.get(key)
            return "-" if v is None else f"{100 * v:.1f}%"
        ratio = agg.get("median_path_ratio")
        print(f"| {name} | {pct('success_rate')} | {pct('collision_rate')} | {pct('vessel_collision_rate')} "
              f"| {pct('timeout_rate')} | {agg.get('encounters')} | {pct('colregs_compliance_rate')} "
              f"| {pct('near_miss_rate')} | {'-' if ratio is None else f'{ratio:.3f}'} | {dt:.1f} |", flush=True)
    if args.failures:
        for name, (kinds, reasons) in failures.items():
            print(f"{name}: compliant/encounters {kinds}; failures {reasons}")


def _failures(per_map) -> tuple[dict, dict]:
    """``({kind: "compliant/all"}, {"kind: failure": count})``; kind ``"escaped"`` counts the
    encounters that began as an escape (``docs/metrics.md``), of every kind."""
    seen, ok, why = collections.Counter(), collections.Counter(), collections.Counter()
    for m in per_map:
        for e in m["encounters"]:
            for kind in (e["encounter"], "escaped") if e["escaped"] else (e["encounter"],):
                seen[kind] += 1
                ok[kind] += bool(e["compliant"])
            why.update(f"{e['encounter']}: {f}" for f in e["failures"])
    return {k: f"{ok[k]}/{n}" for k, n in sorted(seen.items())}, dict(why.most_common())


if __name__ == "__main__":
    main()
