"""The figures of a run (``train``) and of an evaluation (``evaluate``), from their results.

One recipe per figure set, so a training run and a later evaluation of its checkpoint draw the
same pictures: Fig. 9 (paths on the map), 10 (steering, distance), 11 (X, Y per step), 12 (returns).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from usv_torchrl.plotting.contact_sheet import plot_contact_sheet
from usv_torchrl.plotting.figures import (
    plot_path_on_map,
    plot_return_curve,
    plot_steering_and_distance,
    plot_xy_per_step,
)


def path_figure(scenario, result, out_path: str | Path) -> Path:
    """Fig. 9: both greedy boats and the planned path (drawn last, on top) on the map."""
    paths = {"forward boat": result.forward, "backward boat": result.backward}
    paths[f"planned ({result.metrics['mode']})"] = result.path.points
    return plot_path_on_map(scenario, paths, out_path, title=scenario.name)


def returns_figure(fig_dir: Path, episode_rows: Sequence[dict], window: int) -> dict[str, str]:
    """Fig. 12: the return curve of the train-phase episodes (nothing when there are none)."""
    train_rows = [r for r in episode_rows if r["phase"] == "train"]
    if not train_rows:
        return {}
    episodes = np.array([int(r["episode"]) for r in train_rows])
    returns = np.array([float(r["return"]) for r in train_rows])
    return {"returns": str(plot_return_curve(episodes, returns, fig_dir / "returns.png", window=window))}


def fixed_map_figures(run_dir: Path, scenario, result, episode_rows: Sequence[dict]) -> dict[str, str]:
    """A fixed-map run's figures: Fig. 9-12 of the paper for its final evaluation."""
    fig_dir = Path(run_dir) / "figures"
    out = {
        "path": str(path_figure(scenario, result, fig_dir / "path.png")),
        "steering": str(plot_steering_and_distance(result.path.points, fig_dir / "steering_distance.png")),
        "xy": str(plot_xy_per_step(result.path.points, fig_dir / "xy_per_step.png")),
    }
    out.update(returns_figure(fig_dir, episode_rows, window=50))
    return out


def suite_figures(run_dir: Path, maps, suite, episode_rows: Sequence[dict]) -> dict[str, str]:
    """A generated-map run's figures: the contact sheet of the held-out maps and the return curve."""
    fig_dir = Path(run_dir) / "figures"
    sheet = plot_contact_sheet(maps, suite.trajectories, suite.outcomes, fig_dir / "contact_sheet.png",
                               title="held-out maps")
    out = {"contact_sheet": str(sheet)}
    out.update(returns_figure(fig_dir, episode_rows, window=200))  # thousands of short episodes
    return out
