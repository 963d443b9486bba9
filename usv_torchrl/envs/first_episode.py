"""Every map sailed once: one boat per map, from its start toward its goal, the first episode read.

What a held-out suite (``usv_torchrl.evaluation.suite``) and a search for the maps a planner fails
(``usv_torchrl.training.map_pool``, ``generator.failure_maps``) both do before they differ: build
one batched env with boat ``i`` on map ``i`` from a fixed initial state (facing the goal, no map
resampling), roll a policy out deterministically until every boat has finished its first episode,
and read each boat's outcome at its first ``done`` (later steps belong to episodes after an
auto-reset). The suite scores that against the shortest path; the failure search keeps the outcome.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from usv_torchrl.envs.usv_env import USVEnv
from usv_torchrl.scenario import Scenario

__all__ = ["suite_env_options", "make_suite_env", "first_done_step", "first_episode", "suite_rollout"]


def suite_env_options(env_options: dict[str, Any], max_steps: int | None = None) -> dict[str, Any]:
    """``env_options`` with the suite's fixed settings: one boat per map, start -> goal, facing it."""
    options = dict(env_options)
    # Zero-shot planning from a fixed, reproducible initial state: no random heading, no map
    # resampling, every boat on its own map.
    options.update(direction="forward", map_sampling="fixed", initial_heading="goal",
                   initial_heading_noise_deg=0.0)
    if max_steps is not None:
        options["max_steps"] = int(max_steps)
    return options


def make_suite_env(
    scenarios: Sequence[Scenario], env_options: dict[str, Any], max_steps: int | None = None,
    device: str | torch.device = "cpu",
) -> USVEnv:
    """The batched env of a suite: boat ``i`` on ``scenarios[i]`` (see :func:`suite_env_options`)."""
    scenarios = list(scenarios)
    if not scenarios:
        raise ValueError("an evaluation suite needs at least one scenario")
    options = suite_env_options(env_options, max_steps)
    return USVEnv(scenarios, batch_size=[len(scenarios)], device=device, **options)


def first_done_step(td) -> torch.Tensor:
    """``[N]``: the step at which each boat's first episode of rollout ``td`` (``[N, T]``) ended
    (the last step if it never did); later steps belong to episodes after an auto-reset."""
    done = td.get(("next", "done"))[..., 0].cpu()  # [N, T]
    n, t = done.shape
    return torch.where(done.any(1), done.int().argmax(1), torch.full((n,), t - 1))


def first_episode(td) -> dict[str, np.ndarray]:
    """Per boat of rollout ``td`` (``[N, T]``): ``last`` (its first done step), the outcome flags
    ``success`` and ``collision``, its heading-change jitter and ``positions`` (vectorised)."""
    nxt = td.get("next")
    first = first_done_step(td)
    n, t = first.shape[0], nxt.batch_size[1]
    rows = torch.arange(n)
    success = nxt.get("success")[..., 0].cpu()[rows, first]
    collision = nxt.get("collision")[..., 0].cpu()[rows, first] & ~success
    dpsi = nxt.get("heading_change")[..., 0].cpu().double().abs()  # [N, T] rad
    within = torch.arange(t).unsqueeze(0) <= first.unsqueeze(1)
    steps = first + 1
    mean_dpsi = torch.where(within, dpsi, 0.0).sum(1) / steps
    max_dpsi = torch.where(within, dpsi, 0.0).amax(1)
    return {
        "last": first.numpy(),
        "success": success.numpy(),
        "collision": collision.numpy(),
        "mean_dpsi_deg": np.degrees(mean_dpsi.numpy()),
        "max_dpsi_deg": np.degrees(max_dpsi.numpy()),
        "positions": nxt.get("position").cpu().double().numpy(),  # [N, T, 2]
    }


@torch.no_grad()
def suite_rollout(policy, env: USVEnv) -> tuple[Any, dict[str, np.ndarray]]:
    """``(rollout, first_episode)``: ``policy`` sailed deterministically on every boat of ``env``
    (from :func:`make_suite_env`) until each has finished its first episode. ``first_episode`` has,
    per boat, ``last`` (the step its first episode ended), ``success`` and ``collision`` (bool
    arrays), the heading-change statistics and the ``positions [N, T, 2]``; nothing is scored
    against a reference, so this is what a caller that only needs the outcomes runs."""
    env.set_seed(0)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.rollout(env.config.max_steps, policy, break_when_any_done=False, break_when_all_done=True)
    return td, first_episode(td)
