"""A residual actor that lets its critic decide when to override the prior (issue 13), on the named suites.

    PYTHONPATH=. .venv/bin/python benchmarks/critic_gate.py RUN_DIR [--margins trained 0 0.5 prior] [--suite traffic]

``RUN_DIR`` is a training run of a residual actor (its ``checkpoints/last.pt`` holds the online
critic, which exported actor files drop); the actor is the one its evaluations sailed
(``load_actor``: the target actor by default). At every step the gated policy computes the
prior's action ``a0`` (e.g. the VO planner) and the residual actor's ``a1 = clip(a0 + scale
tanh(f(s)))``, asks the critic for ``Q(s, a0)`` and ``Q(s, a1)``, and sails ``a1`` only where
``Q(s, a1) - Q(s, a0) > margin``, else ``a0``: the learner decides *when* to override (RESULTS.md,
"Why the learned part does not drive": where the correction is free, it drives worse). The margin
``trained`` (minus infinity) is the residual actor as trained, ``prior`` (infinity) its prior alone;
``fallback`` gates by the prior instead of the critic: the correction only at the steps where the
velocity-obstacle prior found no admissible candidate (it is in its fallback tiers). ``--critics
RUN ...`` adds the critics of other runs (other seeds): the gain is then the smallest of all the
critics' (pessimism over an ensemble, against one critic's confident errors).
Prints, per suite and margin, success, collisions (and those with a vessel), near misses,
compliance, median path ratio and the share of steps overridden; then, with ``prior`` among the
margins, the critic's values along the prior's own steps (their scale, for the margins), and with
``trained`` too, how many maps each of the two solves that the other does not.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.data import Bounded

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from usv_torchrl.agents.networks import build_ddpg_agent  # noqa: E402
from usv_torchrl.agents.residual import PRIOR_KEY  # noqa: E402
from usv_torchrl.algorithms.ddpg import DDPGAlgoConfig, configured_residual_actor  # noqa: E402
from usv_torchrl.algorithms.loss import build_loss_module  # noqa: E402
from usv_torchrl.evaluate import load_actor, with_guidance_margin  # noqa: E402
from usv_torchrl.evaluation.suite import make_suite_env, named_suite_config, suite_evaluation, suite_maps  # noqa: E402

SUITES = ("imazu", "traffic", "currents")


class CriticGatedActor(TensorDictModuleBase):
    """``"observation" -> "action"``: the residual actor's action where its critic values it above the
    prior's by more than ``margin``, else the prior's. Counts the steps it overrode (``overridden``)."""

    in_keys = ["observation"]
    out_keys = ["action"]

    def __init__(self, actor, critic, margin: float, others: Sequence = ()) -> None:
        super().__init__()
        self.actor, self.critic, self.margin = actor, critic, float(margin)
        self.others = list(others)  # critics of other runs: the gain is the smallest of all (pessimism)
        self.steps = self.overridden = 0
        self.values: list[torch.Tensor] = []  # Q(s, a0) and the gain Q(s, a1) - Q(s, a0) of each step, [B, 2]

    def _q(self, obs: torch.Tensor, action: torch.Tensor, critic=None) -> torch.Tensor:
        td = TensorDict({"observation": obs, "action": action}, batch_size=obs.shape[:-1])
        return (self.critic if critic is None else critic)(td).get("state_action_value").squeeze(-1)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        obs = td.get("observation")
        fallback = math.isnan(self.margin)
        if fallback:  # the planner's choice once: its action, and whether any candidate was admissible
            heading, speed, admissible = self.actor.prior.choose(obs)
            raw_prior = self.actor.prior.command(obs, heading, speed)
        else:
            raw_prior = self.actor.prior_actions(obs)
        prior = raw_prior.clamp(-1.0, 1.0)
        # the residual actor reads the prior's action where the batch holds it (cache_prior's key):
        # the planner runs once per step, not twice
        full = self.actor(TensorDict({"observation": obs, PRIOR_KEY: raw_prior}, batch_size=obs.shape[:-1]))
        full = full.get("action").clamp(-1.0, 1.0)
        q_prior = self._q(obs, prior)
        gain = self._q(obs, full) - q_prior
        for other in self.others:
            gain = torch.minimum(gain, self._q(obs, full, other) - self._q(obs, prior, other))
        self.values.append(torch.stack((q_prior, gain), -1).reshape(-1, 2))
        if fallback:  # FALLBACK: where the VO prior found no admissible candidate
            use = ~admissible
        elif math.isinf(self.margin):
            use = torch.full(obs.shape[:-1], self.margin < 0, dtype=torch.bool)
        else:
            use = gain > self.margin
        self.steps += use.numel()
        self.overridden += int(use.sum())
        td.set("action", torch.where(use.unsqueeze(-1), full, prior))
        return td


def load_run(run_dir: str):
    """``(actor, critic, env_options)`` of a residual run's last checkpoint: the actor its evaluations
    sailed (``load_actor``: the target actor by default) and the online critic."""
    actor, state = load_actor(run_dir)
    config = DDPGAlgoConfig.from_dict(state["config"]["algo"])
    if not config.residual.enabled:
        raise SystemExit(f"{run_dir}: not a residual actor's run")
    dim = int(state["observation_dim"])
    _, critic = build_ddpg_agent(dim, Bounded(-1.0, 1.0, shape=(2,)), actor_hidden=tuple(config.actor_hidden),
                                 critic_hidden=tuple(config.critic_hidden), activation=config.activation,
                                 critic_layer_norm=bool(config.critic_layer_norm))
    online = configured_residual_actor(config, dim, state["env_options"], "cpu")
    loss = build_loss_module(online, critic, gamma=float(config.gamma))
    loss.load_state_dict(state["algorithm"]["loss"])  # holds the online actor and critic by reference
    return actor.eval(), critic.eval(), dict(state["env_options"])


#: the margin that gates by the prior itself: the correction only where the velocity-obstacle prior
#: found no admissible candidate (its fallback tiers), not by the critic
FALLBACK = math.nan


def _margin(text: str) -> float:
    return {"trained": -math.inf, "prior": math.inf, "fallback": FALLBACK}.get(text) or float(text)


def _label(margin: float) -> str:
    if math.isnan(margin):
        return "fallback"
    return "trained" if margin == -math.inf else "prior" if margin == math.inf else f"{margin:g}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir")
    parser.add_argument("--suite", action="append", choices=SUITES, help="a suite (repeatable; default all)")
    parser.add_argument("--margins", type=_margin, nargs="+", default=[-math.inf, 0.0, 0.5, 1.0, math.inf],
                        help="Q margins: numbers, 'trained' (-inf: always the residual actor), 'prior' (inf), "
                             "'fallback' (where the VO prior has no admissible candidate)")
    parser.add_argument("--critics", nargs="+", default=[], metavar="RUN_DIR",
                        help="other runs whose critics vote too: the smallest gain of all decides")
    parser.add_argument("--maps", type=int, default=None, help="first N maps of a generated suite")
    parser.add_argument("--seed", type=int, default=None, help="a generated suite's maps from this seed")
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.set_grad_enabled(False)
    actor, critic, options = load_run(args.run_dir)
    others = [load_run(run)[1] for run in args.critics]
    print("| suite | margin | maps | success | collision | of which with a vessel | near miss | COLREG compliant "
          "| median path ratio | steps overridden |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    pct = lambda x: "-" if x is None else f"{100 * x:.1f}%"  # noqa: E731
    complements, scales = [], []
    for name in args.suite or SUITES:
        config = named_suite_config(name, args.maps or None, args.seed)
        maps = suite_maps(config)
        suite_options = with_guidance_margin(options, config.get("guidance_margin"))  # as evaluate_suite sails it
        solved = {}  # margin -> per-map success
        env = make_suite_env(maps, suite_options, config.get("max_steps"))  # routes planned once per suite
        for margin in args.margins:
            gate = CriticGatedActor(actor, critic, margin, others)
            result = suite_evaluation(gate, maps, suite_options, env=env, policy_name=f"gate {margin}")
            agg, solved[margin] = result.aggregate, [bool(m["success"]) for m in result.per_map]
            ratio = agg["median_path_ratio"]
            print(f"| {name} | {_label(margin)} | {agg['maps']} | {pct(agg['success_rate'])} "
                  f"| {pct(agg['collision_rate'])} | {pct(agg.get('vessel_collision_rate'))} "
                  f"| {pct(agg.get('near_miss_rate'))} "
                  f"| {pct(agg.get('colregs_compliance_rate'))} "
                  f"| {'-' if ratio is None else f'{ratio:.3f}'} | {gate.overridden / max(gate.steps, 1):.1%} |",
                  flush=True)
            if margin == math.inf:  # the critic's values along the prior's own trajectories
                values = torch.cat(gate.values)
                q = values[:, 0].quantile(torch.tensor([0.05, 0.5, 0.95])).tolist()
                g = values[:, 1].quantile(torch.tensor([0.5, 0.9, 0.99])).tolist()
                scales.append(f"{name}: along the prior's steps Q(s, a0) {q[0]:.1f} / {q[1]:.1f} / {q[2]:.1f} "
                              f"(5th / 50th / 95th percentile), the gain Q(s, a1) - Q(s, a0) {g[0]:.2f} / "
                              f"{g[1]:.2f} / {g[2]:.2f} (50th / 90th / 99th)")
        if -math.inf in solved and math.inf in solved:
            complements.append((name, solved[-math.inf], solved[math.inf]))
    for line in scales:
        print(line)
    for name, trained, prior in complements:  # which maps each of the two solves
        pairs = list(zip(trained, prior))
        print(f"{name}: maps solved by both {sum(t and p for t, p in pairs)}, by the trained actor only "
              f"{sum(t and not p for t, p in pairs)}, by the prior only {sum(p and not t for t, p in pairs)}, "
              f"by neither {sum(not (t or p) for t, p in pairs)} (of {len(pairs)})")


if __name__ == "__main__":
    main()
