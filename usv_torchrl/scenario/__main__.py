"""``python -m usv_torchrl.scenario``: check and render scenario files, make them from charts.

    python -m usv_torchrl.scenario check conf/scenario/*.yaml
    python -m usv_torchrl.scenario render conf/scenario/paper_20x20.yaml -o paper.png
    python -m usv_torchrl.scenario from-chart --bbox 10.37 63.425 10.42 63.45 \
        --start 10.372,63.434 --goal 10.4085,63.442 -o trondheim.yaml      # needs the charts extra

``from-chart`` (``usv_torchrl.scenario.charts``) crops real land (OpenStreetMap land polygons, or
``--source FILE``), projects it to metres and writes a scenario file with a ``source:`` section.

``check`` validates every file (it does not stop at the first bad one), prints one summary
line per valid file and ``FILE: <problem>`` on stderr per invalid one; exit status 1 if
any file is invalid. matplotlib is only imported by ``render``, to keep ``check`` fast.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from usv_torchrl.cli import exit_on_user_error
from usv_torchrl.errors import UserError
from usv_torchrl.planning.shortest_path import shortest_path
from usv_torchrl.scenario.errors import ScenarioError
from usv_torchrl.scenario.schema import Scenario

__all__ = ["main", "summary_line"]

#: How the entry point names itself in its one-line errors.
PROG = "usv_torchrl.scenario"


def summary_line(path: str, scenario: Scenario) -> str:
    """One line: name, size, obstacle count by kind (vessels and the current's top speed where there
    are), reference length and detour ratio."""
    length, _ = shortest_path(scenario)
    straight = scenario.straight_line_length
    counts = scenario.obstacle_counts()
    kinds = ", ".join(f"{n} {k}" for k, n in sorted(counts.items()))
    obstacles = f"{scenario.n_obstacles} obstacles" + (f" ({kinds})" if kinds else "")
    safety = f", safety {scenario.safety_radius:g} m" if scenario.safety_radius > 0 else ""
    # only on maps that have them, so that the lines of other maps are as before
    n_vessels = len(scenario.vessels)
    traffic = f", {n_vessels} vessel{'s' if n_vessels != 1 else ''}" if n_vessels else ""
    if scenario.current is not None:
        traffic += f", current <= {scenario.current.max_speed_bound:.3g} m/s"
    return (
        f"{path}: {scenario.name or '(unnamed)'}, {scenario.width:g} x {scenario.height:g} m, "
        f"{obstacles}{safety}{traffic}, shortest path {length:.3f} m = {length / straight:.4f} x "
        f"straight line {straight:.3f} m"
    )


def _error_line(path: str, err: ScenarioError) -> str:
    parts = [path]
    if err.source not in (None, path):
        parts.append(err.source)
    if err.field:
        parts.append(err.field)
    parts.append(err.problem)
    return ": ".join(parts)


def _check(files: list[str]) -> int:
    status = 0
    for f in files:
        try:
            line = summary_line(f, Scenario.from_yaml(f))
        except ScenarioError as e:
            print(_error_line(f, e), file=sys.stderr)
            status = 1
        else:
            print(line)
    return status


def _render(file: str, out: str | None, show_reference: bool, dpi: int) -> int:
    try:
        scenario = Scenario.from_yaml(file)
    except ScenarioError as e:
        print(_error_line(file, e), file=sys.stderr)
        return 1
    import matplotlib

    matplotlib.use("Agg")
    from usv_torchrl.scenario.render import render_scenario  # lazy: matplotlib, for render only

    out_path = Path(out) if out else Path(Path(file).stem + ".png")
    render_scenario(scenario, out_path, show_reference=show_reference, dpi=dpi)
    print(f"{file}: wrote {out_path}")
    return 0


def _from_chart(args) -> int:
    import time

    t0 = time.perf_counter()
    from usv_torchrl.scenario import charts  # lazy: pyproj, geopandas (the charts extra) load on use

    start = charts.parse_lonlat(args.start, "--start")
    goal = charts.parse_lonlat(args.goal, "--goal")
    charts.check_bbox(args.bbox)
    if args.min_depth is not None and args.source is None:
        raise UserError("--min-depth: needs --source (an S-57 chart with DEPARE depth areas)")
    land, data, licence = None, None, charts.OSM_LICENCE
    if args.source is not None:
        land, data = charts.file_land(args.source, args.min_depth)
        licence = args.licence
    elif args.licence is not None:
        licence = args.licence
    out = Path(args.output)
    scenario = charts.chart_scenario(
        args.bbox, start, goal, land, safety_radius=args.safety_radius, simplify_tolerance=args.simplify,
        goal_radius=args.goal_radius, name=args.name or out.stem, data=data, licence=licence)
    line = summary_line(str(out), scenario)  # plans the reference path
    command = "python -m usv_torchrl.scenario from-chart " + " ".join(
        [f"--bbox {' '.join(f'{x:g}' for x in args.bbox)}", f"--start={args.start}", f"--goal={args.goal}"]
        + ([f"--source {Path(args.source).name}"] if args.source else [])
        + ([f"--min-depth {args.min_depth:g}"] if args.min_depth is not None else [])
        + [f"--safety-radius {args.safety_radius:g}"]
        + ([f"--simplify {args.simplify:g}"] if args.simplify is not None else [])
        + ([f"--goal-radius {args.goal_radius:g}"] if args.goal_radius != 0.5 else [])
        + ([f"--name {args.name}"] if args.name else []))
    header = f"made by: {command}\nland: {scenario.map_source.data}"
    if licence:
        header += f"; {licence}"
    try:
        scenario.to_yaml(out, header=header)
    except OSError as err:
        raise UserError(f"{out}: cannot write ({err.strerror or err})") from err
    print(f"{line} ({time.perf_counter() - t0:.2f} s)")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m usv_torchrl.scenario", description="Check and render scenario files."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p_check = sub.add_parser("check", help="validate files and print their reference path length")
    p_check.add_argument("files", nargs="+", metavar="FILE")
    p_render = sub.add_parser("render", help="draw a scenario and its reference path to a PNG")
    p_render.add_argument("file", metavar="FILE")
    p_render.add_argument("-o", "--output", help="PNG to write (default: ./<FILE stem>.png)")
    p_render.add_argument("--no-reference", action="store_true", help="do not draw the path")
    p_render.add_argument("--dpi", type=int, default=150)
    p_chart = sub.add_parser("from-chart", help="make a scenario from real land (OpenStreetMap or a chart file)")
    p_chart.add_argument("--bbox", nargs=4, type=float, required=True,
                         metavar=("LON_MIN", "LAT_MIN", "LON_MAX", "LAT_MAX"), help="the crop, degrees")
    lonlat = "degrees; a negative longitude needs the = form: --start=-74.01,40.69"
    p_chart.add_argument("--start", required=True, metavar="LON,LAT", help=lonlat)
    p_chart.add_argument("--goal", required=True, metavar="LON,LAT", help=lonlat)
    p_chart.add_argument("-o", "--output", required=True, metavar="FILE", help="scenario file to write")
    p_chart.add_argument("--source", metavar="FILE",
                         help="land from this GeoJSON/GPKG/shapefile/S-57 file (default: OSM land polygons)")
    p_chart.add_argument("--min-depth", type=float, metavar="D",
                         help="S-57: DEPARE depth areas shallower than D metres are obstacles too")
    p_chart.add_argument("--safety-radius", type=float, default=2.0, metavar="M", help="default 2 m")
    p_chart.add_argument("--simplify", type=float, metavar="M",
                         help="simplification tolerance, <= the safety radius (default: half of it)")
    p_chart.add_argument("--goal-radius", type=float, default=0.5, metavar="M", help="default 0.5 m")
    p_chart.add_argument("--name", help="scenario name (default: the output's stem)")
    p_chart.add_argument("--licence", help="the data's licence line (OSM: 'OpenStreetMap contributors, ODbL')")
    args = parser.parse_args(argv)
    if args.command == "check":
        return _check(args.files)  # one line per invalid file, on stderr; status 1 if any
    with exit_on_user_error(PROG):
        if args.command == "from-chart":
            return _from_chart(args)
        try:
            return _render(args.file, args.output, not args.no_reference, args.dpi)
        except OSError as err:  # writing the PNG (an unreadable scenario is a ScenarioError)
            if err.filename is None:
                raise
            raise UserError(f"{err.filename}: cannot write ({err.strerror or err})") from err


if __name__ == "__main__":
    sys.exit(main())
