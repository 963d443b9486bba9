"""Contact sheet of an evaluation suite: every map small, in a grid, with the policy's trajectory.

Drawn on a bare :class:`matplotlib.figure.Figure` through the Agg canvas (no pyplot state), like
the other figures. Sized for a few hundred maps: one small panel per map, no axis ticks.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from usv_torchrl.planning.shortest_path import shortest_path
from usv_torchrl.scenario.free_water import NoPathError
from usv_torchrl.scenario.render import TRACK_SECONDS, draw_scenario

__all__ = ["OUTCOME_COLORS", "plot_contact_sheet"]

#: trajectory colour per outcome
OUTCOME_COLORS = {"success": "#1e8449", "collision": "#c0392b", "timeout": "#e67e22"}
REFERENCE_STYLE = {"color": "0.45", "ls": "--", "lw": 0.6}

_PANEL_IN = 1.5  # panel width and height, inches
_MAX_AUTO_COLUMNS = 20


def _default_columns(n: int) -> int:
    # about twice as many columns as rows: fits a landscape page (200 maps -> 20 x 10)
    return max(1, min(n, _MAX_AUTO_COLUMNS, math.ceil(math.sqrt(2 * n))))


def _shrink_markers(ax, scale: float) -> None:
    """draw_scenario sizes start/goal markers for a full-size figure: scale them to the panel."""
    for line in ax.lines:
        if line.get_label() in ("start", "goal"):
            line.set_markersize(line.get_markersize() * scale)


def plot_contact_sheet(
    scenarios: Sequence,
    trajectories: Sequence[np.ndarray],
    outcomes: Sequence[str],
    out_path: str | Path,
    columns: int | None = None,
    title: str | None = None,
    labels: Sequence[str] | None = None,
    dpi: int = 100,
    vessel_seconds: Sequence[float] | None = None,
) -> Path:
    """Write a PNG grid of ``scenarios``, each with its trajectory coloured by outcome.

    ``trajectories[i]`` is ``[P, 2]`` (start first) and ``outcomes[i]`` one of ``success``
    (green), ``collision`` (red), ``timeout`` (orange); the reference shortest path is drawn thin
    dashed grey. Each panel is titled ``labels[i]`` (default: the scenario name); the suptitle
    carries ``title`` and the success rate. The vessels of map ``i`` are drawn with their tracks
    over ``vessel_seconds[i]`` (the episode's duration; default ``render.TRACK_SECONDS``). Returns
    the PNG path.
    """
    scenarios = list(scenarios)
    n = len(scenarios)
    if n == 0:
        raise ValueError("a contact sheet needs at least one scenario")
    if len(trajectories) != n or len(outcomes) != n:
        raise ValueError(f"{n} scenarios but {len(trajectories)} trajectories and {len(outcomes)} outcomes")
    if labels is None:
        labels = [s.name or f"map_{i}" for i, s in enumerate(scenarios)]
    elif len(labels) != n:
        raise ValueError(f"{n} scenarios but {len(labels)} labels")
    if vessel_seconds is None:
        vessel_seconds = [TRACK_SECONDS] * n
    elif len(vessel_seconds) != n:
        raise ValueError(f"{n} scenarios but {len(vessel_seconds)} vessel_seconds")
    bad = sorted({o for o in outcomes if o not in OUTCOME_COLORS})
    if bad:
        raise ValueError(f"unknown outcomes {bad} (expected {sorted(OUTCOME_COLORS)})")
    cols = int(columns) if columns else _default_columns(n)
    if cols < 1:
        raise ValueError(f"columns must be >= 1, got {columns}")
    cols = min(cols, n)
    rows = math.ceil(n / cols)

    head = 0.9  # inches above the grid for the suptitle and the legend
    fig = Figure(figsize=(cols * _PANEL_IN, rows * (_PANEL_IN + 0.15) + head))
    FigureCanvasAgg(fig)
    # Fixed margins, not tight/constrained layout: both cost seconds on hundreds of axes.
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=1 - head / fig.get_figheight(),
                        wspace=0.06, hspace=0.22)
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False).ravel())
    marker_scale = 0.35
    for ax, s, traj, outcome, label, seconds in zip(axes, scenarios, trajectories, outcomes, labels,
                                                     vessel_seconds):
        draw_scenario(ax, s, show_reference=False, vessel_seconds=float(seconds))
        _shrink_markers(ax, marker_scale)
        try:
            # cached: the suite has just computed it, in still water (the reference ignores traffic)
            _, ref = shortest_path(dataclasses.replace(s, vessels=(), current=None))
        except NoPathError:
            ref = None
        if ref is not None:
            ax.plot(ref[:, 0], ref[:, 1], zorder=3, **REFERENCE_STYLE)
        pts = np.asarray(traj, dtype=float).reshape(-1, 2)
        ax.plot(pts[:, 0], pts[:, 1], color=OUTCOME_COLORS[outcome], lw=0.9, zorder=4)
        if outcome == "collision":
            ax.plot(*pts[-1], marker="x", ms=3, mew=0.8, color=OUTCOME_COLORS["collision"], zorder=6)
        ax.set_title(str(label), fontsize=5, pad=1.5)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_xlabel("")
        ax.set_ylabel("")
        for spine in ax.spines.values():
            spine.set_linewidth(0.3)
    for ax in axes[n:]:
        ax.set_axis_off()

    wins = sum(o == "success" for o in outcomes)
    counts = ", ".join(f"{o} {sum(x == o for x in outcomes)}" for o in OUTCOME_COLORS)
    head_text = f"{title}: " if title else ""
    fig.suptitle(f"{head_text}success {wins}/{n} ({wins / n:.0%}); {counts}",
                 fontsize=11, y=1 - 0.15 / fig.get_figheight())
    handles = [Line2D([], [], color=c, lw=1.5, label=o) for o, c in OUTCOME_COLORS.items()]
    handles.append(Line2D([], [], label="shortest path", **{**REFERENCE_STYLE, "lw": 1.0}))
    fig.legend(handles=handles, loc="upper center", ncol=len(handles), fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, 1 - 0.45 / fig.get_figheight()))
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi, format="png")
    return out
