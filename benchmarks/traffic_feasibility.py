"""Which of a planner's failures on a named suite can be sailed at all (issue 13): a sampled search.

    PYTHONPATH=. .venv/bin/python benchmarks/traffic_feasibility.py [--suite traffic] [--policy vo_current] \
        [--tries 1024] [--seed S --maps M]

The suite's ``traffic`` and ``currents`` targets ask a success rate that a planner can only reach
where the maps can be sailed at all by a boat under these kinematics. The traffic generator
(``usv_torchrl/scenario/traffic.py``) lays every vessel on a collision course with the nominal
track, and its ``constant`` vessels never give way, so some meetings may leave the boat (which
starts at rest) no way out. For each map that ``--policy`` fails as the suite sails it, this
replicates the map on ``--tries`` boats that sail the planner's action plus Gaussian noise, a
standard deviation per boat spread evenly over ``[0, 1]`` (the action's range is [-1, 1]) and
drawn afresh at every step, and counts the boats that reach the goal. A map where any boat
arrives is sailable (the search found a way); one where none does is *not found*: either
infeasible or beyond this search, so the count of those is an estimate, not a proof. Prints one
row per failed map (its outcome; for a hit with a vessel, that vessel's speed and course from
the start -> goal line; the tries that arrived) and the total.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import torch
from tensordict.nn import TensorDictModuleBase

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from suite_cli import add_suite_arguments, baseline_env, load_suite  # noqa: E402

from usv_torchrl.controllers.traffic import TRAFFIC_BUILTINS, traffic_policy  # noqa: E402
from usv_torchrl.envs.first_episode import suite_rollout  # noqa: E402


class NoisyPlanner(TensorDictModuleBase):
    """The planner's action plus ``N(0, sigma_i^2)`` noise per boat ``i`` and step, clipped to [-1, 1]."""

    in_keys = ["observation"]
    out_keys = ["action"]

    def __init__(self, planner, sigma: torch.Tensor, seed: int) -> None:
        super().__init__()
        self.planner, self.sigma = planner, sigma.unsqueeze(-1)
        self.generator = torch.Generator().manual_seed(seed)

    def forward(self, td):
        action = self.planner(td).get("action")
        noise = torch.randn(action.shape, generator=self.generator) * self.sigma
        td.set("action", (action + noise).clamp(-1.0, 1.0))
        return td


def _vessel_hit(scenario, td, row: int, last: int) -> str:
    """``no``, or the vessel nearest the boat at the step its run ended (row ``row`` of the planner's
    rollout ``td``) where that step was a hit with a vessel: its speed and its course relative to
    the start -> goal line (0: the boat's way, 180: head-on)."""
    nxt = td.get("next")
    if "vessel_collision" not in nxt.keys() or not bool(nxt.get("vessel_collision")[row, last, 0]):
        return "no"
    boat = nxt.get("position")[row, last]
    vessel = scenario.vessels[int((nxt.get("vessel_position")[row, last] - boat).norm(dim=-1).argmin())]
    line = math.degrees(math.atan2(scenario.goal[1] - scenario.start[1], scenario.goal[0] - scenario.start[0]))
    course = (vessel.heading_deg - line + 180.0) % 360.0 - 180.0
    return f"yes ({vessel.speed:.2f} m/s, {course:+.0f} deg)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_suite_arguments(parser)
    parser.add_argument("--policy", default="vo_current", choices=TRAFFIC_BUILTINS)
    parser.add_argument("--tries", type=int, default=1024, help="noisy boats per failed map")
    args = parser.parse_args()
    config, maps = load_suite(args)
    # the planner alone on every map at once, as the suite sails it: its failures and how they ended
    env = baseline_env(args.policy, config, maps)
    planned, outcome = suite_rollout(traffic_policy(args.policy, env), env)
    failed = [i for i, ok in enumerate(outcome["success"]) if not ok]
    sigma = torch.linspace(0.0, 1.0, args.tries)
    print(f"{args.policy} on {args.suite} ({len(maps)} maps): {len(failed)} failed; {args.tries} noisy tries each, "
          "noise std spread over [0, 1]")
    print("| map | outcome | hit a vessel (its speed, course from the start -> goal line) | tries that arrived "
          "| smallest noise std that arrived | s |")
    print("|---|---|---|---:|---:|---:|")
    found = 0
    for i in failed:
        t = time.perf_counter()
        env = baseline_env(args.policy, config, [maps[i]] * args.tries)
        _, episode = suite_rollout(NoisyPlanner(traffic_policy(args.policy, env), sigma, seed=i), env)
        arrived = torch.as_tensor(episode["success"])
        found += bool(arrived.any())
        least = f"{sigma[arrived].min().item():.3f}" if arrived.any() else "-"
        last = int(outcome["last"][i])
        ended = "collision" if outcome["collision"][i] else "timeout"
        hit = _vessel_hit(maps[i], planned, i, last) if outcome["collision"][i] else "no"
        print(f"| {maps[i].name} | {ended} | {hit} | {int(arrived.sum())} "
              f"| {least} | {time.perf_counter() - t:.1f} |", flush=True)
    print(f"sailable (a try arrived): {found} of {len(failed)} failed maps; not found: {len(failed) - found} "
          f"({100 * (len(failed) - found) / len(maps):.1f}% of the suite)")


if __name__ == "__main__":
    main()
