"""``vo_colregs_rollout`` with other look-ahead settings, on a named suite: one markdown row per setting.

    PYTHONPATH=. .venv/bin/python benchmarks/rollout_settings.py --seed 7002 --maps 200 \\
        --set "" --set pass_side_cost=0 --set pass_side_cost=50,near_miss_cost=10

Each ``--set`` is a comma-separated list of ``RolloutPlanner`` keyword arguments laid over the
builtin's (``usv_torchrl.controllers.traffic.VO_COLREGS_ROLLOUT``; ``""``: the builtin itself),
e.g. ``stand_on=0`` or ``horizon=25``; the planner runs over ``vo_colregs`` (over ground) as the
builtin does, on the suite's maps (``--seed`` draws a generated suite's maps from another seed:
the maps the builtin's settings were chosen on are seed 7002's, apart from the suite's). Columns as
``named_suites.py``'s; ``--failures`` prints each row's COLREG failures by kind.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from suite_cli import add_suite_arguments, baseline_env, load_suite  # noqa: E402
from traffic_baselines import _failures  # noqa: E402

from usv_torchrl.controllers.colregs_vo import ColregsVelocityObstaclePolicy  # noqa: E402
from usv_torchrl.controllers.rollout import RolloutPlanner  # noqa: E402
from usv_torchrl.controllers.traffic import VO_COLREGS_ROLLOUT  # noqa: E402
from usv_torchrl.evaluation.suite import suite_evaluation  # noqa: E402

INTS = ("horizon", "samples", "block", "rows", "seed")
BOOLS = ("stand_on",)


def parse_settings(text: str) -> dict:
    """``"a=1,b=2"`` -> ``{"a": 1.0, "b": 2.0}`` (ints and bools where ``RolloutPlanner`` takes them)."""
    out = {}
    for item in filter(None, (x.strip() for x in text.split(","))):
        name, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--set: {item!r} is not name=value")
        out[name] = bool(int(value)) if name in BOOLS else int(value) if name in INTS else float(value)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_suite_arguments(parser)
    parser.add_argument("--set", action="append", default=None, help="settings over the builtin's (repeatable)")
    parser.add_argument("--failures", action="store_true")
    args = parser.parse_args()
    config, maps = load_suite(args)
    print(f"builtin: {VO_COLREGS_ROLLOUT}")
    print("| settings | maps | success | collision | near miss | COLREG compliant | median path ratio | s |")
    print("|---|---|---|---|---|---|---|---|")
    failures = []
    for text in args.set or [""]:
        settings = dict(VO_COLREGS_ROLLOUT, **parse_settings(text))
        env = baseline_env("vo_colregs_rollout", config, maps)
        planner = RolloutPlanner(env, ColregsVelocityObstaclePolicy.from_env(env, current_aware=True), **settings)
        t = time.perf_counter()
        result = suite_evaluation(planner, maps, {}, env=env, policy_name="vo_colregs_rollout")
        agg = result.aggregate

        def pct(x):
            return "-" if x is None else f"{100 * x:.1f}%"

        ratio = agg["median_path_ratio"]
        print(f"| {text or 'the builtin'} | {agg['maps']} | {pct(agg['success_rate'])} | {pct(agg['collision_rate'])} "
              f"| {pct(agg.get('near_miss_rate'))} | {pct(agg.get('colregs_compliance_rate'))} "
              f"| {'-' if ratio is None else f'{ratio:.3f}'} | {time.perf_counter() - t:.1f} |", flush=True)
        if args.failures and agg.get("encounters"):
            failures.append((text or "the builtin", *_failures(result.per_map)))
    for text, kinds, reasons in failures:
        print(f"{text}: compliant/encounters {kinds}; failures {reasons}")


if __name__ == "__main__":
    main()
