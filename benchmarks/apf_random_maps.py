"""Success / collision / timeout rates of the APF baseline (``PotentialFieldPolicy``) on random maps.

    .venv/bin/python benchmarks/apf_random_maps.py                 # k_nearest 8 and 5, tuned gains
    .venv/bin/python benchmarks/apf_random_maps.py --k 8 --maps 50 --seed 12345
    .venv/bin/python benchmarks/apf_random_maps.py --gain repulsive_gain=0.8 --gain tangential_gain=0

Maps: ``random_scenarios(maps, seed, size=(20, 20), n_obstacles=(20, 40))`` (start (1, 1), goal
(19, 19)). One batched ``USVEnv`` with one map per boat (``direction="forward"``,
``min_speed=0.2``, ``max_steps=150``), one ``env.rollout(150, policy, break_when_any_done=False,
break_when_all_done=True)``; each boat's outcome is read at its first done step. Prints markdown.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from usv_torchrl.controllers.potential_field import PotentialFieldPolicy  # noqa: E402
from usv_torchrl.envs import USVEnv  # noqa: E402
from usv_torchrl.scenario.generator import random_scenarios  # noqa: E402

MAX_STEPS = 150


@torch.no_grad()
def evaluate(maps, k: int, gains: dict[str, float]) -> dict[str, float]:
    """Outcome rates and mean steps of successful boats, one boat per map."""
    env = USVEnv(maps, batch_size=[len(maps)], direction="forward", k_nearest=k, min_speed=0.2, max_steps=MAX_STEPS)
    policy = PotentialFieldPolicy.from_env(env, **gains)
    td = env.rollout(MAX_STEPS, policy, break_when_any_done=False, break_when_all_done=True)
    nxt = td.get("next")
    done = nxt.get("done")[..., 0]  # [N, T]
    t = done.shape[1]
    # First done step per boat (the last step if it never ended: cannot happen with max_steps = T).
    first = torch.where(done, torch.arange(t), t).amin(-1).clamp(max=t - 1)
    rows = torch.arange(len(maps))
    success = nxt.get("success")[rows, first, 0]
    collision = nxt.get("collision")[rows, first, 0]
    timeout = ~(success | collision)
    steps = (first + 1).float()
    return {
        "success": success.float().mean().item(),
        "collision": collision.float().mean().item(),
        "timeout": timeout.float().mean().item(),
        "steps_success": steps[success].mean().item() if success.any() else float("nan"),
        "failed_maps": [i for i in range(len(maps)) if not success[i]],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--maps", type=int, default=50)
    parser.add_argument("--seed", type=int, default=12345)
    parser.add_argument("--k", type=int, nargs="+", default=[8, 5], help="k_nearest values to evaluate")
    parser.add_argument("--gain", action="append", default=[], metavar="NAME=VALUE", help="override one gain")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--show-failures", action="store_true", help="list the maps each k failed on")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    gains = {}
    for item in args.gain:
        name, value = item.split("=", 1)
        gains[name] = float(value)

    t0 = time.perf_counter()
    maps = random_scenarios(args.maps, seed=args.seed, size=(20, 20), n_obstacles=(20, 40))
    t_maps = time.perf_counter() - t0
    shown = PotentialFieldPolicy(0, **gains).gains()
    print(f"APF on {args.maps} random maps (seed {args.seed}, 20x20, 20-40 obstacles; {t_maps:.1f} s to generate)")
    print("gains: " + ", ".join(f"{n}={v:g}" for n, v in shown.items()))
    print()
    print("| k_nearest | success | collision | timeout | mean steps (successes) | eval s |")
    print("|---|---|---|---|---|---|")
    failures = {}
    for k in args.k:
        t0 = time.perf_counter()
        r = evaluate(maps, k, gains)
        dt = time.perf_counter() - t0
        failures[k] = r["failed_maps"]
        print(
            f"| {k} | {r['success']:.0%} | {r['collision']:.0%} | {r['timeout']:.0%} | "
            f"{r['steps_success']:.1f} | {dt:.1f} |"
        )
    if args.show_failures:
        for k, f in failures.items():
            print(f"k={k} failed maps: {f}")


if __name__ == "__main__":
    main()
