"""Figures of the paper: planned paths on the map, return curves, per-step path series.

Every function draws on its own :class:`matplotlib.figure.Figure` (no pyplot, so no global
backend or figure state: safe in worker processes and headless machines; PNG output goes
through the Agg canvas), writes a PNG to ``out_path`` (parent folders created) and returns the
path as a :class:`pathlib.Path`.

The map itself is drawn by ``usv_torchrl.scenario.render.draw_scenario(ax, scenario,
show_reference=True)``; every map function also takes a ``draw_map`` callable with the same
signature to use instead.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from usv_torchrl.evaluation.convergence import moving_average
from usv_torchrl.evaluation.paths import heading_series
from usv_torchrl.scenario.render import draw_scenario

__all__ = [
    "plot_path_on_map",
    "plot_return_curve",
    "plot_return_curves",
    "plot_steering_and_distance",
    "plot_xy_per_step",
]

_DPI = 150


def _save(fig: Figure, out_path) -> Path:
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=_DPI, format="png", bbox_inches="tight")
    return out


def _points(p) -> np.ndarray:
    if hasattr(p, "points"):  # JoinedPath
        p = p.points
    arr = np.asarray(p, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"a path must have shape [P, 2], got {arr.shape}")
    return arr


def _labelled(paths, default_label: str = "path") -> dict[str, np.ndarray]:
    """One path (array / JoinedPath) or a mapping label -> path, as label -> [P, 2]."""
    if isinstance(paths, Mapping):
        return {str(k): _points(v) for k, v in paths.items() if v is not None}
    return {default_label: _points(paths)}


def _fallback_draw_map(ax, scenario, show_reference: bool = True) -> None:
    """Minimal map (water bounds, obstacles, start, goal) of any scenario-like object: a ``draw_map``
    that needs neither a ``Scenario`` nor the planner."""
    from matplotlib.patches import Circle as CirclePatch
    from matplotlib.patches import Polygon as PolygonPatch
    from matplotlib.patches import Rectangle

    size = getattr(scenario, "size", None)
    if size is not None:
        w, h = (size, size) if np.isscalar(size) else tuple(size)[:2]
        ax.add_patch(Rectangle((0, 0), w, h, fill=False, ec="0.3"))
        ax.set_xlim(0, w)
        ax.set_ylim(0, h)
    for ob in getattr(scenario, "obstacles", ()) or ():
        style = dict(fc="0.6", ec="0.2")
        if hasattr(ob, "radius"):
            ax.add_patch(CirclePatch(tuple(ob.center), ob.radius, **style))
        elif hasattr(ob, "vertices"):
            ax.add_patch(PolygonPatch(np.asarray(ob.vertices), closed=True, **style))
        elif hasattr(ob, "min") and hasattr(ob, "max"):
            (x0, y0), (x1, y1) = ob.min, ob.max
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, **style))
    if getattr(scenario, "start", None) is not None:
        ax.plot(*scenario.start, "o", color="tab:green", ms=7, label="start")
    if getattr(scenario, "goal", None) is not None:
        ax.plot(*scenario.goal, "*", color="tab:red", ms=11, label="goal")


def plot_path_on_map(
    scenario,
    paths,
    out_path,
    title: str | None = None,
    draw_map: Callable | None = None,
    show_reference: bool = True,
) -> Path:
    """Fig. 9: planned path(s) drawn over the map.

    Args:
        scenario: the map (a ``Scenario``), handed to ``draw_map``.
        paths: ``{label: points [P, 2] | JoinedPath}`` (one colour and legend entry each; a
            ``None`` value is skipped), or a single path.
        out_path: PNG file to write.
        title: axes title.
        draw_map: ``draw_map(ax, scenario, show_reference=...)`` draws the map; default
            ``usv_torchrl.scenario.render.draw_scenario`` (a minimal built-in drawer when that
            module cannot be imported).
        show_reference: passed to ``draw_map`` (draw the shortest reference path).
    """
    fig = Figure(figsize=(6.4, 6.4))
    ax = fig.add_subplot()
    (draw_map or draw_scenario)(ax, scenario, show_reference=show_reference)
    labelled = _labelled(paths)
    for i, (label, pts) in enumerate(labelled.items()):
        last = i == len(labelled) - 1  # the last path (e.g. the plan) is drawn on top, thicker
        (line,) = ax.plot(pts[:, 0], pts[:, 1], "-", lw=2.4 if last else 1.6, alpha=1.0 if last else 0.8,
                          label=label, zorder=6 if last else 5)
        ax.plot(pts[-1, 0], pts[-1, 1], ".", color=line.get_color(), ms=8, zorder=6)
    ax.set_aspect("equal", adjustable="box")
    if getattr(scenario, "map_source", None) is None:  # a chart map keeps draw_scenario's lon/lat axes
        ax.set_xlabel("X (m)")
        ax.set_ylabel("Y (m)")
    if title:
        ax.set_title(title)
    handles, _ = ax.get_legend_handles_labels()
    if handles:
        ax.legend(loc="best", fontsize="small")
    return _save(fig, out_path)


def plot_return_curve(
    episodes,
    returns,
    out_path,
    window: int = 50,
    bands=None,
    title: str | None = None,
    vlines: Mapping[str, float] | None = None,
) -> Path:
    """Fig. 12: episode returns (thin) and their trailing ``window``-episode moving average.

    Args:
        episodes: ``[n]`` x values (episode numbers); ``None`` for ``0 .. n-1``.
        returns: ``[n]`` episode returns.
        window: moving-average window (:func:`usv_torchrl.evaluation.moving_average`).
        bands: optional ``(lower [n], upper [n])`` shaded around the curve (e.g. +- std).
        vlines: optional ``{label: episode}`` vertical markers (e.g. the convergence and
            solved episodes); ``None`` values are skipped.
    """
    r = np.asarray(returns, dtype=np.float64).reshape(-1)
    x = np.arange(r.size) if episodes is None else np.asarray(episodes).reshape(-1)
    if x.shape != r.shape:
        raise ValueError(f"episodes {x.shape} and returns {r.shape} differ in shape")
    fig = Figure(figsize=(7.0, 4.0))
    ax = fig.add_subplot()
    if bands is not None:
        lo, hi = (np.asarray(b, dtype=np.float64).reshape(-1) for b in bands)
        ax.fill_between(x, lo, hi, color="tab:blue", alpha=0.15, lw=0, label="band")
    ax.plot(x, r, color="tab:blue", alpha=0.35, lw=0.8, label="return")
    if r.size:
        ax.plot(x, moving_average(r, window), color="tab:blue", lw=2.0,
                label=f"moving average ({window})")
    for i, (label, v) in enumerate((vlines or {}).items()):
        if v is not None:
            ax.axvline(v, color=f"C{i + 1}", ls="--", lw=1.2, label=f"{label} ({v:g})")
    ax.set_xlabel("episode")
    ax.set_ylabel("return")
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title)
    ax.legend(loc="best", fontsize="small")
    return _save(fig, out_path)


def plot_return_curves(
    curves: Mapping[str, Sequence[np.ndarray]],
    out_path,
    window: int = 50,
    title: str | None = None,
) -> Path:
    """Figs. 14/16/22: moving-average return curves of several runs, mean +- std over seeds.

    ``curves`` maps a label (an algorithm, a setting) to a list of per-seed return arrays. Each
    seed's returns are smoothed with the trailing ``window`` moving average, the seeds are cut
    to the shortest one, and the mean is drawn with a +- one standard deviation band (no band
    for a single seed). x is the episode index from 0.
    """
    fig = Figure(figsize=(7.0, 4.0))
    ax = fig.add_subplot()
    for i, (label, runs) in enumerate(curves.items()):
        runs = [np.asarray(r, dtype=np.float64).reshape(-1) for r in runs]
        runs = [r for r in runs if r.size]
        if not runs:
            continue
        n = min(r.size for r in runs)
        ma = np.stack([moving_average(r[:n], window) for r in runs])
        mean, std = ma.mean(axis=0), ma.std(axis=0)
        x = np.arange(n)
        color = f"C{i}"
        ax.plot(x, mean, color=color, lw=1.8, label=f"{label} (n={len(runs)})")
        if len(runs) > 1:
            ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.2, lw=0)
    ax.set_xlabel("episode")
    ax.set_ylabel(f"return (moving average, {window})")
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title)
    handles, _ = ax.get_legend_handles_labels()
    if handles:
        ax.legend(loc="best", fontsize="small")
    return _save(fig, out_path)


def plot_steering_and_distance(
    points, out_path, title: str | None = None, initial_heading: float | None = None
) -> Path:
    """Fig. 10: steering angle (deg) and forward distance (m) per step of the planned path.

    ``points`` is one path ``[P, 2]`` (or ``JoinedPath``) or ``{label: path}`` to overlay
    several. Series from :func:`usv_torchrl.evaluation.heading_series` (step ``k`` moves from
    point ``k`` to ``k + 1``).
    """
    curves = {}
    for label, pts in _labelled(points).items():
        series = heading_series(pts, initial_heading=initial_heading)
        curves[label] = (np.arange(len(series.steering_deg)), series.steering_deg, series.forward_distance)
    return _two_panels(curves, ("steering angle (deg)", "forward distance (m)"), isinstance(points, Mapping),
                       title, out_path)


def plot_xy_per_step(points, out_path, title: str | None = None) -> Path:
    """Fig. 11: X and Y (m) of the path per step (step ``k`` is point ``k``, 0 the start).

    ``points`` is one path ``[P, 2]`` (or ``JoinedPath``) or ``{label: path}`` to overlay.
    """
    curves = {label: (np.arange(len(pts)), pts[:, 0], pts[:, 1]) for label, pts in _labelled(points).items()}
    return _two_panels(curves, ("X (m)", "Y (m)"), isinstance(points, Mapping), title, out_path)


def _two_panels(curves: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]], ylabels: tuple[str, str],
                legend: bool, title: str | None, out_path) -> Path:
    """Two stacked per-step panels sharing the step axis: ``{label: (steps, top, bottom)}``."""
    fig = Figure(figsize=(7.0, 5.5))
    top, bottom = fig.subplots(2, 1, sharex=True)
    for label, (steps, upper, lower) in curves.items():
        top.plot(steps, upper, "-", lw=1.2, label=label)
        bottom.plot(steps, lower, "-", lw=1.2, label=label)
    top.set_ylabel(ylabels[0])
    bottom.set_ylabel(ylabels[1])
    bottom.set_xlabel("step")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    if legend:
        top.legend(loc="best", fontsize="small")
    if title:
        top.set_title(title)
    return _save(fig, out_path)
