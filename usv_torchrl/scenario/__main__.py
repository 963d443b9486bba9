"""``python -m usv_torchrl.scenario``: check and render scenario files.

    python -m usv_torchrl.scenario check conf/scenario/*.yaml
    python -m usv_torchrl.scenario render conf/scenario/paper_20x20.yaml -o paper.png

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
    args = parser.parse_args(argv)
    if args.command == "check":
        return _check(args.files)  # one line per invalid file, on stderr; status 1 if any
    with exit_on_user_error(PROG):
        try:
            return _render(args.file, args.output, not args.no_reference, args.dpi)
        except OSError as err:  # writing the PNG (an unreadable scenario is a ScenarioError)
            if err.filename is None:
                raise
            raise UserError(f"{err.filename}: cannot write ({err.strerror or err})") from err


if __name__ == "__main__":
    sys.exit(main())
