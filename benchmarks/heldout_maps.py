"""Policies on the held-out maps a generalist preset evaluates during training (its ``evals.csv``).

    .venv/bin/python benchmarks/heldout_maps.py --preset generalist_water vo apf_moving path_follower_replan

Builds the ``eval.suite_maps`` validation maps of ``+experiment=PRESET`` (``training.factories.
load_validation_maps``: the pool's distribution, with its traffic and currents, from the pool's seed +
1000003) and evaluates each policy (a built-in name or a checkpoint, as ``checkpoint=``) on them,
one markdown row each: success, collision and timeout rates, median path / shortest path. Extra
Hydra overrides for the preset follow ``--``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from usv_torchrl.evaluate import evaluate_suite  # noqa: E402
from usv_torchrl.training.factories import load_config, load_validation_maps  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", required=True, help="a conf/experiment/ generalist preset")
    parser.add_argument("policies", nargs="+", help="built-in names or checkpoints")
    parser.add_argument("--threads", type=int, default=1)
    args, overrides = parser.parse_known_args()
    torch.set_num_threads(args.threads)
    torch.set_grad_enabled(False)
    cfg = load_config(overrides=[f"+experiment={args.preset}", *[o for o in overrides if o != "--"]])
    maps = load_validation_maps(cfg)
    if maps is None:
        raise SystemExit(f"+experiment={args.preset} trains on one fixed map: it has no held-out maps")
    print(f"| policy | maps | success | collision | timeout | median path ratio |  (+experiment={args.preset})")
    print("|---|---:|---:|---:|---:|---:|")
    for policy in args.policies:
        a = evaluate_suite(policy, maps).aggregate
        print(f"| {policy} | {a['maps']} | {100 * a['success_rate']:.1f}% | {100 * a['collision_rate']:.1f}% "
              f"| {100 * a['timeout_rate']:.1f}% | {a['median_path_ratio']:.3f} |")


if __name__ == "__main__":
    main()
