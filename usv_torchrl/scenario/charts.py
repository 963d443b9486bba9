"""Scenarios from real coastlines and charts (``python -m usv_torchrl.scenario from-chart``).

Land comes from the OpenStreetMap land polygons that ``roaring-landmask`` ships (the default) or
from the user's own file (GeoJSON, GeoPackage, shapefile, S-57 chart: anything GDAL reads through
``pyogrio``). A longitude/latitude crop is

1. projected to metres with a local transverse Mercator whose origin is the crop's south-west
   corner (``LocalFrame``): the simulator computes in float32, whose spacing at a UTM northing
   (5e6 m) is 0.5 m, so the map's coordinates must stay small; the PROJ string goes into the
   file's ``source:`` section so that plans can be drawn back on longitude/latitude;
2. cut to the rectangle ``[0, W] x [0, H]`` (land running past the crop's edge becomes a
   coastline along it), holes in the land (lakes: water no boat from the sea reaches) filled;
3. simplified by ``simplify_tolerance`` (Douglas-Peucker, topology preserved, coordinates on a
   1 mm grid), never more than the ``safety_radius``: the simplified coast lies within the
   tolerance of the real one, so the obstacles grown by the safety radius still hold the real land;
4. validated like every scenario file (start and goal in the water, a path between them).

The dependencies (``roaring-landmask``, ``pyproj``, ``geopandas``/``pyogrio``) are the ``charts``
extra; they are imported where they are needed so that the core install and ``scenario check``
stay light. This module uses only the scenario layer (the reachability check of the free water);
the CLI prints the reference path.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import shapely
from shapely.geometry import Point
from shapely.geometry import Polygon as ShapelyPolygon

from usv_torchrl.errors import UserError
from usv_torchrl.scenario.errors import ScenarioError
from usv_torchrl.scenario.free_water import NoPathError
from usv_torchrl.scenario.schema import MAX_COORDINATE, MapSource, Polygon, Scenario

__all__ = [
    "ChartError",
    "GRID",
    "LocalFrame",
    "OSM_LICENCE",
    "chart_scenario",
    "crop_land",
    "file_land",
    "osm_land",
    "parse_lonlat",
]

#: The licence line of the OpenStreetMap data (the land polygons of roaring-landmask).
OSM_LICENCE = "OpenStreetMap contributors, ODbL"
#: Coordinates are rounded to this grid (m), as the generator's are; the simplification leaves room
#: for it, so that the coast moves by at most ``simplify_tolerance`` in all.
GRID = 1e-3
#: The S-57 object classes read from a chart: land areas, and depth areas for ``min_depth``.
S57_LAND, S57_DEPTH = "LNDARE", "DEPARE"


class ChartError(UserError, ValueError):
    """A bad ``from-chart`` input; the message names the argument or the file."""


def _need(module: str):
    """Import a module of the ``charts`` extra, or say how to get it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise ChartError(f"from-chart needs {module}: pip install 'usv-torchrl[charts]' ({err})") from err


def parse_lonlat(text: str, arg: str) -> tuple[float, float]:
    """``"LON,LAT"`` -> ``(lon, lat)``; a ChartError naming ``arg`` otherwise."""
    parts = text.split(",")
    try:
        lon, lat = (float(p) for p in parts)
    except ValueError:
        raise ChartError(f"{arg} {text}: must be LON,LAT (two numbers, degrees)") from None
    if not (math.isfinite(lon) and math.isfinite(lat) and -180 <= lon <= 180 and -90 <= lat <= 90):
        raise ChartError(f"{arg} {text}: longitude must be within [-180, 180] and latitude within [-90, 90]")
    return lon, lat


def check_bbox(bbox: Sequence[float]) -> tuple[float, float, float, float]:
    lon0, lat0, lon1, lat1 = (float(x) for x in bbox)
    text = " ".join(f"{x:g}" for x in bbox)
    if not all(math.isfinite(x) for x in (lon0, lat0, lon1, lat1)):
        raise ChartError(f"--bbox {text}: must be four finite numbers")
    if not (-180 <= lon0 < lon1 <= 180 and -90 < lat0 < lat1 < 90):
        raise ChartError(f"--bbox {text}: must be LON_MIN LAT_MIN LON_MAX LAT_MAX with min < max, longitudes "
                         "within [-180, 180] and latitudes within (-90, 90) (a crop across the antimeridian is not "
                         "supported)")
    return lon0, lat0, lon1, lat1


# ----------------------------------------------------------------------------------------------
# the local frame
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LocalFrame:
    """A transverse Mercator on the crop's west edge whose origin is its south-west corner.

    Grid north is true north along the west edge; over a few kilometres the scale error of a
    transverse Mercator 5 km off its central meridian is 3e-7 (0.3 mm per km). The crop in metres is
    ``[0, width] x [0, height]``: ``width`` the projected south edge, ``height`` the west edge.
    """

    bbox: tuple[float, float, float, float]

    @property
    def crs(self) -> str:
        lon0, lat0 = self.bbox[0], self.bbox[1]
        return (f"+proj=tmerc +lat_0={lat0!r} +lon_0={lon0!r} +k=1 +x_0=0 +y_0=0 +datum=WGS84 "
                "+units=m +no_defs")

    def _transformer(self, inverse: bool):
        pyproj = _need("pyproj")
        a, b = "EPSG:4326", pyproj.CRS.from_proj4(self.crs)
        return pyproj.Transformer.from_crs(b, a, always_xy=True) if inverse else \
            pyproj.Transformer.from_crs(a, b, always_xy=True)

    def to_metres(self, lon, lat) -> tuple[np.ndarray, np.ndarray]:
        x, y = self._transformer(False).transform(np.asarray(lon, float), np.asarray(lat, float))
        return np.asarray(x), np.asarray(y)

    def to_lonlat(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        lon, lat = self._transformer(True).transform(np.asarray(x, float), np.asarray(y, float))
        return np.asarray(lon), np.asarray(lat)

    @property
    def size(self) -> tuple[float, float]:
        """``(width, height)`` in metres, rounded down to the grid."""
        lon0, lat0, lon1, lat1 = self.bbox
        x, y = self.to_metres([lon1, lon0], [lat0, lat1])
        return (math.floor(float(x[0]) / GRID) * GRID, math.floor(float(y[1]) / GRID) * GRID)

    def project(self, geoms):
        """Shapely geometries in lon/lat -> metres (vertex by vertex)."""
        tr = self._transformer(False)
        return shapely.transform(geoms, lambda xy: np.column_stack(tr.transform(xy[:, 0], xy[:, 1])))

    def lonlat_envelope(self) -> tuple[float, float, float, float]:
        """The lon/lat bounds of the metre rectangle (its edge densified): where land must be read."""
        w, h = self.size
        t = np.linspace(0.0, 1.0, 33)
        xs = np.concatenate([t * w, np.full_like(t, w), t * w, np.zeros_like(t)])
        ys = np.concatenate([np.zeros_like(t), t * h, np.full_like(t, h), t * h])
        lon, lat = self.to_lonlat(xs, ys)
        return float(lon.min()), float(lat.min()), float(lon.max()), float(lat.max())


# ----------------------------------------------------------------------------------------------
# land sources
# ----------------------------------------------------------------------------------------------


def cache_dir() -> Path:
    """Where the OSM land cache lives: ``$USV_TORCHRL_CACHE`` or ``$XDG_CACHE_HOME/usv_torchrl``."""
    if os.environ.get("USV_TORCHRL_CACHE"):
        return Path(os.environ["USV_TORCHRL_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "usv_torchrl"


def _osm_index(cache: Path | None = None) -> dict[str, np.ndarray]:
    """Every OSM land polygon's bounds and WKB, memory-mapped from the cache (built on first use).

    ``roaring_landmask`` hands out all 745,676 polygons as one WKB blob (4.6-7 s, and 1.3 s more to
    parse); a crop needs a handful, so the blob is split once into per-polygon WKB with a bounds table,
    and a crop reads only the polygons whose bounds meet it.
    """
    rl = _need("roaring_landmask")
    from importlib.metadata import version

    root = (cache or cache_dir()) / f"osm_land-{version('roaring-landmask')}"
    names = ("bounds", "offsets", "wkb")
    if not all((root / f"{n}.npy").exists() for n in names):
        blob = rl.Shapes.wkb(rl.LandmaskProvider.Osm)
        parts = shapely.get_parts(shapely.from_wkb(blob))
        arrays = {"bounds": shapely.bounds(parts), **_split_multipolygon_wkb(blob, parts)}
        root.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=root.parent, prefix=".osm_land-"))
        tmp.chmod(0o755)  # mkdtemp's 0700 would hide a shared cache from other users
        for n, a in arrays.items():
            np.save(tmp / f"{n}.npy", a)
        try:
            tmp.rename(root)  # atomic: a concurrent builder's copy wins, and is the same
        except OSError:
            for n in names:
                (tmp / f"{n}.npy").unlink()
            tmp.rmdir()
    return {n: np.load(root / f"{n}.npy", mmap_mode="r") for n in names}


def _split_multipolygon_wkb(blob: bytes, parts) -> dict[str, np.ndarray]:
    """``offsets`` and ``wkb``: each of ``parts`` (the polygons of the MultiPolygon ``blob``) as WKB.

    A 2-D little-endian MultiPolygon's WKB is its 9-byte header followed by its polygons' own WKB,
    each ``9 + 4 * rings + 16 * points`` bytes, so the blob is sliced where it lies instead of
    re-encoding every polygon (1.5 s of a cold cache); any other layout is re-encoded.
    """
    sizes = 9 + 4 * (1 + shapely.get_num_interior_rings(parts)) + 16 * shapely.get_num_coordinates(parts)
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    if blob[:5] == b"\x01\x06\x00\x00\x00" and 9 + int(offsets[-1]) == len(blob):
        return {"offsets": offsets, "wkb": np.frombuffer(blob, np.uint8, offset=9)}
    blobs = shapely.to_wkb(parts)
    lengths = np.fromiter((len(b) for b in blobs), np.int64, len(blobs))
    return {"offsets": np.concatenate([[0], np.cumsum(lengths)]), "wkb": np.frombuffer(b"".join(blobs), np.uint8)}


def osm_land(bounds: Sequence[float], cache: Path | None = None) -> list:
    """The OSM land polygons (lon/lat) whose bounding boxes meet ``bounds`` (lon0, lat0, lon1, lat1)."""
    idx = _osm_index(cache)
    lon0, lat0, lon1, lat1 = bounds
    b = idx["bounds"]
    hit = np.nonzero((b[:, 0] <= lon1) & (b[:, 2] >= lon0) & (b[:, 1] <= lat1) & (b[:, 3] >= lat0))[0]
    off, blob = idx["offsets"], idx["wkb"]
    return [shapely.from_wkb(blob[off[i]:off[i + 1]].tobytes()) for i in hit]


def osm_data_line() -> str:
    from importlib.metadata import version

    return f"OpenStreetMap land polygons (roaring-landmask {version('roaring-landmask')})"


def _polygons(geoms) -> list:
    """Every polygon in ``geoms`` (a geometry or a sequence of them), multi-geometries and collections
    (what cutting and repairing make: a polygon with a sliver of edge) flattened, the rest dropped."""
    out: list = []
    for g in [geoms] if isinstance(geoms, shapely.Geometry) else geoms:
        if g is None or g.is_empty:
            continue
        if g.geom_type == "Polygon":
            out.append(g)
        elif hasattr(g, "geoms"):
            out += _polygons(list(g.geoms))
    return out


def file_land(path: str | Path, min_depth: float | None = None) -> tuple[list, str]:
    """Land polygons (lon/lat) of the user's file, and a line naming the data.

    A chart (an S-57 file, or any file with an ``LNDARE`` layer, e.g. converted from one) gives its
    land areas (``LNDARE``; an offshore S-57 cell may have none), and with ``min_depth`` the
    ``DEPARE`` depth areas whose shallowest depth (``DRVAL1``) is below it. Any other file: every
    polygon of every layer that has geometries is land. Coordinates are read in the file's CRS and
    converted to longitude/latitude (a file without a CRS must already be in longitude/latitude).
    """
    path = Path(path)
    if not path.exists():
        raise ChartError(f"--source {path}: no such file")
    pyogrio = _need("pyogrio")
    _need("geopandas")
    try:
        listed = pyogrio.list_layers(path)
        layers = [str(name) for name, _ in listed]
        # layers without geometries (an S-57 file's DSID, a GeoPackage's attribute tables) hold no land
        spatial = [str(name) for name, geometry_type in listed if geometry_type is not None]
        driver = str(pyogrio.read_info(path, layer=layers[0])["driver"]) if layers else ""
    except Exception as err:  # GDAL's errors are of its own types; any means "cannot read it"
        raise ChartError(f"--source {path}: cannot read it as a vector file ({err})") from err
    chart = S57_LAND in layers or driver == "S57"
    if min_depth is not None:
        if not chart:
            raise ChartError(f"--min-depth: {path} is no chart (no {S57_LAND} layer; layers: {', '.join(layers)})")
        if S57_DEPTH not in layers:
            raise ChartError(f"--min-depth: {path} has no {S57_DEPTH} (depth area) layer")
    geoms: list = []
    read = ([S57_LAND] if S57_LAND in layers else []) if chart else spatial
    for layer in read:
        geoms += _polygons(_read_lonlat(path, layer).geometry)
    what = f"layer {S57_LAND}" if chart else f"layer{'s' if len(spatial) > 1 else ''} {', '.join(spatial)}"
    if min_depth is not None:
        depth = _read_lonlat(path, S57_DEPTH)
        if "DRVAL1" not in depth.columns:
            raise ChartError(f"--source {path}: layer {S57_DEPTH} has no DRVAL1 (shallowest depth) field")
        shallow = depth[depth["DRVAL1"].astype(float) < float(min_depth)]
        geoms += _polygons(shallow.geometry)
        what += f" + {S57_DEPTH} shallower than {min_depth:g} m"
    if not geoms:
        if chart:
            hint = "" if min_depth is not None else f"; --min-depth D adds its {S57_DEPTH} areas shallower than D m"
            raise ChartError(f"--source {path}: holds no land features (no polygon in {what}{hint})")
        raise ChartError(f"--source {path}: holds no land features (no polygon in {what or 'any layer'})")
    return geoms, f"{path.name} ({what})"


def _read_lonlat(path: Path, layer: str):
    import geopandas  # lazy: the charts extra

    try:
        frame = geopandas.read_file(path, layer=layer, engine="pyogrio")
    except Exception as err:  # GDAL's own error types
        raise ChartError(f"--source {path}: cannot read layer {layer} ({err})") from err
    if frame.crs is None:
        b = np.abs(frame.total_bounds)
        if len(frame) and not (max(b[0], b[2]) <= 180 and max(b[1], b[3]) <= 90):
            raise ChartError(f"--source {path}: layer {layer} has no CRS and its coordinates are not "
                             "longitude/latitude")
        return frame
    return frame.to_crs("EPSG:4326")


# ----------------------------------------------------------------------------------------------
# land -> obstacles
# ----------------------------------------------------------------------------------------------


def crop_land(frame: LocalFrame, land_lonlat: Sequence, tolerance: float):
    """``(true_land, obstacles)`` in metres: the land in the crop, and its simplified polygons.

    ``true_land`` is the land cut to the crop (holes filled), before simplification. ``obstacles`` are
    simple polygons on the 1 mm grid whose union lies within ``tolerance`` (Hausdorff) of it.
    """
    w, h = frame.size
    rect = shapely.box(0.0, 0.0, w, h)
    lon0, lat0, lon1, lat1 = frame.lonlat_envelope()
    pad = 0.01 * max(lon1 - lon0, lat1 - lat0)
    window = shapely.box(lon0 - pad, lat0 - pad, lon1 + pad, lat1 + pad)
    # cut in lon/lat first: a continent's polygon has 770,000 vertices, the crop a few hundred
    near = _polygons(shapely.intersection(np.asarray(land_lonlat, dtype=object), window))
    near = _polygons(list(shapely.make_valid(np.asarray(near, dtype=object)))) if near else []
    if not near:
        return shapely.Polygon(), []
    # simplify inside a margin around the crop, then cut to it: the crop's edge stays a straight cut
    margin = rect.buffer(max(10.0 * tolerance, 1.0), join_style="mitre")
    land = shapely.intersection(shapely.unary_union(frame.project(np.asarray(near, dtype=object))), margin)
    land = shapely.unary_union([ShapelyPolygon(p.exterior) for p in _polygons(land)])  # lakes filled
    true_land = shapely.intersection(land, rect)
    simple = land.simplify(max(tolerance - GRID, 0.0), preserve_topology=True) if tolerance > GRID else land
    simple = shapely.set_precision(shapely.intersection(simple, rect), GRID)
    obstacles = []
    for part in _polygons(simple):
        if part.area <= 0:
            continue
        ring = np.round(np.asarray(part.exterior.coords)[:-1], 3)
        obstacles.append(Polygon(vertices=[tuple(v) for v in ring]))
    return true_land, obstacles


def chart_scenario(
    bbox: Sequence[float],
    start: tuple[float, float],
    goal: tuple[float, float],
    land_lonlat: Sequence | None = None,
    *,
    safety_radius: float = 2.0,
    simplify_tolerance: float | None = None,
    goal_radius: float = 0.5,
    name: str | None = None,
    data: str | None = None,
    licence: str | None = OSM_LICENCE,
    cache: Path | None = None,
    check_path: bool = True,
) -> Scenario:
    """The validated scenario of a lon/lat crop (``bbox``) from ``start`` to ``goal`` (lon, lat).

    ``land_lonlat``: polygons in lon/lat (default: the OSM land polygons). ``simplify_tolerance``
    defaults to half the safety radius and may not exceed it. Raises :class:`ChartError` naming the
    argument (start or goal on land or outside the crop, a crop with no water or too large, no path;
    ``check_path=False`` skips the last check, for callers that plan on the map themselves).
    """
    bbox = check_bbox(bbox)
    if not safety_radius > 0:
        raise ChartError(f"--safety-radius {safety_radius:g}: must be > 0 (the simplification needs room)")
    tol = 0.5 * safety_radius if simplify_tolerance is None else float(simplify_tolerance)
    if not 0 <= tol <= safety_radius:
        raise ChartError(f"--simplify {tol:g}: must be within [0, safety radius {safety_radius:g}] m, so that the "
                         "grown obstacles still hold the real land")
    frame = LocalFrame(bbox)
    w, h = frame.size
    if max(w, h) > MAX_COORDINATE:
        raise ChartError(f"--bbox {' '.join(f'{x:g}' for x in bbox)}: the crop is {w:.0f} x {h:.0f} m, beyond the "
                         f"simulator's precision (at most {MAX_COORDINATE:g} m a side)")
    if land_lonlat is None:
        land_lonlat = osm_land(frame.lonlat_envelope(), cache)
        data = data or osm_data_line()
    true_land, obstacles = crop_land(frame, land_lonlat, tol)
    rect = shapely.box(0.0, 0.0, w, h)
    if shapely.difference(rect, true_land).area <= 0.0:
        raise ChartError(f"--bbox {' '.join(f'{x:g}' for x in bbox)}: holds no water (all land)")
    points = {}
    for arg, (lon, lat) in (("--start", start), ("--goal", goal)):
        x, y = (float(v) for v in frame.to_metres(lon, lat))
        where = f"{arg} {lon:g},{lat:g}"
        if not (0.0 <= x <= w and 0.0 <= y <= h):
            raise ChartError(f"{where}: lies outside the crop (x {x:.1f} m, y {y:.1f} m of {w:.0f} x {h:.0f} m)")
        if true_land.intersects(Point(x, y)):
            raise ChartError(f"{where}: lies on land (or in water that land encloses, e.g. a lake)")
        points[arg] = (round(x, 3), round(y, 3))
    source = MapSource(crs=frame.crs, bbox=bbox, data=data or "unknown", simplify_tolerance=tol, licence=licence)
    scenario = Scenario(size=(w, h), start=points["--start"], goal=points["--goal"], obstacles=tuple(obstacles),
                        goal_radius=goal_radius, safety_radius=safety_radius, name=name, map_source=source)
    try:
        scenario.validate(source="from-chart", check_path=check_path)
    except NoPathError:
        raise ChartError(f"--start {start[0]:g},{start[1]:g} and --goal {goal[0]:g},{goal[1]:g}: no water path "
                         f"between them in the crop (land, grown by the safety radius {safety_radius:g} m, "
                         "cuts them apart)") from None
    except ScenarioError as err:
        arg = {"start": f"--start {start[0]:g},{start[1]:g}", "goal": f"--goal {goal[0]:g},{goal[1]:g}"}.get(
            err.field or "")
        if arg is None:
            raise
        raise ChartError(f"{arg}: {err.problem} (closer to the coast than the safety radius "
                         f"{safety_radius:g} m)") from None
    return scenario
