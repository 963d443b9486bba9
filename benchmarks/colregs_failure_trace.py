"""Where ``vo_colregs_rollout``'s COLREG failures come from: the duties' view at the decision that made each one.

    PYTHONPATH=. .venv/bin/python benchmarks/colregs_failure_trace.py [--seed 7002 --maps 200] [--list]

Sails the builtin ``vo_colregs_rollout`` on a traffic suite's maps (the suite's, or ``--seed``'s)
and, for every encounter the metrics (``usv_torchrl.evaluation.encounters``) fail on ``course not
kept`` (a stand-on role) or ``port alteration``, finds the first state at which the boat is off:
its heading more than ``stand_on_tolerance_deg`` from the beginning's (suspensions not followed), or
``min_alteration_deg`` or more to port of it. The decision that led there is the planner's at the
state before; what its :class:`~usv_torchrl.controllers.colregs_duties.ColregsDuties` said of that
vessel then is the failure's **view**:

* ``not begun``: no encounter with the vessel yet (the duties begin one later than the metrics);
* ``role differs``: begun with another role than the metrics' (classified at another state);
* ``passed``: passed already by the duties' account;
* ``permitted`` (stand-on): action permitted already;
* ``suspended`` (stand-on): held off by a duty to keep out of the way of another vessel;
* ``hold refused`` (stand-on): a hold required, not kept (its future collided in the model);
* ``held`` (stand-on): the hold kept, the course left all the same (the base's ``command``);
* ``no port, kept`` / ``no port, searched`` (port alteration): the duty to make no port turn known
  to the look-ahead, the boat's committed future checked only, or searched.

Printed: one line per failure with ``--list``; the counts by failure and view.
"""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

import torch
from tensordict.nn import TensorDictModuleBase

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from suite_cli import add_suite_arguments, baseline_env, load_suite  # noqa: E402

from usv_torchrl.controllers.traffic import traffic_policy  # noqa: E402
from usv_torchrl.envs.colregs import Encounter, wrap_degrees  # noqa: E402
from usv_torchrl.envs.first_episode import suite_rollout  # noqa: E402
from usv_torchrl.evaluation.encounters import ENCOUNTER_NAMES, EncounterRules, episode_encounters  # noqa: E402
from usv_torchrl.evaluation.suite import first_episode_tracks  # noqa: E402

STAND_ON = ("crossing_stand_on", "overtaken")
KEYS = ("role", "begun", "passed", "holding", "permitted", "pending")


class Recorder(TensorDictModuleBase):
    """The planner, recording after each decision its duties' state and whether it held or searched."""

    def __init__(self, planner):
        super().__init__()
        self.planner, self.in_keys, self.out_keys = planner, planner.in_keys, planner.out_keys
        self.log: list[dict] = []

    def forward(self, td):
        out = self.planner(td)
        s = self.planner.duty.state
        self.log.append({k: s[k].clone() for k in KEYS}
                        | {"held": self.planner.held.clone(), "searched": self.planner.searched.clone()})
        return out


def view(d: dict, i: int, j: int, role: str, failure: str) -> str:
    """The duties' view of vessel ``j`` of boat ``i`` at decision ``d`` (module docstring)."""
    if not bool(d["begun"][i, j]):
        return "not begun"
    if ENCOUNTER_NAMES[Encounter(int(d["role"][i, j]))] != role:
        return "role differs"
    if bool(d["passed"][i, j]):
        return "passed"
    if failure == "port alteration":
        return "no port, searched" if bool(d["searched"][i]) else "no port, kept"
    if bool(d["permitted"][i, j]):
        return "permitted"
    if bool(d["pending"][i, j]) or not bool(d["holding"][i, j]):
        return "suspended"
    return "held" if bool(d["held"][i]) else "hold refused"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_suite_arguments(parser, choose_suite=False)
    parser.add_argument("--list", action="store_true", help="one line per failure")
    args = parser.parse_args()
    rules = EncounterRules()
    config, maps = load_suite(args)
    env = baseline_env("vo_colregs_rollout", config, maps)
    recorder = Recorder(traffic_policy("vo_colregs_rollout", env))
    td, ep = suite_rollout(recorder, env)
    count, encounters = collections.Counter(), 0
    for i, position, h, vessels, radius in first_episode_tracks(td, ep, maps):
        if not radius.numel():
            continue
        for e in episode_encounters(position, h, vessels, radius, dt=env.limits.dt, rules=rules):
            encounters += 1
            b, c, j = e["begin_step"], e["pass_step"], e["vessel"]
            turn = wrap_degrees(torch.rad2deg(h[b : c + 1] - h[b]))  # + port
            for failure in ("course not kept", "port alteration"):
                if failure not in e["failures"] or (failure == "course not kept" and e["encounter"] not in STAND_ON):
                    continue
                off = turn.abs() > rules.stand_on_tolerance_deg if failure == "course not kept" \
                    else turn >= rules.min_alteration_deg
                t = b + int(off.int().argmax())
                seen = view(recorder.log[t - 1], i, j, e["encounter"], failure)  # t > b >= 0
                count[(e["encounter"], failure, seen)] += 1
                if args.list:
                    print(f"map {i} vessel {j} {e['encounter']} begun {b} passed {c}: {failure} at {t}; {seen}")
    print(f"{len(maps)} maps, {encounters} encounters; failures by the duties' view at the decision before:")
    for (role, failure, seen), n in sorted(count.items(), key=lambda x: (x[0][0], x[0][1], -x[1])):
        print(f"  {role}: {failure}: {seen}: {n}")


if __name__ == "__main__":
    main()
