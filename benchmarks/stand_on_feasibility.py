"""Could the stand-on boat have kept its course and speed? The islands on the held line, per failed encounter.

    PYTHONPATH=. .venv/bin/python benchmarks/stand_on_feasibility.py [--policies vo_colregs ...] [--maps N] [--seed S]

Rule 17(a)(i) asks a stand-on boat (``crossing_stand_on``, ``overtaken``; ``docs/metrics.md``) to
keep its course and speed from the encounter's beginning until action is permitted. For every such
encounter a policy fails with ``course not kept`` or ``speed not kept`` on the traffic suite, this
sails the counterfactual: the boat holds the heading and speed it had at the beginning (a straight
line at constant speed; the vessels as they sailed, which on the suite's ``constant`` vessels is
what they would have done), and the metric's own thresholds (``EncounterRules``) give the step at
which action would then have been permitted (hull clearance within ``action_distance``, or the
risk of collision left with ``TCPA <= stand_on_action_time``, or the pass). The held line up to
that step is checked against the map: an island grown by the safety radius (the planner's
``obstacle_geometries``) or the edge of the water on it means the hold runs aground, whatever the
planner: that failure is **forced** by the map. The rest are **holdable** as far as the islands
go (the bound is optimistic: the vessel itself, the room to act after the hold and the
multi-vessel suspension are not checked).

Printed per policy: the stand-on encounters, those failed on course or speed, and how many of
those are forced; then the whole suite's compliance with the forced ones counted compliant (an
upper bound on what keeping the stand-on rule alone could add, ignoring those that are holdable
but failed for another reason too).
"""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

import torch
from shapely.geometry import LineString, box
from shapely.ops import unary_union

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from suite_cli import add_suite_arguments, baseline_env, load_suite  # noqa: E402

from usv_torchrl.controllers.traffic import traffic_policy  # noqa: E402
from usv_torchrl.envs.first_episode import suite_rollout  # noqa: E402
from usv_torchrl.envs.vessels import closest_approach  # noqa: E402
from usv_torchrl.evaluation.encounters import EncounterRules, episode_encounters  # noqa: E402
from usv_torchrl.evaluation.suite import first_episode_tracks  # noqa: E402
from usv_torchrl.scenario.free_water import obstacle_geometries  # noqa: E402

STAND_ON = ("crossing_stand_on", "overtaken")
HOLD_FAILURES = ("course not kept", "speed not kept")


def held_line(p: torch.Tensor, q: torch.Tensor, radius: float, b: int, dt: float, rules: EncounterRules):
    """``(start, end)`` of the straight line the boat would sail holding its state of step ``b``
    until action is permitted (module docstring): ``p [T, 2]`` the boat's positions, ``q [T, 2]``
    the vessel's, ``radius`` its hull."""
    v = (p[b] - p[b - 1]) / dt if b > 0 else (p[1] - p[0]) / dt  # the metric's velocity of state b
    t = torch.arange(p.shape[0] - b, dtype=p.dtype)
    hold = p[b] + t[:, None] * dt * v  # [T - b, 2]
    vq = torch.cat(((q[b + 1:b + 2] - q[b:b + 1]), (q[b + 1:] - q[b:-1])), 0) / dt  # the vessel's
    offset = q[b:] - hold
    clearance = offset.norm(dim=-1) - radius
    dcpa, tcpa = closest_approach(offset, vq - v)
    risk = (clearance <= rules.detection_range) & (dcpa - radius < rules.safety_domain) & (tcpa > 0) \
        & (tcpa <= rules.risk_horizon)
    permitted = (clearance <= rules.action_distance) | (risk & (tcpa <= rules.stand_on_action_time))
    opening = (clearance[1:] > clearance[:-1]).nonzero()
    end = int(opening[0]) if len(opening) else len(t) - 1
    if bool(permitted[: end + 1].any()):
        end = int(permitted.int().argmax())
    return hold[0], hold[end]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policies", nargs="+", default=["vo_colregs"], help="traffic baselines")
    add_suite_arguments(parser, choose_suite=False)
    args = parser.parse_args()
    rules = EncounterRules()
    config, maps = load_suite(args)
    water = [unary_union(obstacle_geometries(s)).union(box(0, 0, *s.size).exterior.buffer(s.safety_radius))
             for s in maps]

    print("| policy | encounters | compliant | stand-on | stand-on failed on course or speed | of those forced "
          "by the map | compliance with the forced counted compliant |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name in args.policies:
        env = baseline_env(name, config, maps)
        td, ep = suite_rollout(traffic_policy(name, env), env)
        count = collections.Counter()
        for i, p, heading, q, radius in first_episode_tracks(td, ep, maps):
            if not radius.numel():
                continue
            s, p, q = maps[i], p.double(), q.double()
            for e in episode_encounters(p, heading, q, radius, dt=env.limits.dt, rules=rules):
                count["encounters"] += 1
                count["compliant"] += bool(e["compliant"])
                if e["encounter"] not in STAND_ON:
                    continue
                count["stand_on"] += 1
                if not set(e["failures"]) & set(HOLD_FAILURES):
                    continue
                count["failed_hold"] += 1
                a, b = held_line(p, q[:, e["vessel"]], s.vessels[e["vessel"]].radius, e["begin_step"],
                                 env.limits.dt, rules)
                line = LineString([a.tolist(), b.tolist()]) if float((b - a).norm()) > 1e-9 else None
                count["forced"] += bool(line is not None and line.intersects(water[i]))
        bound = (count["compliant"] + count["forced"]) / max(count["encounters"], 1)
        print(f"| {name} | {count['encounters']} | {count['compliant']} "
              f"({100 * count['compliant'] / max(count['encounters'], 1):.1f}%) | {count['stand_on']} "
              f"| {count['failed_hold']} | {count['forced']} | {100 * bound:.1f}% |", flush=True)


if __name__ == "__main__":
    main()
