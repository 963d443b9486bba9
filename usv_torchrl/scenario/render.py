"""Drawing scenarios with matplotlib.

:func:`draw_scenario` draws onto any ``Axes`` so that other figures (trained paths,
bidirectional evaluations) can draw the map first and their own lines on top.
:func:`render_scenario` writes a stand-alone PNG without touching pyplot's global state
(safe in headless runs and worker processes).

It draws the planner's reference path, so although it sits in ``scenario/`` (beside the map it
draws) it is a plotting module: it imports the planner, and only plotting and the CLI import it.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.patches as mpatches
import numpy as np
import shapely
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FixedFormatter, FixedLocator, MaxNLocator

from usv_torchrl.planning.shortest_path import shortest_path
from usv_torchrl.scenario.free_water import NoPathError
from usv_torchrl.scenario.schema import Circle, Polygon, Rect, Scenario

__all__ = ["draw_scenario", "lonlat_ticks", "render_scenario"]

WATER_COLOR = "#d6eaf8"
OBSTACLE_COLOR = "#5d6d7e"
INFLATED_COLOR = "#c0392b"
START_COLOR = "#1e8449"
GOAL_COLOR = "#c0392b"
REFERENCE_COLOR = "#222222"  # dark and dashed: distinct from the C0..C9 cycle of overlaid paths
VESSEL_COLOR = "#d35400"
CURRENT_COLOR = "#2e86c1"
#: Vessel tracks are drawn for this long (s); at the paper's 1 m/s a boat crosses a 20 m map in about 30 s.
TRACK_SECONDS = 30.0


def _obstacle_patch(obstacle, **kw):
    if isinstance(obstacle, Circle):
        return mpatches.Circle(obstacle.center, obstacle.radius, **kw)
    if isinstance(obstacle, Rect):
        (x0, y0), (x1, y1) = obstacle.min, obstacle.max
        return mpatches.Rectangle((x0, y0), x1 - x0, y1 - y0, **kw)
    if isinstance(obstacle, Polygon):
        return mpatches.Polygon(obstacle.vertices, closed=True, **kw)
    raise TypeError(f"not an obstacle: {obstacle!r}")


def _clearance_region(scenario: Scenario):
    """Where the boat's centre must not go: obstacles grown (round joins) by safety_radius.

    Drawn as the exact Minkowski sum (circles as circles) for the reader; the planner uses
    a slightly larger conservative polygon version of it.
    """
    shapes = []
    for o in scenario.obstacles:
        if isinstance(o, Circle):
            shapes.append(shapely.Point(o.center).buffer(o.radius + scenario.safety_radius, 32))
        else:
            shapes.append(o.to_shapely().buffer(scenario.safety_radius, 32))
    return shapely.unary_union(shapes)


def _draw_current(ax, scenario: Scenario, water, grid: int = 15) -> None:
    """Arrows of the current on a ``grid`` x ``grid`` lattice of the water (under everything else)."""
    w, h = scenario.size
    xs, ys = (np.arange(grid) + 0.5) * (w / grid), (np.arange(grid) + 0.5) * (h / grid)
    points = [(x, y) for y in ys for x in xs]
    uv = np.array([scenario.current.velocity_at(pt) for pt in points])
    top = scenario.current.max_speed_bound
    q = ax.quiver(*np.array(points).T, *uv.T, color=CURRENT_COLOR, alpha=0.55, zorder=1, angles="xy",
                  scale_units="xy", scale=top / (0.9 * min(w, h) / grid) if top > 0 else None, width=0.003,
                  label=f"current (<= {top:.2g} m/s)")
    q.set_clip_path(water)


def _draw_vessels(ax, scenario: Scenario, seconds: float) -> None:
    """Each vessel's hull at its start and its track over the first ``seconds``."""
    label = f"vessels, {seconds:g} s tracks"
    for v in scenario.vessels:
        ax.add_patch(mpatches.Circle(v.start, v.radius, facecolor=VESSEL_COLOR, edgecolor="#6e2c00", lw=0.6,
                                     alpha=0.85, zorder=4, label=label))
        track = np.array(v.track(seconds))
        if len(track) > 1:
            ax.plot(*track.T, color=VESSEL_COLOR, ls="-.", lw=1.0, zorder=3)
            ax.plot(*track[-1], marker="o", ms=2.5, color=VESSEL_COLOR, zorder=3)  # where it is by then
        if v.waypoints:
            ax.plot(*np.array(v.waypoints).T, ls="none", marker="x", ms=4, color=VESSEL_COLOR, zorder=4)
        label = None


def draw_scenario(ax, scenario: Scenario, show_reference: bool = True, vessel_seconds: float = TRACK_SECONDS):
    """Draw water, the current, obstacles (and their safety outline), vessels with their tracks
    over ``vessel_seconds``, start, goal and the reference path (the still-water one).

    Obstacles reaching past the edge of the water (coastlines) are clipped to the water.
    Returns the reference ``(length, waypoints)``, or None when not shown or unreachable.
    """
    w, h = scenario.size
    water = mpatches.Rectangle(
        (0, 0), w, h, facecolor=WATER_COLOR, edgecolor="#1b4f72", lw=1.2, zorder=0
    )
    ax.add_patch(water)
    if scenario.current is not None:
        _draw_current(ax, scenario, water)
    for o in scenario.obstacles:
        patch = _obstacle_patch(o, facecolor=OBSTACLE_COLOR, edgecolor="#283747", lw=0.6, zorder=2)
        ax.add_patch(patch)
        patch.set_clip_path(water)
    if scenario.safety_radius > 0 and scenario.obstacles:
        label = f"safety radius {scenario.safety_radius:g} m"
        for part in shapely.get_parts(_clearance_region(scenario)):
            for ring in (part.exterior, *part.interiors):
                (line,) = ax.plot(
                    *np.asarray(ring.coords).T, color=INFLATED_COLOR, ls="--", lw=0.8,
                    zorder=2, label=label,
                )
                line.set_clip_path(water)
                label = None
    reference = None
    if show_reference:
        try:
            reference = shortest_path(scenario)
        except NoPathError:
            reference = None
        if reference is not None:
            length, path = reference
            ax.plot(
                path[:, 0], path[:, 1], color=REFERENCE_COLOR, ls="--", lw=1.4, zorder=3,
                label=f"shortest path {length:.2f} m",
            )
    _draw_vessels(ax, scenario, vessel_seconds)
    ax.add_patch(
        mpatches.Circle(
            scenario.goal, scenario.goal_radius, fill=False, edgecolor=GOAL_COLOR,
            ls=":", lw=1.0, zorder=4,
        )
    )
    ax.plot(*scenario.start, marker="o", ms=7, color=START_COLOR, zorder=5, ls="none", label="start")
    ax.plot(*scenario.goal, marker="*", ms=11, color=GOAL_COLOR, zorder=5, ls="none", label="goal")
    pad = 0.03 * max(w, h)
    ax.set_xlim(-pad, w + pad)
    ax.set_ylim(-pad, h + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if scenario.map_source is not None:
        lonlat_ticks(ax, scenario)
        # ODbL asks for the attribution wherever the data is shown; a contact sheet's small panels
        # (about 1.3 in wide) cannot carry the line, their sheet must
        width_in = ax.figure.get_size_inches()[0] * ax.get_position().width
        if scenario.map_source.licence and width_in >= 3.0:
            ax.text(0.995, 0.005, f"data: {scenario.map_source.licence}", transform=ax.transAxes, ha="right",
                    va="bottom", fontsize=6, color="#283747", zorder=6)
    return reference


def _hemisphere(value: float, positive: str, negative: str, step: float) -> str:
    decimals = max(0, -math.floor(math.log10(step))) if step > 0 else 3
    return f"{abs(value):.{decimals}f}°{positive if value >= 0 else negative}"


def lonlat_ticks(ax, scenario: Scenario, n_ticks: int = 5) -> bool:
    """Longitude ticks along the south edge and latitude ticks along the west edge of a chart map.

    A map made by ``from-chart`` is in a transverse Mercator whose origin is the crop's south-west
    corner (``source.crs``); a tick is the metre position of a round longitude on the south edge
    (latitude ``bbox[1]``) or of a round latitude on the west edge (longitude ``bbox[0]``). Needs pyproj
    (the ``charts`` extra); without it the axes stay in metres and False is returned.
    """
    try:
        import pyproj  # lazy: the charts extra, only for maps made from charts
    except ImportError:
        return False
    src = scenario.map_source
    to_m = pyproj.Transformer.from_crs("EPSG:4326", pyproj.CRS.from_proj4(src.crs), always_xy=True)
    to_deg = pyproj.Transformer.from_crs(pyproj.CRS.from_proj4(src.crs), "EPSG:4326", always_xy=True)
    w, h = scenario.size
    lon_min, lat_min = src.bbox[0], src.bbox[1]
    lon_max, _ = to_deg.transform(w, 0.0)
    _, lat_max = to_deg.transform(0.0, h)
    for axis, (lo, hi), fixed, names in (
        (ax.xaxis, (lon_min, lon_max), lat_min, ("E", "W")), (ax.yaxis, (lat_min, lat_max), lon_min, ("N", "S")),
    ):
        eps = 1e-6 * (hi - lo)  # the crop's size is rounded down to 1 mm: keep a tick on its edge
        values = [v for v in MaxNLocator(n_ticks).tick_values(lo, hi) if lo - eps <= v <= hi + eps]
        step = values[1] - values[0] if len(values) > 1 else 0.0
        if axis is ax.xaxis:
            pos = [to_m.transform(v, fixed)[0] for v in values]
        else:
            pos = [to_m.transform(fixed, v)[1] for v in values]
        axis.set_major_locator(FixedLocator(pos))
        axis.set_major_formatter(FixedFormatter([_hemisphere(v, *names, step) for v in values]))
    ax.set_xlabel("longitude (south edge)")
    ax.set_ylabel("latitude (west edge)")
    return True


def render_scenario(
    scenario: Scenario, out: str | Path, show_reference: bool = True, dpi: int = 150
) -> Path:
    """Write a PNG of the scenario; the title carries the reference path length."""
    fig = Figure(figsize=(6.4, 6.4))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    reference = draw_scenario(ax, scenario, show_reference=show_reference)
    title = scenario.name or "scenario"
    if reference is not None:
        length = reference[0]
        title += (
            f": shortest path {length:.2f} m "
            f"({length / scenario.straight_line_length:.3f} x straight line)"
        )
    elif show_reference:
        title += ": no collision-free path"
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=4, fontsize=8, frameon=False)
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=dpi)
    return out
