"""Write the real-waters suite, conf/suites/real_waters/*.yaml, with ``from-chart`` (the charts extra).

    python scripts/make_real_waters.py            # rewrite the suite's files (OSM land polygons)
    python scripts/make_real_waters.py --check    # print the summary lines, write nothing
    python scripts/make_real_waters.py --propose trondheim   # search start/goal pairs for one crop

Each crop is a real harbour, fjord, river mouth or archipelago, about 1-2 km a side (the OSM land
polygons of roaring-landmask have vertices some 10-100 m apart: smaller crops hold too little
coast to detour around). Each start/goal pair (lon, lat) was found by ``--propose`` (seed 0) and is
written out below, so that the suite does not move with the search: 400 random points at least 25 m
from land, 1,500 random pairs of them, kept when the shortest path is 1.1-3 x the straight line and
500-2,000 m long, then greedily the largest detours whose endpoints lie >= 150 m from those of the
pairs already taken, up to three.
Every file is one pair, ``<crop>_<k>.yaml``; ``docs/scenarios.md`` ("Real waters") says why these
sizes and what ``max_steps`` the suite needs (printed last).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import shapely

from usv_torchrl.planning.shortest_path import shortest_path
from usv_torchrl.scenario import NoPathError, Scenario
from usv_torchrl.scenario.charts import LocalFrame, chart_scenario, crop_land, osm_land

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "conf" / "suites" / "real_waters"
SAFETY_RADIUS = 2.0  # m: the boat's clearance; the simplification tolerance is half of it

#: name -> (place, lon/lat bbox, [(start, goal), ...])
CROPS: dict[str, tuple[str, tuple[float, float, float, float], list]] = {}


def crop(name: str, place: str, lon: float, lat: float, km: float, pairs: list) -> None:
    """A crop ``km`` kilometres a side centred on ``(lon, lat)``."""
    dlat = km / 2 / 111.2
    dlon = km / 2 / (111.32 * math.cos(math.radians(lat)))
    bbox = tuple(round(v, 4) for v in (lon - dlon, lat - dlat, lon + dlon, lat + dlat))
    CROPS[name] = (place, bbox, pairs)


# Europe
crop("trondheim", "Trondheim harbour, Trondheimsfjord, Norway", 10.395, 63.4375, 2.0, [
    ((10.39813, 63.43934), (10.41016, 63.43933)),  # 1757 m, 2.93 x
    ((10.40792, 63.43567), (10.40241, 63.44333)),  # 1913 m, 2.13 x
    ((10.39155, 63.43955), (10.41336, 63.44139)),  # 1973 m, 1.78 x
])
crop("bergen", "Bergen harbour (Vagen and Puddefjorden), Norway", 5.32, 60.398, 2.0, [
    ((5.32028, 60.40321), (5.32096, 60.39736)),  # 1542 m, 2.36 x
    ((5.31949, 60.40501), (5.31754, 60.39822)),  # 1370 m, 1.79 x
    ((5.31693, 60.40394), (5.32344, 60.39508)),  # 1661 m, 1.58 x
])
crop("stockholm", "Stockholm archipelago at Vaxholm, Sweden", 18.355, 59.402, 2.0, [
    ((18.3726, 59.40696), (18.37128, 59.40126)),  # 1433 m, 2.24 x
    ((18.34435, 59.40755), (18.34035, 59.39881)),  # 1986 m, 1.99 x
    ((18.34342, 59.40005), (18.34315, 59.4089)),  # 1924 m, 1.95 x
])
# Asia
crop("hong_kong", "Victoria Harbour, Hong Kong", 114.172, 22.291, 2.0, [
    ((114.1671, 22.29591), (114.1732, 22.29275)),  # 1257 m, 1.75 x
    ((114.16585, 22.29933), (114.17576, 22.29254)),  # 1807 m, 1.43 x
    ((114.17052, 22.29255), (114.166, 22.29753)),  # 1028 m, 1.42 x
])
crop("singapore", "Keppel Harbour and Sentosa, Singapore", 103.832, 1.259, 2.0, [
    ((103.83111, 1.26433), (103.83058, 1.25681)),  # 1758 m, 2.11 x
    ((103.83258, 1.26464), (103.82953, 1.25594)),  # 1825 m, 1.79 x
    ((103.83175, 1.26601), (103.83076, 1.25537)),  # 1979 m, 1.68 x
])
crop("ha_long", "Ha Long Bay karst islands, Vietnam", 107.08, 20.85, 2.0, [
    ((107.07608, 20.85134), (107.07289, 20.84759)),  # 679 m, 1.28 x
    ((107.08825, 20.84459), (107.08334, 20.84672)),  # 639 m, 1.14 x
    ((107.08676, 20.8558), (107.0849, 20.84973)),  # 784 m, 1.12 x
])
# Americas
crop("new_york", "Upper New York Bay and Governors Island, USA", -74.015, 40.695, 2.0, [
    ((-74.01237, 40.68733), (-74.02276, 40.69305)),  # 1393 m, 1.28 x
    ((-74.01, 40.70119), (-74.0172, 40.70238)),  # 795 m, 1.28 x
    ((-74.00975, 40.68865), (-74.0262, 40.68933)),  # 1750 m, 1.26 x
])
crop("vancouver", "False Creek and English Bay, Vancouver, Canada", -123.135, 49.272, 2.0, [
    ((-123.138, 49.2714), (-123.13122, 49.26785)),  # 1041 m, 1.65 x
    ((-123.13884, 49.27338), (-123.14655, 49.27875)),  # 972 m, 1.19 x
    ((-123.13262, 49.27297), (-123.12408, 49.27127)),  # 723 m, 1.11 x
])
crop("halifax", "Halifax Harbour, Nova Scotia, Canada", -63.565, 44.66, 2.0, [
    ((-63.56231, 44.66413), (-63.56787, 44.662)),  # 806 m, 1.61 x
    ((-63.57269, 44.66504), (-63.55953, 44.66263)),  # 1238 m, 1.15 x
])
crop("rio", "Guanabara Bay entrance at Sugarloaf, Rio de Janeiro, Brazil", -43.16, -22.935, 2.0, [
    ((-43.15827, -22.94171), (-43.15262, -22.94294)),  # 1299 m, 2.18 x
    ((-43.15398, -22.94359), (-43.1633, -22.93958)),  # 1856 m, 1.76 x
    ((-43.1513, -22.94172), (-43.15819, -22.94027)),  # 1039 m, 1.43 x
])
# Africa
crop("cape_town", "Table Bay harbour and V&A Waterfront, Cape Town, South Africa", 18.43, -33.905, 2.0, [
    ((18.42506, -33.90707), (18.43061, -33.90992)),  # 1797 m, 2.98 x
    ((18.42351, -33.89704), (18.42857, -33.90028)),  # 1665 m, 2.82 x
    ((18.42452, -33.90366), (18.42658, -33.9097)),  # 1902 m, 2.73 x
])
crop("dakar", "Port of Dakar and Goree, Senegal", -17.42, 14.675, 2.0, [
    ((-17.4229, 14.67375), (-17.42305, 14.6687)),  # 1402 m, 2.51 x
    ((-17.41998, 14.6693), (-17.42709, 14.67369)),  # 1686 m, 1.86 x
    ((-17.42569, 14.67547), (-17.42178, 14.66957)),  # 1435 m, 1.85 x
])
# Oceania
crop("auckland", "Waitemata Harbour wharves, Auckland, New Zealand", 174.77, -36.84, 2.0, [
    ((174.76893, -36.8419), (174.76171, -36.84241)),  # 1108 m, 1.71 x
    ((174.77649, -36.84063), (174.76691, -36.84149)),  # 1052 m, 1.22 x
    ((174.7713, -36.84203), (174.77927, -36.84043)),  # 852 m, 1.16 x
])
crop("wellington", "Wellington harbour (Lambton), New Zealand", 174.785, -41.285, 2.0, [
    ((174.78341, -41.28028), (174.79086, -41.27866)),  # 963 m, 1.48 x
    ((174.79251, -41.27757), (174.78154, -41.28075)),  # 1227 m, 1.25 x
    ((174.78117, -41.28854), (174.78722, -41.29027)),  # 645 m, 1.19 x
])

def propose(name: str, seed: int = 0, n_points: int = 400, n_pairs: int = 1500) -> None:
    """Print candidate pairs for one crop, best detours first (see the module docstring)."""
    place, bbox, _ = CROPS[name]
    frame = LocalFrame(bbox)
    w, h = frame.size
    true_land, _ = crop_land(frame, osm_land(frame.lonlat_envelope()), 0.5 * SAFETY_RADIUS)
    rng = np.random.default_rng(seed)
    xy = rng.uniform((0, 0), (w, h), size=(n_points, 2))
    xy = xy[shapely.distance(true_land, shapely.points(xy)) >= 25.0] if not true_land.is_empty else xy
    print(f"{name}: {place}, {w:.0f} x {h:.0f} m, {len(xy)} water points, water {1 - true_land.area / (w * h):.0%}")
    lon, lat = frame.to_lonlat(xy[:, 0], xy[:, 1])
    lonlat = [(round(float(a), 5), round(float(b), 5)) for a, b in zip(lon, lat)]
    # one map, many start/goal pairs: the planner caches its graph per map
    base = chart_scenario(bbox, lonlat[0], lonlat[1], safety_radius=SAFETY_RADIUS, check_path=False)
    metres = {p: tuple(round(float(v), 3) for v in frame.to_metres(*p)) for p in lonlat}
    found = []
    for _ in range(n_pairs):
        i, j = rng.choice(len(xy), 2, replace=False)
        s = dataclasses.replace(base, start=metres[lonlat[i]], goal=metres[lonlat[j]])
        if not 500 <= s.straight_line_length <= 2000:
            continue
        try:
            length, _ = shortest_path(s)
        except NoPathError:
            continue
        ratio = length / s.straight_line_length
        if 1.1 <= ratio <= 3.0 and length <= 2000:
            found.append((round(ratio, 3), round(length), lonlat[i], lonlat[j]))
    # greedy, best detour first, no endpoint within 150 m of a chosen pair's: three different routes
    chosen: list = []
    for ratio, length, start, goal in sorted(found, reverse=True):
        ends = [metres[start], metres[goal]]
        if all(math.dist(a, b) >= 150 for c in chosen for a in ends for b in (metres[c[2]], metres[c[3]])):
            chosen.append((ratio, length, start, goal))
        if len(chosen) == 3:
            break
    print(f'crop("{name}", ..., [')
    for ratio, length, start, goal in chosen:
        print(f"    ({start}, {goal}),  # {length} m, {ratio:.2f} x")
    print("])")


def build(check: bool) -> int:
    from usv_torchrl.scenario.__main__ import summary_line

    OUT.mkdir(parents=True, exist_ok=True)
    longest = 0.0
    written = []
    for name, (place, bbox, pairs) in CROPS.items():
        for k, (start, goal) in enumerate(pairs, 1):
            path = OUT / f"{name}_{k}.yaml"
            cmd = [sys.executable, "-m", "usv_torchrl.scenario", "from-chart", "--bbox", *map(str, bbox),
                   f"--start={start[0]},{start[1]}", f"--goal={goal[0]},{goal[1]}",
                   "--safety-radius", str(SAFETY_RADIUS), "--name", f"{name}_{k}", "-o", str(path)]
            if check:
                s = chart_scenario(bbox, start, goal, safety_radius=SAFETY_RADIUS, name=f"{name}_{k}")
                print(summary_line(str(path.relative_to(ROOT)), s))
            else:
                subprocess.run(cmd, check=True, cwd=ROOT)
                s = Scenario.from_yaml(path)
                # the place, above from-chart's own header lines
                path.write_text(f"# {place}\n" + path.read_text())
            written.append(path)
            longest = max(longest, shortest_path(s)[0])
    stale = [p for p in OUT.glob("*.yaml") if p not in written]
    for p in stale:
        print(f"stale file (not from this script): {p}")
    # the paper's boat: 1 m/s top speed, dt 1 s; twice the longest reference path in steps
    print(f"{len(written)} scenarios in {len(CROPS)} crops; longest reference path {longest:.0f} m; "
          f"max_steps={math.ceil(2 * longest / 100) * 100}")
    return 1 if stale else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="print, write nothing")
    ap.add_argument("--propose", metavar="CROP", help="search start/goal pairs for one crop")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if args.propose:
        propose(args.propose, args.seed)
        return 0
    return build(args.check)


if __name__ == "__main__":
    sys.exit(main())
