"""Speed of the reference planner on coastline-like maps: old (every pair through ``covers``) vs new.

    .venv/bin/python benchmarks/planner_speed.py                        # 1,000 / 5,000 / 20,000 vertices
    .venv/bin/python benchmarks/planner_speed.py --sizes 1000 5000 --old-max 6000
    .venv/bin/python benchmarks/planner_speed.py --record tests/data/shortest_path_reference.json

Three synthetic map families, built with shapely and given to the planner as ``Polygon`` obstacles:

* ``jagged``: a grid of star-shaped polygons with jagged (random) radii, corner to corner;
* ``archipelago``: randomly placed noisy islands that overlap and merge, corner to corner;
* ``coast``: two fractal (midpoint-displacement) shores with a channel between them and islands in
  it, from the middle of the west edge to the middle of the east edge (start and goal on the edge
  of the water, not at a vertex).

``vertices`` is the vertex count of the free water (every ring of the start's component, obstacles
grown by the planner's tolerance), ``reflex`` the graph's nodes, ``searched`` the nodes whose edges
the new planner had to find for this query (those in the ellipse around start and goal that can
hold the path). Each timing is one cold call: the graph of the map is built (triangulation,
bitangent pairs, visibility) and the path searched, as the first ``shortest_path(scenario)`` on a
new map does (the free water itself, built when the scenario is validated, is not timed).
``whole`` builds the whole graph instead (every node searched: the cost when a
query's path is so long that its ellipse holds every node; up to ``--whole-max`` vertices).
``old`` is the planner as of ``OLD_COMMIT``, read from git and run side by side in the same process
(skipped above ``--old-max`` vertices: it grows as vertices^3, minutes at 5,000). The two must give
the same answer (``same``: lengths within 1e-9 relative and the same waypoints).

``--record PATH`` writes the reference file of ``tests/test_shortest_path.py`` instead: lengths and
waypoints that the *old* planner gives on every fixed preset (both ways), on generated maps
(``random_scenarios``) and on small maps of the three families, with each map's scenario dict.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from usv_torchrl.scenario import Polygon, Scenario  # noqa: E402
from usv_torchrl.scenario.free_water import component_of, map_key, water_components  # noqa: E402
from usv_torchrl.scenario.generator import random_scenarios  # noqa: E402

#: The last commit of the dense planner (visibility of every bitangent pair through ``covers``).
OLD_COMMIT = "3fccbb6"
PLANNER = "usv_torchrl/planning/shortest_path.py"


def old_planner(commit: str = OLD_COMMIT) -> types.ModuleType:
    """The planner module as it was at ``commit`` (from git), as a separate module with its own caches."""
    src = subprocess.run(["git", "show", f"{commit}:{PLANNER}"], cwd=ROOT, check=True, capture_output=True,
                         text=True).stdout
    mod = types.ModuleType(f"_shortest_path_{commit}")
    exec(compile(src, f"{commit}:{PLANNER}", "exec"), mod.__dict__)
    return mod


def new_planner() -> types.ModuleType:
    return importlib.import_module("usv_torchrl.planning.shortest_path")


# --------------------------------------------------------------------------------------
# synthetic maps
# --------------------------------------------------------------------------------------


def _ring(points) -> tuple:
    return tuple((round(float(x), 6), round(float(y), 6)) for x, y in points)


def _star(rng, cx, cy, radius, n, jag):
    """A star-shaped polygon of ``n`` vertices, radii ``radius * (1 - jag * U(0, 1))``."""
    ang = np.sort(rng.uniform(0.0, 2 * np.pi, n))
    r = radius * (1.0 - jag * rng.uniform(0.0, 1.0, n))
    return np.stack([cx + r * np.cos(ang), cy + r * np.sin(ang)], axis=1)


def jagged(n_vertices: int, seed: int = 0, size: float = 1000.0) -> Scenario:
    rng = np.random.default_rng(seed)
    per = 100 if n_vertices >= 2000 else 40
    n_poly = max(1, round(n_vertices / per))
    g = math.ceil(math.sqrt(n_poly))
    cell = size / (g + 1)
    obstacles = []
    for k in range(n_poly):
        cx, cy = (k % g + 1) * cell, (k // g + 1) * cell
        obstacles.append(Polygon(_ring(_star(rng, cx, cy, 0.35 * cell, per, 0.5))))
    return Scenario(size=(size, size), start=(0, 0), goal=(size, size), obstacles=tuple(obstacles),
                    name=f"jagged_{n_vertices}").validate()


def archipelago(n_vertices: int, seed: int = 0, size: float = 1000.0) -> Scenario:
    """Noisy islands (radius modulated by a few random harmonics and jitter) that may merge."""
    rng = np.random.default_rng(seed)
    per = 40
    n_isl = max(1, round(1.15 * n_vertices / per))  # merging islands lose vertices
    mean_r = 0.3 * size / math.sqrt(n_isl)
    obstacles = []
    while len(obstacles) < n_isl:
        c = rng.uniform(0.0, size, 2)
        if min(np.hypot(*c), np.hypot(*(c - size))) < 2.5 * mean_r:  # keep start and goal in water
            continue
        ang = np.linspace(0.0, 2 * np.pi, per, endpoint=False)
        r = np.ones(per)
        for h in (2, 3, 5):
            r += rng.uniform(0.0, 0.25) * np.cos(h * ang + rng.uniform(0, 2 * np.pi))
        r *= mean_r * rng.uniform(0.4, 1.0) * (1.0 - 0.15 * rng.uniform(0, 1, per))
        obstacles.append(Polygon(_ring(np.stack([c[0] + r * np.cos(ang), c[1] + r * np.sin(ang)], 1))))
    return Scenario(size=(size, size), start=(0, 0), goal=(size, size), obstacles=tuple(obstacles),
                    name=f"archipelago_{n_vertices}").validate()


def _fractal(rng, n: int, amplitude: float) -> np.ndarray:
    """Midpoint displacement on [0, 1]: ``n + 1`` heights (n a power of two), roughness 0.5."""
    y = np.zeros(n + 1)
    step, amp = n, amplitude
    while step > 1:
        half = step // 2
        y[half::step] = 0.5 * (y[:-step:step] + y[step::step]) + rng.normal(0.0, amp, len(y[half::step]))
        step, amp = half, amp * 0.5**0.5
    return y


def coast(n_vertices: int, seed: int = 0, size: float = 1000.0) -> Scenario:
    """Two fractal shores (south and north) and islands in the channel between them."""
    rng = np.random.default_rng(seed)
    n_shore = 2 ** max(4, round(math.log2(0.35 * n_vertices)))
    x = np.linspace(-1.0, size + 1.0, n_shore + 1)
    south = np.minimum(0.25 * size + _fractal(rng, n_shore, 0.05 * size), 0.42 * size)
    north = np.maximum(0.75 * size + _fractal(rng, n_shore, 0.05 * size), 0.58 * size)
    obstacles = [
        Polygon(_ring([(-1.0, -1.0), *zip(x, south), (size + 1.0, -1.0)])),
        Polygon(_ring([(size + 1.0, size + 1.0), *zip(x[::-1], north[::-1]), (-1.0, size + 1.0)])),
    ]
    n_isl = max(1, round(0.3 * n_vertices / 24))
    placed = 0
    while placed < n_isl:
        c = np.array([rng.uniform(0.05, 0.95) * size, rng.uniform(0.45, 0.55) * size])
        pts = _star(rng, c[0], c[1], rng.uniform(0.004, 0.012) * size, 24, 0.4)
        obstacles.append(Polygon(_ring(pts)))
        placed += 1
    start, goal = (0.0, 0.5 * size), (size, 0.5 * size)
    return Scenario(size=(size, size), start=start, goal=goal, obstacles=tuple(obstacles),
                    name=f"coast_{n_vertices}").validate()


FAMILIES = {"jagged": jagged, "archipelago": archipelago, "coast": coast}


def start_component(scenario: Scenario) -> int:
    return component_of(water_components(map_key(scenario, 32)), scenario.start)


def water_vertices(scenario: Scenario) -> int:
    """Vertices of the start's region of free water (what the planner triangulates and searches)."""
    comp = water_components(map_key(scenario, 32))[start_component(scenario)]
    return sum(len(r.coords) - 1 for r in (comp.exterior, *comp.interiors))


def cold_call(module, scenario: Scenario) -> tuple[float, float, np.ndarray]:
    """Seconds, length and path of a first call (caches of ``module`` cleared)."""
    module._visibility_graph.cache_clear()
    module._shortest_path_cached.cache_clear()
    t = time.perf_counter()
    length, path = module.shortest_path(scenario)
    return time.perf_counter() - t, length, path


# --------------------------------------------------------------------------------------
# reference file for the tests
# --------------------------------------------------------------------------------------


def reference_maps() -> list[tuple[str, Scenario]]:
    """Every fixed preset both ways, generated maps of three seeds and small synthetic maps."""
    import yaml

    maps = []
    for p in sorted((ROOT / "conf" / "scenario").glob("*.yaml")):
        cfg = yaml.safe_load(p.read_text())
        if "generator" in cfg:  # the generated preset: its first maps, with its own arguments
            gen = {k: (tuple(v) if isinstance(v, list) else v) for k, v in cfg["generator"].items()
                   if k not in ("n_maps", "seed", "traffic")}
            maps += [(f"{p.stem}[{i}]", s) for i, s in enumerate(random_scenarios(6, cfg["generator"]["seed"], **gen))]
        else:
            s = Scenario.from_yaml(p)
            maps += [(p.stem, s), (f"{p.stem} reversed", s.reversed())]
    for seed, kw in ((14, dict(start="random", goal="random")),
                     (15, dict(kinds=("rect", "triangle"), safety_radius=0.3)),
                     (16, dict(n_obstacles=(40, 60), kinds=("circle",), radius_range=(0.3, 1.0)))):
        maps += [(f"random_scenarios(6, {seed}, {kw})[{i}]", s) for i, s in enumerate(random_scenarios(6, seed, **kw))]
    maps += [(f"{name}_1000", build(1000, seed=1)) for name, build in FAMILIES.items()]
    maps.append(("jagged_2000", jagged(2000, seed=2)))  # its triangulation has a sliver
    return maps


def record(path: Path) -> None:
    old = old_planner()
    rows = []
    for label, s in reference_maps():
        t = time.perf_counter()
        length, pts = old.shortest_path(s)
        print(f"{label}: {length!r} ({len(pts)} waypoints, {time.perf_counter() - t:.2f} s)", flush=True)
        rows.append({"map": label, "scenario": s.to_dict(), "length": length, "path": pts.tolist()})
    doc = {"recorded_with": f"{PLANNER} at {OLD_COMMIT} (benchmarks/planner_speed.py --record)", "maps": rows}
    path.write_text(json.dumps(doc, indent=None, separators=(",", ":")) + "\n")
    print(f"wrote {len(rows)} maps to {path}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 5000, 20000])
    ap.add_argument("--families", nargs="+", default=list(FAMILIES), choices=list(FAMILIES))
    ap.add_argument("--old-max", type=int, default=6000, help="skip the old planner above this many vertices")
    ap.add_argument("--whole-max", type=int, default=6000,
                    help="time the whole graph (every node searched, the worst case) up to this many vertices")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--record", type=Path, help="write the tests' reference file instead")
    args = ap.parse_args()
    if args.record:
        record(args.record)
        return
    new, old = new_planner(), old_planner()
    print(f"{'map':<18} {'vertices':>8} {'reflex':>6} {'searched':>8} {'new s':>7} {'whole s':>7} {'old s':>8} "
          f"{'speed-up':>8}  same")
    for n in args.sizes:
        for fam in args.families:
            s = FAMILIES[fam](n, seed=args.seed)
            nv = water_vertices(s)
            t_new, length, path = cold_call(new, s)
            g = new._visibility_graph(map_key(s, 32), start_component(s))
            row = f"{s.name:<18} {nv:>8} {len(g.pts):>6} {int(g.done.sum()):>8} {t_new:>7.2f}"
            if nv <= args.whole_max:
                t = time.perf_counter()
                whole = new._VisibilityGraph(g.comp)
                whole.graph  # noqa: B018 (the property finds every edge)
                row += f" {time.perf_counter() - t:>7.2f}"
            else:
                row += f" {'-':>7}"
            if nv <= args.old_max:
                t_old, ref, ref_path = cold_call(old, s)
                same = abs(length - ref) <= 1e-9 * ref and np.array_equal(path, ref_path)
                row += f" {t_old:>8.2f} {t_old / t_new:>7.0f}x  {'yes' if same else 'NO'}"
            else:
                row += f" {'-':>8} {'-':>8}  (old skipped: > --old-max {args.old_max} vertices)"
            print(row, flush=True)


if __name__ == "__main__":
    main()
