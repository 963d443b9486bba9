"""How much the learned correction of a residual actor changes its prior's actions.

    .venv/bin/python benchmarks/residual_correction.py models/generalist.pt models/generalist_local.pt

Rolls each residual actor out greedily on the held-out suite (``--maps`` generated maps of
``--seed``, as ``benchmarks/generalist_suite.py``), then over every visited state prints the mean
absolute correction ``scale * tanh(MLP)`` and the mean absolute difference between the clipped
action and the prior's action, per action component (steering, throttle), in action units
(the action space is [-1, 1]). Near zero means the policy is its prior. ``--suite NAME`` rolls out
on a named suite instead (``conf/suite/NAME.yaml``: ``imazu``, ``traffic``, ``currents``, ...).

    .venv/bin/python benchmarks/residual_correction.py models/generalist_water.pt --suite traffic
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from usv_torchrl.agents.residual import ResidualActor  # noqa: E402
from usv_torchrl.evaluate import load_actor  # noqa: E402
from usv_torchrl.evaluation.suite import (  # noqa: E402
    first_done_step,
    generated_suite,
    make_suite_env,
    named_suite_config,
    suite_maps,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", nargs="+", help="residual actors (exported files or runs)")
    parser.add_argument("--maps", type=int, default=200)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--suite", help="a named suite (conf/suite/NAME.yaml) instead of --maps / --seed")
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.set_grad_enabled(False)
    if args.suite:
        maps = suite_maps(named_suite_config(args.suite))
    else:
        maps = generated_suite(args.maps, args.seed, size=(20.0, 20.0), n_obstacles=(20, 40))
    print("| policy | states | mean abs correction (steer, throttle) | mean abs action - prior (steer, throttle) |")
    print("|---|---|---|---|")
    for ck in args.checkpoint:
        actor, state = load_actor(ck)
        if not isinstance(actor, ResidualActor):
            raise SystemExit(f"{ck}: not a residual actor (algo.residual.enabled was false)")
        env = make_suite_env(maps, dict(state["env_options"]), None, "cpu")
        td = env.rollout(env.config.max_steps, actor, break_when_any_done=False)
        # the states of each boat's first episode (later ones restart after an auto-reset)
        keep = torch.arange(td.batch_size[1]).unsqueeze(0) <= first_done_step(td).unsqueeze(1)
        obs = td["observation"][keep]
        correction = actor.scale * actor.correction(obs)
        prior = actor.prior.actions(obs)
        change = (prior + correction).clamp(-1.0, 1.0) - prior
        c, d = correction.abs().mean(0).tolist(), change.abs().mean(0).tolist()
        print(f"| {state['config']['algo']['name']} ({Path(ck).name}) | {obs.shape[0]} "
              f"| {c[0]:.4f}, {c[1]:.4f} | {d[0]:.4f}, {d[1]:.4f} |")


if __name__ == "__main__":
    main()
