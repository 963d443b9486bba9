"""What a residual actor's prior costs per call: the potential field with moving obstacles and the
velocity-obstacle planner, on a batch of observations.

    .venv/bin/python benchmarks/prior_cost.py                       # batch 256, 3 and 8 vessel slots
    .venv/bin/python benchmarks/prior_cost.py --batch 32 --k-vessels 8

Times ``actions()`` (no gradient, ``--threads`` torch threads) on random observations of the
generalists' layout (8 obstacle slots, ``--k-vessels`` vessel slots, the flow sensor): ``--calls``
calls after 5 warm-up calls, printed as milliseconds per call. Without ``algo.residual.cache_prior``
a training update calls the prior twice on a sampled batch (``algo.batch_size``, 256); with it, once
per stored transition and its next state.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from usv_torchrl.controllers.moving_potential_field import MovingPotentialFieldPolicy  # noqa: E402
from usv_torchrl.controllers.observation import observation_size  # noqa: E402
from usv_torchrl.controllers.velocity_obstacle import VelocityObstaclePolicy  # noqa: E402
from usv_torchrl.envs.usv_env import USVEnvConfig  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--k-vessels", type=int, nargs="+", default=[3, 8])
    parser.add_argument("--calls", type=int, default=50)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    limits = USVEnvConfig().kinematics
    print(f"| prior | vessel slots | ms per call (batch {args.batch}) |")
    print("|---|---:|---:|")
    for kv in args.k_vessels:
        obs = 0.3 * torch.randn(args.batch, observation_size(8, kv, True))
        for name, prior in (("apf_moving", MovingPotentialFieldPolicy(8, kv, 10.0, limits, observe_current=True)),
                            ("vo", VelocityObstaclePolicy(8, kv, 10.0, limits, observe_current=True))):
            with torch.no_grad():
                for _ in range(5):
                    prior.actions(obs)
                t0 = time.perf_counter()
                for _ in range(args.calls):
                    prior.actions(obs)
            print(f"| {name} | {kv} | {(time.perf_counter() - t0) / args.calls * 1e3:.2f} |")


if __name__ == "__main__":
    main()
