"""Tune the potential field for the route-guided observation (``apf_route``, the generalist's prior).

    .venv/bin/python benchmarks/apf_route_gains.py                 # 400 maps of seed 7, 18 settings
    .venv/bin/python benchmarks/apf_route_gains.py --maps 200 --seed 2026

With ``USVEnv(guidance="route")`` the goal features point 1.5 m along each map's planned route
(``usv_torchrl/planning/route.py``); the field's repulsion then only has to keep the boat off what
the route passes close to. Grid: repulsive gain x influence distance x tangential gain, the other
gains at the defaults of ``PotentialFieldPolicy``; tune on a seed that no evaluation uses. Prints a
markdown table (best success first) and the ``ROUTE_GUIDED_GAINS`` row.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from usv_torchrl.controllers.potential_field import ROUTE_GUIDED_GAINS, PotentialFieldPolicy  # noqa: E402
from usv_torchrl.evaluate import default_env_options  # noqa: E402
from usv_torchrl.evaluation.suite import generated_suite, make_suite_env, suite_evaluation  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", type=int, default=400)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.set_grad_enabled(False)

    t = time.perf_counter()
    maps = generated_suite(args.maps, args.seed, size=(20.0, 20.0), n_obstacles=(20, 40))
    options = dict(default_env_options(8), guidance="route")
    env = make_suite_env(maps, options, None, "cpu")  # plans every route once
    print(f"{args.maps} maps (seed {args.seed}) generated and planned in {time.perf_counter() - t:.1f} s\n")
    rows = []
    grid = itertools.product([0.1, 0.2, 0.4], [0.6, 0.8, 1.0], [1.0, 3.4])
    for repulsive, influence, tangential in grid:
        gains = {"repulsive_gain": repulsive, "influence_distance": influence, "tangential_gain": tangential}
        policy = PotentialFieldPolicy.from_env(env, **gains)
        agg = suite_evaluation(policy, maps, options, policy_name="apf_route", env=env).aggregate
        rows.append((agg["success_rate"], -agg["collision_rate"], gains, agg))
    print("| repulsive_gain | influence_distance | tangential_gain | success | collision "
          "| median path / shortest | chosen |")
    print("|---|---|---|---|---|---|---|")
    chosen = dict(PotentialFieldPolicy(8).gains(), **ROUTE_GUIDED_GAINS)
    for _, _, g, agg in sorted(rows, key=lambda r: (r[0], r[1]), reverse=True):
        mark = "yes" if all(chosen[k] == v for k, v in g.items()) else ""
        print(f"| {g['repulsive_gain']} | {g['influence_distance']} | {g['tangential_gain']} "
              f"| {100 * agg['success_rate']:.1f}% | {100 * agg['collision_rate']:.1f}% "
              f"| {agg['median_path_ratio']:.3f} | {mark} |")


if __name__ == "__main__":
    main()
