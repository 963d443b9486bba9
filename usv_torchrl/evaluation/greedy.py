"""Greedy evaluation: from a trained actor to a planned path and its metrics.

Two boats roll out the deterministic policy (no exploration noise), one from the start to the
goal and one from the goal to the start; ``bidirectional_path`` joins them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from usv_torchrl.envs.geometry import ObstacleTensors
from usv_torchrl.envs.usv_env import USVEnv
from usv_torchrl.evaluation.paths import JoinedPath, bidirectional_path, json_float, path_metrics
from usv_torchrl.planning import shortest_path
from usv_torchrl.scenario import Scenario

#: Keys the metrics of every greedy evaluation have, so every ``eval.json`` of ``train`` and
#: ``evaluate`` has them too (scripts outside this repo rely on them; docs/metrics.md).
EVAL_KEYS = ("success", "path_length", "reference_length", "path_ratio", "min_clearance",
             "max_heading_change_deg", "mode")


@dataclass
class GreedyResult:
    metrics: dict[str, Any]
    path: JoinedPath
    forward: np.ndarray  # [T1, 2] positions, start first
    backward: np.ndarray  # [T2, 2] positions, goal first
    forward_heading_change: np.ndarray  # [T1 - 1] rad
    forward_outcome: str  # success | collision | timeout
    backward_outcome: str


def _trajectory(td, row: int, start: np.ndarray):
    nxt = td.get("next")
    done = nxt.get("done")[row, :, 0]
    idx = done.nonzero()
    last = int(idx[0]) if idx.numel() else done.shape[0] - 1
    pos = nxt.get("position")[row, : last + 1].cpu().numpy()
    dpsi = nxt.get("heading_change")[row, : last + 1, 0].cpu().numpy()
    if bool(nxt.get("success")[row, last, 0]):
        outcome = "success"
    elif bool(nxt.get("collision")[row, last, 0]):
        outcome = "collision"
    else:
        outcome = "timeout"
    return np.concatenate([start[None], pos], 0), dpsi, outcome


def clearance_function(scenario: Scenario):
    """``points [P, 2] -> clearance [P]`` to the nearest obstacle surface (exact, inflated)."""
    geometry = ObstacleTensors.from_scenarios([scenario])

    def clearance(points: np.ndarray) -> np.ndarray:
        if geometry.n_obstacles == 0:
            return np.full(len(points), np.inf)
        sd = geometry.signed_distance(torch.as_tensor(np.asarray(points), dtype=torch.float32))
        return sd.min(-1).values.double().numpy()

    return clearance


def best_plan(candidates: list[JoinedPath], reference_length: float, clearance, forward_points, forward_dpsi):
    """The shortest collision-free plan among ``candidates`` (the join of both boats, the forward
    boat alone, the backward boat alone reversed), with its metrics; a candidate counts only if
    its whole polyline keeps clear of every obstacle (the joining segment is not simulated).
    Nothing qualifies: the first candidate, marked ``failed``."""
    best = None
    for plan in candidates:
        metrics = path_metrics(plan, reference_length, clearance_fn=clearance, forward_points=forward_points,
                               forward_heading_changes=forward_dpsi)
        clear = metrics.get("min_clearance") is None or metrics["min_clearance"] > 0
        if plan.success and clear and (best is None or metrics["path_length"] < best[1]["path_length"]):
            best = (plan, metrics)
    if best is not None:
        return best
    plan = candidates[0]
    metrics = path_metrics(plan, reference_length, clearance_fn=clearance, forward_points=forward_points,
                           forward_heading_changes=forward_dpsi)
    if plan.success:  # a join that crosses an obstacle
        plan = JoinedPath(plan.points, "failed", plan.forward_index, plan.backward_index, plan.meet_distance)
        metrics["failure"] = "joined path crosses an obstacle"
    return plan, metrics


@torch.no_grad()
def greedy_evaluation(
    actor,
    scenario: Scenario,
    env_options: dict[str, Any],
    meet_radius: float = 1.0,
    max_steps: int | None = None,
    device: str | torch.device = "cpu",
) -> GreedyResult:
    """Roll out ``actor`` deterministically from both ends of ``scenario`` and report the best plan.

    The plan (``mode``) is the shortest collision-free one found: the two trajectories joined
    (``joined``, ``bidirectional_path``), the forward boat alone (``forward``) or the backward
    boat alone, reversed (``backward``). ``env_options`` are ``USVEnv`` options (the observation
    layout must match the actor's).
    Metrics (``docs/metrics.md``): ``success``, ``mode``, ``path_length``, ``reference_length``,
    ``path_ratio``, ``min_clearance``, heading-change jitter, and ``forward_*`` for the forward
    trajectory alone.
    """
    options = dict(env_options)
    options["direction"] = "both"  # row 0: start -> goal, row 1: goal -> start
    if max_steps is not None:
        options["max_steps"] = int(max_steps)
    env = USVEnv(scenario, batch_size=[2], device=device, **options)
    env.set_seed(0)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.rollout(env.config.max_steps, actor, break_when_any_done=False, break_when_all_done=True)
    start, goal = np.asarray(scenario.start, float), np.asarray(scenario.goal, float)
    fwd, fwd_dpsi, fwd_out = _trajectory(td, 0, start)
    bwd, _, bwd_out = _trajectory(td, 1, goal)
    # A trajectory that ended in a collision ends at the contact point: only its collision-free
    # prefix may take part in the join.
    fwd_join = fwd[:-1] if fwd_out == "collision" else fwd
    bwd_join = bwd[:-1] if bwd_out == "collision" else bwd
    path = bidirectional_path(
        fwd_join, bwd_join, goal, meet_radius,
        forward_reached=fwd_out == "success", backward_reached=bwd_out == "success",
    )
    reference_length, _ = shortest_path(scenario)
    clearance = clearance_function(scenario)
    forward_plan = np.concatenate([fwd, goal[None]], 0) if fwd_out == "success" else fwd
    candidates = [path]
    if fwd_out == "success" and path.mode != "forward":
        candidates.append(JoinedPath(forward_plan, "forward", len(fwd) - 1, None))
    if bwd_out == "success":  # the backward boat's route, reversed: near the start -> the goal
        candidates.append(JoinedPath(np.concatenate([start[None], bwd[::-1]], 0), "backward", 0, len(bwd) - 1,
                                     float(np.linalg.norm(start - bwd[-1]))))
    path, metrics = best_plan(candidates, reference_length, clearance, forward_plan, fwd_dpsi)
    metrics.update(
        success=bool(path.success),
        mode=path.mode,
        reference_length=float(reference_length),
        forward_outcome=fwd_out,
        backward_outcome=bwd_out,
        forward_success=fwd_out == "success",
        meet_radius=float(meet_radius),
        scenario=scenario.name,
    )
    if not path.success:
        # A failed plan has no meaningful length: report None rather than a short partial path.
        for k in ("path_length", "path_ratio"):
            metrics[k] = None
    if fwd_out != "success":  # nor has a forward boat that did not arrive
        for k in ("forward_path_length", "forward_path_ratio"):
            metrics[k] = None
    metrics = {k: (json_float(v) if isinstance(v, float) else v) for k, v in metrics.items()}
    return GreedyResult(metrics, path, fwd, bwd, fwd_dpsi, fwd_out, bwd_out)
