"""Regenerate the preset maps in conf/scenario/ (deterministic; the YAML files are the truth).

    .venv/bin/python scripts/make_presets.py            # rewrite conf/scenario/*.yaml
    .venv/bin/python scripts/make_presets.py --check    # only print what would be written

Layouts are drawn by seeded searches under explicit rules (corridor widths, clearance around
start and goal, a target detour for the paper map); the first seed that satisfies the rules
is kept. Each file's header comment records its rules.
"""

from __future__ import annotations

import argparse
import itertools
import math
from pathlib import Path

import numpy as np
from shapely.geometry import LineString, Point

from usv_torchrl.planning import shortest_path
from usv_torchrl.scenario import Circle, Polygon, Rect, Scenario

OUT = Path(__file__).resolve().parents[1] / "conf" / "scenario"


def cell(x: int, y: int) -> Rect:
    return Rect((x, y), (x + 1, y + 1))


def gap_ok(geom, placed, size, min_gap, edge_gap):
    """Corridor rule: to every other obstacle either a gap >= min_gap or a shared edge
    (touching cells make a longer wall: no corridor at all), and to each water edge either
    0 (touching: a coastline) or a gap >= edge_gap. No overlaps, no corner-only contacts."""
    w, h = size
    x0, y0, x1, y1 = geom.bounds
    for d in (x0, y0, w - x1, h - y1):
        if 0 < d < edge_gap - 1e-9 or d < 0:
            return False
    for other in placed:
        d = geom.distance(other)
        if 0 < d < min_gap - 1e-9:
            return False
        if d == 0:
            contact = geom.intersection(other)
            if contact.area > 0 or contact.length == 0:
                return False
    return True


def clear_of(geom, points, dist):
    return all(geom.distance(Point(p)) >= dist for p in points)


# ----------------------------------------------------------------------------- paper 20x20

PAPER_KEEP_CLEAR = [(0, 0), (19, 19), (5, 15), (19, 2.5)]  # incl. the paper_triangles pair


def paper_layout(seed: int):
    """3 two-cell walls across the diagonal, then 27 unit cells (8 near the diagonal).

    Returns None when the rules cannot be met with this seed's draws.
    """
    rng = np.random.default_rng(seed)
    obstacles, geoms = [], []

    def try_add(obs):
        g = obs.to_shapely()
        if not clear_of(g, PAPER_KEEP_CLEAR, 1.5):
            return False
        if not gap_ok(g, geoms, (20, 20), 1.5, 1.5):
            return False
        obstacles.append(obs)
        geoms.append(g)
        return True

    diag = LineString([(0, 0), (19, 19)])
    for _ in range(2000):
        if len(obstacles) == 3:
            break
        t = int(rng.integers(3, 16))
        if rng.random() < 0.5:
            obs = Rect((t - 1, t), (t + 1, t + 1))  # horizontal 2x1 wall
        else:
            obs = Rect((t, t - 1), (t + 1, t + 1))  # vertical 1x2 wall
        if obs.to_shapely().intersects(diag):
            try_add(obs)
    for _ in range(2000):
        if len(obstacles) == 3 + 8:
            break
        x = int(rng.integers(2, 17))
        y = int(np.clip(x + rng.integers(-2, 3), 0, 19))
        try_add(cell(x, y))
    for _ in range(20000):
        if len(obstacles) == 3 + 27:
            break
        try_add(cell(int(rng.integers(0, 20)), int(rng.integers(0, 20))))
    return obstacles if len(obstacles) == 3 + 27 else None


def make_paper():
    for seed in itertools.count():
        obs = paper_layout(seed)
        if obs is None:
            continue
        sc = Scenario((20, 20), (0, 0), (19, 19), tuple(obs), name="paper_20x20")
        length, _ = shortest_path(sc)
        if 27.4 <= length <= 28.4:
            return sc, seed


# ---------------------------------------------------------------------------- variants


def add_cells(base: Scenario, n: int, seed: int, min_gap: float, keep_clear, name: str):
    rng = np.random.default_rng(seed)
    geoms = [o.to_shapely() for o in base.obstacles]
    added = []
    while len(added) < n:
        c = cell(int(rng.integers(0, int(base.width))), int(rng.integers(0, int(base.height))))
        g = c.to_shapely()
        if clear_of(g, keep_clear, 1.5) and gap_ok(g, geoms, base.size, min_gap, min_gap):
            added.append(c)
            geoms.append(g)
    return Scenario(base.size, base.start, base.goal, base.obstacles + tuple(added), name=name)


def make_triangles(paper: Scenario, seed: int = 0):
    """5 triangles, circumradius 0.8-1.2 m, within 3 m of the (5, 15) -> (19, 2.5) line."""
    rng = np.random.default_rng(seed)
    geoms = [o.to_shapely() for o in paper.obstacles]
    start, goal = (5.0, 15.0), (19.0, 2.5)
    tris = []
    for _ in range(20000):
        if len(tris) == 5:
            break
        t = rng.uniform(0.2, 0.8)
        cx = start[0] + t * (goal[0] - start[0]) + rng.uniform(-3, 3)
        cy = start[1] + t * (goal[1] - start[1]) + rng.uniform(-3, 3)
        r = rng.uniform(0.8, 1.2)
        a0 = rng.uniform(0, 2 * math.pi)
        verts = tuple(
            (round(cx + r * math.cos(a0 + k * 2 * math.pi / 3), 2),
             round(cy + r * math.sin(a0 + k * 2 * math.pi / 3), 2))
            for k in range(3)
        )
        tri = Polygon(verts)
        g = tri.to_shapely()
        if clear_of(g, [start, goal], 1.5) and gap_ok(g, geoms, (20, 20), 1.0, 1.0):
            tris.append(tri)
            geoms.append(g)
    if len(tris) < 5:
        raise RuntimeError("paper_triangles: could not place 5 triangles")
    return Scenario(
        (20, 20), start, goal, paper.obstacles + tuple(tris), name="paper_triangles"
    )


def make_grid_map(size, n_cells, n_circles, seed, min_gap, name):
    """Unit cells on the integer grid plus circles (r 0.5-0.8), gaps >= min_gap."""
    w, h = size
    start, goal = (0.0, 0.0), (w - 1.0, h - 1.0)
    rng = np.random.default_rng(seed)
    obstacles, geoms = [], []
    tries = 0
    while len(obstacles) < n_cells + n_circles:
        tries += 1
        if tries > 200000:
            raise RuntimeError(f"{name}: could not place all obstacles (seed {seed})")
        if len(obstacles) < n_circles:
            r = round(float(rng.uniform(0.5, 0.8)), 2)
            obs = Circle((int(rng.integers(1, w)) + 0.5, int(rng.integers(1, h)) + 0.5), r)
        else:
            obs = cell(int(rng.integers(0, w)), int(rng.integers(0, h)))
        g = obs.to_shapely()
        if clear_of(g, [start, goal], 1.5) and gap_ok(g, geoms, size, min_gap, min_gap):
            obstacles.append(obs)
            geoms.append(g)
    return Scenario(size, start, goal, tuple(obstacles), name=name)


HEADERS = {
    "paper_20x20": """\
paper_20x20: 20 x 20 m, start (0, 0), goal (19, 19), in the spirit of the paper's Figure 8
(the figure's exact cells are not given in the text). Layout (scripts/make_presets.py,
paper_layout(seed={seed})): 3 two-cell walls (2x1 / 1x2 rects) across the diagonal, then
27 unit cells (1x1 rects on the integer grid), 8 of them within 2 cells of the diagonal, the
rest anywhere. Rules: every gap between obstacles, and between an obstacle and the edge of
the water, is >= 1.5 m or 0 (cells sharing an edge make a longer wall; an obstacle touching
the edge is a coastline); start, goal and the paper_triangles pair
(5, 15) / (19, 2.5) are >= 1.5 m from every obstacle. The first seed whose shortest path
lies in [27.4, 28.4] m (straight line 26.87 m) was kept.""",
    "paper_20x20_dense": """\
paper_20x20_dense: paper_20x20 plus 20 more unit cells (the last 20 obstacles), drawn by
scripts/make_presets.py (seed 1) with gaps >= 1.0 m (or a shared edge) to every obstacle
and to the edge (or touching it) and >= 1.5 m clearance around start (0, 0) and goal (19, 19).""",
    "paper_triangles": """\
paper_triangles: the paper_20x20 cells plus 5 triangles (the last 5 obstacles, circumradius
0.8-1.2 m) within 3 m of the line from start (5, 15) to goal (19, 2.5); gaps >= 1.0 m to the
cells and the edge, >= 1.5 m clearance around start and goal (scripts/make_presets.py, seed 0).""",
    "map_25x25_80": """\
map_25x25_80: 25 x 25 m, start (0, 0), goal (24, 24), 80 obstacles: 8 circles (radius
0.5-0.8 m, centres on the half-integer grid) and 72 unit cells on the integer grid; gaps
>= 1.0 m (or a shared edge) between obstacles and to the edge (or touching it), >= 1.5 m clearance around start
and goal (scripts/make_presets.py, seed 0).""",
    "map_15x15_50": """\
map_15x15_50: 15 x 15 m, start (0, 0), goal (14, 14), 50 obstacles: 5 circles (radius
0.5-0.8 m) and 45 unit cells; gaps >= 0.8 m (or a shared edge) between obstacles and to the edge (or touching
it), >= 1.5 m clearance around start and goal (scripts/make_presets.py, seed 0). Dense: a
stress test for obstacle avoidance.""",
    "open_20x20": """\
open_20x20: open water, no obstacles, start (0, 0), goal (19, 19); the shortest path is the
straight line (26.87 m). Used by tests and as a sanity check.""",
}


def build():
    paper, seed = make_paper()
    out = {"paper_20x20": (paper, {"seed": seed})}
    out["paper_20x20_dense"] = (
        add_cells(paper, 20, 1, 1.0, [(0, 0), (19, 19)], "paper_20x20_dense"), {}
    )
    out["paper_triangles"] = (make_triangles(paper), {})
    out["map_25x25_80"] = (make_grid_map((25, 25), 72, 8, 0, 1.0, "map_25x25_80"), {})
    out["map_15x15_50"] = (make_grid_map((15, 15), 45, 5, 0, 0.8, "map_15x15_50"), {})
    out["open_20x20"] = (Scenario((20, 20), (0, 0), (19, 19), (), name="open_20x20"), {})
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="print, do not write")
    args = ap.parse_args()
    for name, (sc, fmt) in build().items():
        sc = sc.validate(source=name)
        length, path = shortest_path(sc)
        print(f"{name:20s} {sc.n_obstacles:3d} obstacles  shortest {length:.3f} m  "
              f"straight {sc.straight_line_length:.3f} m  {len(path)} waypoints")
        if not args.check:
            sc.to_yaml(OUT / f"{name}.yaml", header=HEADERS[name].format(**fmt))


if __name__ == "__main__":
    main()
