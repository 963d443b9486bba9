"""Where the look-ahead planner departs from its base on a named suite, and how near learned actors come there.

    PYTHONPATH=. .venv/bin/python benchmarks/rollout_departures.py [--suite traffic] [CHECKPOINT ...]

``vo_rollout`` (``usv_torchrl/controllers/rollout.py``) sails the suite as ``evaluate`` does; every
state of each boat's first episode is recorded with its action and whether the planner searched
there. Printed: the states, those where it searched, those where its action departs from its base
``vo_current``'s (the search steps and the committed sequences that follow them) and the mean
squared action gap there; then, per checkpoint, the actor's mean squared gap to the planner's action
and to the base's, on the departing states and on the others. A policy distilled from the planner
(``algo.imitation.demonstrator=vo_rollout``) has learned its corrections where its gap to the planner
on the departing states is small against the base's.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModuleBase

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from usv_torchrl.controllers.traffic import traffic_env_options, traffic_policy  # noqa: E402
from usv_torchrl.controllers.velocity_obstacle import VelocityObstaclePolicy  # noqa: E402
from usv_torchrl.envs.first_episode import make_suite_env, suite_rollout  # noqa: E402
from usv_torchrl.evaluate import default_env_options, load_actor, with_guidance_margin  # noqa: E402
from usv_torchrl.evaluation.suite import named_suite_config, suite_maps  # noqa: E402


class Recorded(TensorDictModuleBase):
    """The planner, with whether it searched at each step written beside its action."""

    in_keys = ["observation"]
    out_keys = ["action", "searched"]

    def __init__(self, planner) -> None:
        super().__init__()
        self.planner = planner

    def forward(self, td):
        self.planner(td)
        td.set("searched", self.planner.searched.clone())
        return td


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="*", help="learned actors to compare")
    parser.add_argument("--suite", default="traffic", choices=("traffic", "currents", "imazu"))
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.set_grad_enabled(False)

    config = named_suite_config(args.suite)
    options = with_guidance_margin(traffic_env_options("vo_rollout", default_env_options()),
                                   config.get("guidance_margin"))
    env = make_suite_env(suite_maps(config), options, config.get("max_steps"))
    td, episode = suite_rollout(Recorded(traffic_policy("vo_rollout", env)), env)
    first = torch.as_tensor(episode["last"])
    within = torch.arange(td.batch_size[1])[None] <= first[:, None]  # each boat's first episode
    obs, action, searched = td["observation"][within], td["action"][within], td["searched"][within]
    base = VelocityObstaclePolicy.from_env(env, current_aware=True).actions(obs)

    def gap(a, b):
        return ((a - b) ** 2).sum(-1)

    departs = gap(action, base) > 1e-6
    print(f"{args.suite}: {obs.shape[0]} states; vo_rollout searched in {int(searched.sum())}, departs from "
          f"vo_current in {int(departs.sum())} ({100 * departs.float().mean():.1f}%), mean squared gap there "
          f"{gap(action, base)[departs].mean():.3f}")
    print("| actor | to vo_rollout, departing | to vo_rollout, elsewhere | to vo_current, departing "
          "| to vo_current, elsewhere |")
    print("|---|---:|---:|---:|---:|")
    for checkpoint in args.checkpoints:
        actor, _ = load_actor(checkpoint)
        a = actor(TensorDict({"observation": obs}, [obs.shape[0]])).get("action")
        to_plan, to_base = gap(a, action), gap(a, base)
        print(f"| {checkpoint} | {to_plan[departs].mean():.3f} | {to_plan[~departs].mean():.4f} "
              f"| {to_base[departs].mean():.3f} | {to_base[~departs].mean():.4f} |", flush=True)


if __name__ == "__main__":
    main()
