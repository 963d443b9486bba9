"""The evaluation a training run makes every ``eval.interval_episodes`` and once at its end.

A fixed-map run rolls the greedy actor out from both ends of its map (``greedy_evaluation``:
the planned path and its metrics); a generated-map run rolls it out on the held-out maps
(``suite_evaluation``, forward only) and counts as solved when the suite's success rate reaches
``eval.suite_success_target``. Either way the result has ``metrics`` (an ``evals.csv`` row's
metric columns) and draws its figures.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from omegaconf import DictConfig

from usv_torchrl.evaluation.greedy import GreedyResult, greedy_evaluation
from usv_torchrl.evaluation.suite import SuiteResult, suite_evaluation
from usv_torchrl.scenario import Scenario


@dataclass
class SuiteEvaluation:
    """A generated-map run's evaluation: the policy on the held-out maps (forward only)."""

    maps: Sequence[Scenario]
    suite: SuiteResult
    success_target: float

    @property
    def metrics(self) -> dict[str, Any]:
        agg = self.suite.aggregate
        # "success" (what the convergence report reads) is the suite reaching the target rate.
        return dict(agg, success=bool(agg["success_rate"] >= self.success_target), mode="suite",
                    path_ratio=agg.get("median_path_ratio"))


class PeriodicEvaluation:
    """``evaluation(actor)`` -> a ``GreedyResult`` (one fixed map) or a ``SuiteEvaluation``."""

    def __init__(self, cfg: DictConfig, scenario: Scenario, held_out: Sequence[Scenario] | None,
                 env_options: dict[str, Any]) -> None:
        self.scenario, self.held_out, self.env_options = scenario, held_out, env_options
        self.meet_radius = cfg.eval.meet_radius
        self.max_steps = cfg.eval.max_steps
        self.success_target = float(cfg.eval.suite_success_target)
        self.device = cfg.device

    def __call__(self, actor) -> GreedyResult | SuiteEvaluation:
        if self.held_out is None:
            return greedy_evaluation(actor, self.scenario, self.env_options, self.meet_radius, self.max_steps,
                                     self.device)
        suite = suite_evaluation(actor, self.held_out, self.env_options, self.max_steps, self.device)
        return SuiteEvaluation(self.held_out, suite, self.success_target)

    def figures(self, run_dir: Path, result, episode_rows: Sequence[dict]) -> dict[str, str]:
        """The run's figures for its final evaluation (``run_dir/figures``)."""
        from usv_torchrl.plotting.run_figures import fixed_map_figures, suite_figures  # lazy: matplotlib

        if self.held_out is None:
            return fixed_map_figures(run_dir, self.scenario, result, episode_rows)
        return suite_figures(run_dir, result.maps, result.suite, episode_rows)
