"""Scenarios from real coastlines and charts (``from-chart``, ``usv_torchrl.scenario.charts``) and the
real-waters suite.

The chart tests need the ``charts`` extra (pyproj, geopandas/pyogrio; roaring-landmask for the OSM
land) and skip without it; the synthetic coastlines are written by the tests, on the equator, where
the transverse Mercator maps the equator onto ``y = 0``, so that the expected crops are easy to state.
The suite files and the ``source:`` schema need nothing but the core install.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
import shapely
import yaml

from usv_torchrl.resources import conf_dir
from usv_torchrl.scenario import MapSource, Scenario
from usv_torchrl.scenario.schema import Polygon

from conftest import scenario_error

CHARTS_EXTRA = "the charts extra (pip install 'usv-torchrl[charts]')"
SUITE = conf_dir() / "suites" / "real_waters"
OSM = "OpenStreetMap contributors, ODbL"


def _charts(*also: str):
    """The charts module, skipping the test without pyproj (and the modules ``also`` names)."""
    for module in ("pyproj", *also):
        pytest.importorskip(module, reason=f"{module} missing: {CHARTS_EXTRA}")
    from usv_torchrl.scenario import charts

    return charts


def _geojson(path, geometries):
    """A FeatureCollection of the given GeoJSON geometries (lon/lat), one feature each."""
    features = [{"type": "Feature", "properties": {"i": i}, "geometry": g} for i, g in enumerate(geometries)]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return path


def _box(lon0, lat0, lon1, lat1, hole=None):
    rings = [[[lon0, lat0], [lon1, lat0], [lon1, lat1], [lon0, lat1], [lon0, lat0]]]
    if hole:
        h0, k0, h1, k1 = hole
        rings.append([[h0, k0], [h0, k1], [h1, k1], [h1, k0], [h0, k0]])
    return {"type": "Polygon", "coordinates": rings}


BBOX = (0.0, 0.0, 0.01, 0.01)  # about 1113 m a side, on the equator
ISLAND = (0.004, 0.004, 0.006, 0.006)
LAKE = (0.0045, 0.0045, 0.0055, 0.0055)  # a hole in the island: filled
COAST = (-0.001, -0.001, 0.011, 0.002)  # runs past the west, south and east edges


# ----------------------------------------------------------------------------------------------
# the local frame
# ----------------------------------------------------------------------------------------------


def test_projection_round_trip_is_within_1_cm_on_a_5_km_crop():
    charts = _charts()
    import pyproj

    lat0, lon0 = 63.42, 10.30
    dlon = 5000.0 / (111_320.0 * math.cos(math.radians(lat0)))
    bbox = (lon0, lat0, lon0 + dlon, lat0 + 5000.0 / 111_200.0)
    frame = charts.LocalFrame(bbox)
    lon, lat = np.meshgrid(np.linspace(bbox[0], bbox[2], 11), np.linspace(bbox[1], bbox[3], 11))
    x, y = frame.to_metres(lon.ravel(), lat.ravel())
    back_lon, back_lat = frame.to_lonlat(x, y)
    _, _, error = pyproj.Geod(ellps="WGS84").inv(lon.ravel(), lat.ravel(), back_lon, back_lat)
    assert np.max(np.abs(error)) < 0.01
    # the origin is the crop's south-west corner, grid north is true north along the west edge
    assert np.allclose(frame.to_metres(bbox[0], bbox[1]), (0.0, 0.0), atol=1e-9)
    w, h = frame.size
    assert float(frame.to_metres(bbox[0], bbox[3])[0]) == pytest.approx(0.0, abs=1e-9)
    # scale 1 on the central meridian: the height is the meridian arc of the west edge (to the 1 mm grid)
    _, _, arc = pyproj.Geod(ellps="WGS84").inv(bbox[0], bbox[1], bbox[0], bbox[3])
    assert 0.0 <= arc - h < 1e-3
    assert 4950.0 < w < 5050.0 and 4950.0 < h < 5050.0  # the 111.3 km per degree above is rounded
    assert frame.crs == "+proj=tmerc +lat_0=63.42 +lon_0=10.3 +k=1 +x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs"


# ----------------------------------------------------------------------------------------------
# land -> obstacles
# ----------------------------------------------------------------------------------------------


def test_a_synthetic_coastline_file_becomes_the_expected_obstacles(tmp_path):
    charts = _charts("geopandas", "pyogrio")
    from usv_torchrl.scenario.__main__ import main

    src = _geojson(tmp_path / "coast.geojson", [
        _box(*ISLAND, hole=LAKE), _box(*COAST),
        {"type": "LineString", "coordinates": [[0.001, 0.009], [0.009, 0.009]]},  # not land: ignored
    ])
    out = tmp_path / "harbour.yaml"
    assert main(["from-chart", "--bbox", *map(str, BBOX), "--start", "0.002,0.008", "--goal", "0.008,0.008",
                 "--source", str(src), "--licence", "test data, CC0", "-o", str(out)]) == 0
    s = Scenario.from_yaml(out)
    frame = charts.LocalFrame(BBOX)
    w, h = frame.size
    assert s.size == (w, h) and 1105 < w < 1115 and 1100 < h < 1110
    island, coast = sorted(s.obstacles, key=lambda o: -min(v[1] for v in o.vertices))
    # the island: its four corners projected (the lake inside it filled), on the 1 mm grid
    ix, iy = frame.to_metres([ISLAND[0], ISLAND[2], ISLAND[2], ISLAND[0]], [ISLAND[1], ISLAND[1], ISLAND[3], ISLAND[3]])
    assert sorted(island.vertices) == sorted(zip(np.round(ix, 3), np.round(iy, 3)))
    # the coast, cut to the crop: the equator (y = 0) from x = 0 to W, then its north edge (the
    # straight segment between its projected corners) where it crosses x = W and x = 0
    nx, ny = frame.to_metres([COAST[0], COAST[2]], [COAST[3], COAST[3]])
    north = np.interp([w, 0.0], nx, ny)
    expected = [(0.0, 0.0), (w, 0.0), (w, round(north[0], 3)), (0.0, round(north[1], 3))]
    assert np.allclose(sorted(coast.vertices), sorted(expected), atol=1e-3, rtol=0)
    assert s.start == tuple(np.round(frame.to_metres(0.002, 0.008), 3))
    assert s.goal == tuple(np.round(frame.to_metres(0.008, 0.008), 3))
    assert s.safety_radius == 2.0
    assert s.map_source == MapSource(crs=frame.crs, bbox=BBOX, data="coast.geojson (layer coast)",
                                     simplify_tolerance=1.0, licence="test data, CC0")
    text = out.read_text()
    assert text.startswith("# made by: python -m usv_torchrl.scenario from-chart --bbox 0 0 0.01 0.01 "
                           "--start=0.002,0.008 --goal=0.008,0.008 --source coast.geojson --safety-radius 2\n"
                           "# land: coast.geojson (layer coast); test data, CC0\n")


def _wiggly_coast(n=400, amplitude=2e-6):
    """A coast along lat 0.003 with a sine wiggle of ``amplitude`` degrees (about 0.22 m): n vertices."""
    lon = np.linspace(-0.001, 0.011, n)
    lat = 0.003 + amplitude * np.sin(lon * 2 * math.pi / 0.0004)
    return shapely.Polygon([(-0.001, -0.001), (0.011, -0.001), *zip(lon[::-1], lat[::-1])])


@pytest.mark.parametrize("tolerance", [0.1, 0.5, 1.0, 2.0])
def test_simplification_never_moves_the_coast_by_more_than_its_tolerance(tolerance):
    charts = _charts()
    frame = charts.LocalFrame(BBOX)
    true_land, obstacles = charts.crop_land(frame, [_wiggly_coast()], tolerance)
    simple = shapely.union_all([o.to_shapely() for o in obstacles])
    assert shapely.hausdorff_distance(true_land, simple, densify=0.01) <= tolerance
    n_true = shapely.get_num_coordinates(true_land)
    n_simple = sum(len(o.vertices) for o in obstacles)
    if tolerance >= 0.5:  # the 0.22 m wiggle is smoothed away: the coast becomes a few straight edges
        assert n_simple < 12 < n_true
    else:  # the wiggle stays: at least two vertices for each of its 25 periods (44.5 m) in the 1113 m crop
        assert n_simple >= 50


def test_tolerance_zero_keeps_every_vertex_and_the_default_is_half_the_safety_radius():
    charts = _charts()
    land = [_wiggly_coast()]
    frame = charts.LocalFrame(BBOX)
    true_land, obstacles = charts.crop_land(frame, land, 0.0)
    assert sum(len(o.vertices) for o in obstacles) == shapely.get_num_coordinates(true_land) - 1
    s = charts.chart_scenario(BBOX, (0.002, 0.008), (0.008, 0.008), land, safety_radius=3.0, licence=None)
    assert s.map_source.simplify_tolerance == 1.5 and s.map_source.licence is None


def test_chart_depth_areas_shallower_than_min_depth_are_obstacles(tmp_path):
    charts = _charts("geopandas", "pyogrio")
    import geopandas
    # a chart's two object classes as layers of a GeoPackage (what ogr2ogr makes of an S-57 file)
    path = tmp_path / "chart.gpkg"
    geopandas.GeoDataFrame({"OBJNAM": ["island"]}, geometry=[shapely.box(*ISLAND)], crs="EPSG:4326").to_file(
        path, layer="LNDARE", engine="pyogrio")
    shoal, deep = shapely.box(0.001, 0.001, 0.002, 0.002), shapely.box(0.008, 0.001, 0.009, 0.002)
    geopandas.GeoDataFrame({"DRVAL1": [1.5, 12.0]}, geometry=[shoal, deep], crs="EPSG:4326").to_file(
        path, layer="DEPARE", engine="pyogrio")
    land, data = charts.file_land(path)
    assert len(land) == 1 and data == "chart.gpkg (layer LNDARE)"
    land, data = charts.file_land(path, min_depth=5.0)
    assert data == "chart.gpkg (layer LNDARE + DEPARE shallower than 5 m)"
    assert sorted(g.bounds for g in land) == sorted([shapely.box(*ISLAND).bounds, shoal.bounds])
    with pytest.raises(charts.ChartError, match=r"^--min-depth: .*coast.geojson is no chart \(no LNDARE layer; "
                       r"layers: coast\)$"):
        charts.file_land(_geojson(tmp_path / "coast.geojson", [_box(*ISLAND)]), min_depth=5.0)


def _ring(lon0, lat0, lon1, lat1):
    return [(lon0, lat0), (lon1, lat0), (lon1, lat1), (lon0, lat1), (lon0, lat0)]


def _s57_chart(path):
    """A real S-57 file (GDAL's S-57 writer, ``tests/s57_writer.py``): the island as LNDARE, a shoal
    (1.5 m) and deep water (12 m) as DEPARE."""
    from s57_writer import write_chart

    return write_chart(path, [("LNDARE", _ring(*ISLAND), {}),
                              ("DEPARE", _ring(0.001, 0.001, 0.002, 0.002), {"DRVAL1": 1.5, "DRVAL2": 5.0}),
                              ("DEPARE", _ring(0.008, 0.001, 0.009, 0.002), {"DRVAL1": 12.0, "DRVAL2": 20.0})])


def test_a_real_s57_chart_gives_its_land_and_shallow_depth_areas(tmp_path):
    charts = _charts("geopandas", "pyogrio")
    import pyogrio
    path = _s57_chart(tmp_path / "US5TEST1.000")
    layers = {str(name) for name, _ in pyogrio.list_layers(path)}
    assert {"LNDARE", "DEPARE"} <= layers and pyogrio.read_info(path, layer="LNDARE")["driver"] == "S57"
    (island,), data = charts.file_land(path)
    assert data == "US5TEST1.000 (layer LNDARE)"
    # S-57 stores degrees as integers of 1e-7 (COMF): the corners come back within that
    assert np.allclose(island.bounds, ISLAND, atol=1e-7, rtol=0) and island.area == pytest.approx(4e-6, rel=1e-4)
    land, data = charts.file_land(path, min_depth=5.0)
    assert data == "US5TEST1.000 (layer LNDARE + DEPARE shallower than 5 m)"
    assert sorted(np.round(g.bounds, 6).tolist() for g in land) == [[0.001, 0.001, 0.002, 0.002], list(ISLAND)]
    assert len(charts.file_land(path, min_depth=20.0)[0]) == 3  # the 12 m area too


def test_from_chart_on_a_real_s57_chart_with_min_depth(tmp_path):
    charts = _charts("geopandas", "pyogrio")
    from usv_torchrl.scenario.__main__ import main

    src = _s57_chart(tmp_path / "US5TEST1.000")
    out = tmp_path / "chart.yaml"
    assert main(["from-chart", "--bbox", *map(str, BBOX), "--start", "0.002,0.008", "--goal", "0.008,0.008",
                 "--source", str(src), "--min-depth", "5", "--licence", "test data, CC0", "-o", str(out)]) == 0
    s = Scenario.from_yaml(out)
    frame = charts.LocalFrame(BBOX)
    assert len(s.obstacles) == 2
    for obstacle, box in zip(sorted(s.obstacles, key=lambda o: min(v[0] for v in o.vertices)),
                             [(0.001, 0.001, 0.002, 0.002), ISLAND]):
        x, y = frame.to_metres([box[0], box[2]], [box[1], box[3]])
        xs, ys = zip(*obstacle.vertices)
        assert np.allclose([min(xs), max(xs), min(ys), max(ys)], [x[0], x[1], y[0], y[1]], atol=0.02, rtol=0)
    assert s.map_source.data == "US5TEST1.000 (layer LNDARE + DEPARE shallower than 5 m)"
    assert "--source US5TEST1.000 --min-depth 5" in out.read_text().splitlines()[0]


def test_an_offshore_s57_cell_without_land_gives_its_shallow_areas_or_a_one_line_error(tmp_path):
    charts = _charts("geopandas", "pyogrio")
    import pyogrio
    from s57_writer import write_chart

    # GDAL makes a layer per object class present: this cell has DSID (no geometry) and DEPARE only
    path = write_chart(tmp_path / "US3SEA01.000", [
        ("DEPARE", _ring(0.001, 0.001, 0.002, 0.002), {"DRVAL1": 1.5}),
        ("DEPARE", _ring(0.008, 0.001, 0.009, 0.002), {"DRVAL1": 30.0})])
    assert {str(n) for n, _ in pyogrio.list_layers(path)} == {"DSID", "DEPARE"}
    with pytest.raises(charts.ChartError) as info:
        charts.file_land(path)
    assert str(info.value) == (f"--source {path}: holds no land features (no polygon in layer LNDARE; "
                               "--min-depth D adds its DEPARE areas shallower than D m)")
    (shoal,), data = charts.file_land(path, min_depth=5.0)
    assert np.allclose(shoal.bounds, (0.001, 0.001, 0.002, 0.002), atol=1e-7, rtol=0)
    assert data == "US3SEA01.000 (layer LNDARE + DEPARE shallower than 5 m)"
    with pytest.raises(charts.ChartError, match=r"holds no land features \(no polygon in layer LNDARE \+ DEPARE "
                       r"shallower than 1 m\)$"):
        charts.file_land(path, min_depth=1.0)


def test_layers_without_geometries_are_skipped(tmp_path):
    charts = _charts("geopandas", "pyogrio")
    import geopandas
    import pandas
    import pyogrio

    path = tmp_path / "mixed.gpkg"
    geopandas.GeoDataFrame(geometry=[shapely.box(*ISLAND)], crs="EPSG:4326").to_file(
        path, layer="island", engine="pyogrio")
    pyogrio.write_dataframe(pandas.DataFrame({"note": ["an attribute table"]}), path, layer="notes")
    (island,), data = charts.file_land(path)
    assert np.allclose(island.bounds, ISLAND) and data == "mixed.gpkg (layer island)"


def test_a_projected_file_is_read_in_its_crs(tmp_path):
    charts = _charts("geopandas", "pyogrio")
    import geopandas
    # the island in UTM zone 31N metres: read back in degrees
    island = geopandas.GeoSeries([shapely.box(*ISLAND)], crs="EPSG:4326").to_crs("EPSG:32631")
    path = tmp_path / "utm.gpkg"
    geopandas.GeoDataFrame(geometry=island).to_file(path, engine="pyogrio")
    (poly,), _ = charts.file_land(path)
    assert np.allclose(poly.bounds, ISLAND, atol=1e-9)


# ----------------------------------------------------------------------------------------------
# errors
# ----------------------------------------------------------------------------------------------


def _error(charts, *args, **kw) -> str:
    with pytest.raises(charts.ChartError) as info:
        charts.chart_scenario(*args, **kw)
    return str(info.value)


def test_errors_name_the_argument():
    charts = _charts()
    lake = shapely.box(*LAKE).exterior.coords
    land = [shapely.Polygon(shapely.box(*ISLAND).exterior.coords, [lake]), shapely.box(*COAST)]
    assert _error(charts, BBOX, (0.0042, 0.0042), (0.008, 0.008), land) == (
        "--start 0.0042,0.0042: lies on land (or in water that land encloses, e.g. a lake)")
    assert _error(charts, BBOX, (0.005, 0.005), (0.008, 0.008), land) == (  # in the island's lake
        "--start 0.005,0.005: lies on land (or in water that land encloses, e.g. a lake)")
    assert _error(charts, BBOX, (0.008, 0.008), (0.005, 0.001), land) == (
        "--goal 0.005,0.001: lies on land (or in water that land encloses, e.g. a lake)")
    assert _error(charts, BBOX, (0.008, 0.008), (0.02, 0.008), land).startswith(
        "--goal 0.02,0.008: lies outside the crop (x 2226.")
    # within the safety radius of the coast: the schema's reason, under the argument's name
    msg = _error(charts, BBOX, (0.00401, 0.0060001), (0.008, 0.008), land, safety_radius=5.0)
    assert re.fullmatch(r"--start 0.00401,0.0060001: \(446\.391, 663\.457\) lies inside \(or on the edge of\) "
                        r"obstacles\[\d\] \(polygon\) inflated by safety_radius 5 \(closer to the coast than the "
                        r"safety radius 5 m\)", msg), msg
    all_land = [shapely.box(-1, -1, 1, 1)]
    assert _error(charts, BBOX, (0.002, 0.008), (0.008, 0.008), all_land) == (
        "--bbox 0 0 0.01 0.01: holds no water (all land)")
    wall = [shapely.box(0.0049, -1, 0.0051, 1)]  # a causeway from south to north
    assert _error(charts, BBOX, (0.002, 0.008), (0.008, 0.008), wall) == (
        "--start 0.002,0.008 and --goal 0.008,0.008: no water path between them in the crop (land, grown by the "
        "safety radius 2 m, cuts them apart)")
    assert _error(charts, BBOX, (0.002, 0.008), (0.008, 0.008), land, simplify_tolerance=2.5) == (
        "--simplify 2.5: must be within [0, safety radius 2] m, so that the grown obstacles still hold the real land")
    assert _error(charts, (0.0, 0.0, 0.1, 0.1), (0.002, 0.008), (0.008, 0.008), land) == (
        "--bbox 0 0 0.1 0.1: the crop is 11132 x 11057 m, beyond the simulator's precision (at most 8192 m a side)")
    assert _error(charts, (0.01, 0.0, 0.0, 0.01), (0.002, 0.008), (0.008, 0.008), land).startswith(
        "--bbox 0.01 0 0 0.01: must be LON_MIN LAT_MIN LON_MAX LAT_MAX with min < max")
    with pytest.raises(charts.ChartError, match=r"^--start 10\.4;63: must be LON,LAT \(two numbers, degrees\)$"):
        charts.parse_lonlat("10.4;63", "--start")


def test_file_errors_name_the_file(tmp_path, capsys):
    charts = _charts("geopandas", "pyogrio")
    from usv_torchrl.scenario.__main__ import main

    missing = tmp_path / "nope.geojson"
    with pytest.raises(charts.ChartError, match=rf"^--source {re.escape(str(missing))}: no such file$"):
        charts.file_land(missing)
    lines = _geojson(tmp_path / "lines.geojson", [{"type": "LineString", "coordinates": [[0, 0], [1, 1]]}])
    with pytest.raises(charts.ChartError, match=rf"^--source {re.escape(str(lines))}: holds no land features "
                       r"\(no polygon in layer lines\)$"):
        charts.file_land(lines)
    garbage = tmp_path / "garbage.geojson"
    garbage.write_text("not json")
    with pytest.raises(charts.ChartError, match=rf"^--source {re.escape(str(garbage))}: cannot read it"):
        charts.file_land(garbage)
    # through the CLI: one line on stderr, status 1, nothing written
    out = tmp_path / "x.yaml"
    with pytest.raises(SystemExit) as info:
        main(["from-chart", "--bbox", *map(str, BBOX), "--start", "0.002,0.008", "--goal", "0.008,0.008",
              "--source", str(missing), "-o", str(out)])
    assert info.value.code == 1 and not out.exists()
    assert capsys.readouterr().err == f"usv_torchrl.scenario: error: --source {missing}: no such file\n"
    with pytest.raises(SystemExit):
        main(["from-chart", "--bbox", *map(str, BBOX), "--start", "0.002,0.008", "--goal", "0.008,0.008",
              "--min-depth", "5", "-o", str(out)])
    assert capsys.readouterr().err == ("usv_torchrl.scenario: error: --min-depth: needs --source (an S-57 chart "
                                       "with DEPARE depth areas)\n")


def _land_blob() -> tuple[shapely.MultiPolygon, list]:
    holes = [[(1, 1), (2, 1), (2, 2)], [(3, 3), (3.5, 3), (3.5, 3.5)]]
    holed = shapely.Polygon([(0, 0), (4, 0), (4, 4), (0, 4)], holes)
    parts = [holed, shapely.box(10, 10, 11, 12), shapely.Polygon([(20, 0), (21, 0), (20.5, 1)])]
    return shapely.MultiPolygon(parts), parts


@pytest.mark.parametrize("encoding", [{}, {"byte_order": 0}, {"include_srid": True}])
def test_the_osm_cache_splits_a_multipolygon_blob_into_each_polygons_own_wkb(encoding):
    charts = _charts()
    multi, parts = _land_blob()
    if encoding.get("include_srid"):
        multi = shapely.set_srid(multi, 4326)
    split = charts._split_multipolygon_wkb(shapely.to_wkb(multi, **encoding), np.array(parts))
    # sliced in place (little-endian ISO WKB) or re-encoded (any other layout): the same bytes
    pieces = [split["wkb"][a:b].tobytes() for a, b in zip(split["offsets"][:-1], split["offsets"][1:])]
    assert pieces == [shapely.to_wkb(g) for g in parts]
    assert split["offsets"][-1] == len(split["wkb"]) and len(split["offsets"]) == 4


def test_osm_land_reads_the_polygons_that_meet_the_crop_from_a_fresh_cache(tmp_path, monkeypatch):
    import sys
    import types

    charts = _charts("roaring_landmask")
    multi, parts = _land_blob()
    fake = types.SimpleNamespace(Shapes=types.SimpleNamespace(wkb=lambda provider: shapely.to_wkb(multi)),
                                 LandmaskProvider=types.SimpleNamespace(Osm="osm"))
    monkeypatch.setitem(sys.modules, "roaring_landmask", fake)
    land = charts.osm_land((3.5, 3.5, 10.5, 10.5), cache=tmp_path)  # meets the holed square and the box
    assert [shapely.equals_exact(a, b, 0) for a, b in zip(land, parts[:2])] == [True, True] and len(land) == 2
    assert charts.osm_land((19, -1, 19.9, 2), cache=tmp_path) == []  # between the box and the triangle
    (root,) = tmp_path.iterdir()
    assert root.name.startswith("osm_land-") and sorted(f.name for f in root.iterdir()) == [
        "bounds.npy", "offsets.npy", "wkb.npy"]


def test_osm_land_of_trondheim_harbour(tmp_path):
    charts = _charts("roaring_landmask")
    # the crop the issue measured: 7 polygons, 130 vertices (built once into the user's cache)
    land = charts.osm_land((10.30, 63.42, 10.45, 63.47))
    clipped = [g for g in shapely.intersection(land, shapely.box(10.30, 63.42, 10.45, 63.47)) if not g.is_empty]
    assert len(clipped) == 7 and sum(shapely.get_num_coordinates(g) for g in clipped) == 130
    bbox = (10.37, 63.425, 10.42, 63.45)
    s = charts.chart_scenario(bbox, (10.372, 63.434), (10.4085, 63.442), name="trondheim")
    assert s.map_source.data.startswith("OpenStreetMap land polygons (roaring-landmask ")
    assert s.map_source.licence == OSM and s.n_obstacles >= 3
    assert _error(charts, bbox, (10.39, 63.43), (10.4085, 63.442)) == (
        "--start 10.39,63.43: lies on land (or in water that land encloses, e.g. a lake)")


# ----------------------------------------------------------------------------------------------
# the source: section (core install)
# ----------------------------------------------------------------------------------------------

SOURCE = {"crs": "+proj=tmerc +lat_0=0 +lon_0=0 +k=1 +x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs",
          "bbox": [0.0, 0.0, 0.01, 0.01], "data": "coast.geojson", "licence": OSM, "simplify_tolerance": 0.5}


def _chart_map(**source):
    return {"size": [20, 20], "start": [1, 1], "goal": [19, 19], "safety_radius": 1.0,
            "obstacles": [{"polygon": [[5, 5], [8, 5], [8, 9]]}], "source": dict(SOURCE, **source)}


def test_source_round_trips_through_yaml(tmp_path):
    s = Scenario.from_dict(_chart_map())
    assert s.map_source == MapSource(crs=SOURCE["crs"], bbox=(0.0, 0.0, 0.01, 0.01), data="coast.geojson",
                                     simplify_tolerance=0.5, licence=OSM)
    assert Scenario.from_yaml(s.to_yaml(tmp_path / "m.yaml")) == s
    assert yaml.safe_load((tmp_path / "m.yaml").read_text())["source"] == SOURCE
    assert "source" not in Scenario.from_yaml(conf_dir() / "scenario" / "paper_20x20.yaml").to_dict()
    assert Scenario.from_dict({k: v for k, v in _chart_map().items() if k != "source"}).map_source is None


def test_source_is_strict():
    assert scenario_error(_chart_map(licence=None) | {"source": {**SOURCE, "licence": 3}}) == (
        "maps/test.yaml: source.licence: must be a non-empty string, got int 3")
    assert scenario_error(_chart_map(crs_="x")) == (
        "maps/test.yaml: source.crs_: unknown key 'crs_' (allowed: crs, bbox, data, licence, simplify_tolerance); "
        "did you mean 'crs'?")
    no_crs = _chart_map()
    del no_crs["source"]["crs"]
    assert scenario_error(no_crs) == "maps/test.yaml: source: missing required key 'crs'"
    assert scenario_error(_chart_map(simplify_tolerance=1.5)) == (
        "maps/test.yaml: source.simplify_tolerance: 1.5 m is larger than safety_radius 1 m: the simplified coast "
        "may lie that far inside the real one, so the clearance would not cover the real land")
    assert scenario_error(_chart_map(bbox=[0, 0, 0.01])) == (
        "maps/test.yaml: source.bbox: must be a list [lon_min, lat_min, lon_max, lat_max], got [0, 0, 0.01]")
    assert scenario_error(_chart_map(bbox=[0, 95, 0.01, 96])) == (
        "maps/test.yaml: source.bbox[1]: must be within [-90, 90] degrees, got 95.0")
    assert scenario_error(_chart_map(bbox=[0.01, 0, 0, 0.01])) == (
        "maps/test.yaml: source.bbox: must be [lon_min, lat_min, lon_max, lat_max] with min < max, "
        "got [0.01, 0.0, 0.0, 0.01]")
    assert scenario_error(_chart_map(simplify_tolerance=-1)) == (
        "maps/test.yaml: source.simplify_tolerance: must be >= 0, got -1")


# ----------------------------------------------------------------------------------------------
# the real-waters suite (core install)
# ----------------------------------------------------------------------------------------------


def test_the_real_waters_suite_loads_and_detours():
    from usv_torchrl.evaluation.suite import load_scenario_dir
    from usv_torchrl.planning.shortest_path import shortest_path

    scenarios = load_scenario_dir(SUITE)
    crops: dict[str, list[Scenario]] = {}
    for s in scenarios:
        crops.setdefault(s.name.rsplit("_", 1)[0], []).append(s)
    assert len(crops) >= 10
    assert all(2 <= len(v) <= 3 for v in crops.values()), {k: len(v) for k, v in crops.items()}
    for path in SUITE.glob("*.yaml"):
        assert path.stat().st_size < 16_000, path
        assert f"OpenStreetMap land polygons (roaring-landmask 0.11.0); {OSM}" in path.read_text(), path
    for name, maps in crops.items():
        bboxes = {s.map_source.bbox for s in maps}
        assert len(bboxes) == 1 and all(s.map_source.licence == OSM for s in maps), name
        for s in maps:
            assert s.size[0] <= 2100 and s.size[1] <= 2100, s.name
            assert s.safety_radius == 2.0 and s.map_source.simplify_tolerance == 1.0
            length, _ = shortest_path(s)
            assert 1.1 <= length / s.straight_line_length <= 3.0 and 500 <= length <= 2000, s.name
    config = yaml.safe_load((conf_dir() / "suite" / "real_waters.yaml").read_text())
    assert config["name"] == "real_waters" and config["files"] == "suites/real_waters"
    assert (conf_dir() / "suite" / "real_waters.yaml").read_text().startswith("# @package suite\n")


# ----------------------------------------------------------------------------------------------
# figures
# ----------------------------------------------------------------------------------------------


def test_chart_maps_are_drawn_with_longitude_and_latitude_ticks():
    charts = _charts()
    from matplotlib.figure import Figure

    from usv_torchrl.scenario.render import draw_scenario

    s = charts.chart_scenario(BBOX, (0.002, 0.008), (0.008, 0.008), [shapely.box(*ISLAND)])
    frame = charts.LocalFrame(BBOX)
    ax = Figure().add_subplot()
    draw_scenario(ax, s, show_reference=False)
    xs = [t.get_text() for t in ax.get_xticklabels()]
    ys = [t.get_text() for t in ax.get_yticklabels()]
    assert xs == ["0.000°E", "0.002°E", "0.004°E", "0.006°E", "0.008°E", "0.010°E"]
    assert ys == ["0.000°N", "0.002°N", "0.004°N", "0.006°N", "0.008°N", "0.010°N"]  # the edges included
    x_expected = frame.to_metres([0.0, 0.002, 0.004, 0.006, 0.008, 0.01], [0.0] * 6)[0]
    assert np.allclose(ax.get_xticks(), x_expected)
    assert ax.get_xlabel() == "longitude (south edge)" and ax.get_ylabel() == "latitude (west edge)"
    assert [t.get_text() for t in ax.texts] == [f"data: {OSM}"]  # the attribution ODbL asks for
    small = Figure(figsize=(1.3, 1.3)).add_subplot()  # a contact sheet's panel: no room for it
    draw_scenario(small, s, show_reference=False)
    assert list(small.texts) == []
    plain = Figure().add_subplot()
    draw_scenario(plain, Scenario(size=(20, 20), start=(1, 1), goal=(19, 19), obstacles=(Polygon(
        vertices=((5, 5), (8, 5), (8, 9))),)), show_reference=False)
    assert plain.get_xlabel() == "x [m]"


def test_a_plan_over_a_chart_map_keeps_the_lon_lat_axes(tmp_path, monkeypatch):
    charts = _charts()
    from matplotlib.figure import Figure

    from usv_torchrl.plotting import figures

    s = charts.chart_scenario(BBOX, (0.002, 0.008), (0.008, 0.008), [shapely.box(*ISLAND)])
    drawn = {}
    monkeypatch.setattr(figures, "_save", lambda fig, out: drawn.setdefault("fig", fig) and out)
    figures.plot_path_on_map(s, {"plan": np.array([s.start, s.goal])}, tmp_path / "p.png", show_reference=False)
    (ax,) = drawn["fig"].axes
    assert isinstance(drawn["fig"], Figure)
    assert ax.get_xlabel() == "longitude (south edge)" and ax.get_xticklabels()[1].get_text() == "0.002°E"
