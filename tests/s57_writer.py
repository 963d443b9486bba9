"""Real S-57 files for the chart tests, written by GDAL's own S-57 writer.

pyogrio's ``write`` cannot make an S-57 file: the driver has no ``CreateLayer`` (an S-57 dataset is
created with a layer per object class already in it, and primitives linked to features by record
ids). So the GDAL library that pyogrio loads is called through ``ctypes``, as ``ogr2ogr -f S57``
would: each area is a connected node, one closed edge starting and ending at it, and a feature
record of its object class (``LNDARE``, ``DEPARE``, ...) pointing at the edge. GDAL's S-57 reader
then assembles the polygon from the edge, as it does for a chart from a hydrographic office.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import glob
import os
from pathlib import Path
from typing import Sequence

#: S-57 object class codes (OBJL) of the IHO object catalogue, and the record names of primitives.
OBJL = {"DEPARE": 42, "LNDARE": 71}
RCNM_CONNECTED_NODE, RCNM_EDGE = 120, 130

_VP = ctypes.c_void_p
_SIGNATURES = {
    "GDALAllRegister": (None, []),
    "GDALGetDriverByName": (_VP, [ctypes.c_char_p]),
    "GDALCreate": (_VP, [_VP, ctypes.c_char_p, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_int, _VP]),
    "GDALDatasetGetLayerByName": (_VP, [_VP, ctypes.c_char_p]),
    "GDALClose": (ctypes.c_int, [_VP]),
    "OGR_L_GetLayerDefn": (_VP, [_VP]),
    "OGR_L_CreateFeature": (ctypes.c_int, [_VP, _VP]),
    "OGR_F_Create": (_VP, [_VP]),
    "OGR_F_Destroy": (None, [_VP]),
    "OGR_F_GetFieldIndex": (ctypes.c_int, [_VP, ctypes.c_char_p]),
    "OGR_F_SetFieldInteger": (None, [_VP, ctypes.c_int, ctypes.c_int]),
    "OGR_F_SetFieldDouble": (None, [_VP, ctypes.c_int, ctypes.c_double]),
    "OGR_F_SetFieldIntegerList": (None, [_VP, ctypes.c_int, ctypes.c_int, ctypes.POINTER(ctypes.c_int)]),
    "OGR_F_SetGeometry": (ctypes.c_int, [_VP, _VP]),
    "OGR_G_CreateFromWkt": (ctypes.c_int, [ctypes.POINTER(ctypes.c_char_p), _VP, ctypes.POINTER(_VP)]),
    "OGR_G_DestroyGeometry": (None, [_VP]),
    "CPLGetLastErrorMsg": (ctypes.c_char_p, []),
}


def gdal_library() -> ctypes.CDLL | None:
    """The GDAL library pyogrio runs on (its wheel's bundled copy, else the system's), or None."""
    import pyogrio

    bundled = glob.glob(os.path.join(os.path.dirname(pyogrio.__file__), os.pardir, "pyogrio.libs", "libgdal*.so*"))
    name = bundled[0] if bundled else ctypes.util.find_library("gdal")
    if name is None:
        return None
    lib = ctypes.CDLL(name)
    for fn, (restype, argtypes) in _SIGNATURES.items():
        getattr(lib, fn).restype = restype
        getattr(lib, fn).argtypes = argtypes
    lib.GDALAllRegister()
    return lib


class _Chart:
    def __init__(self, lib: ctypes.CDLL, path: Path) -> None:
        self.lib = lib
        driver = lib.GDALGetDriverByName(b"S57")
        self.ds = lib.GDALCreate(driver, str(path).encode(), 0, 0, 0, 0, None) if driver else None
        if not self.ds:
            raise RuntimeError(f"GDAL cannot create the S-57 file {path}: {self._error()}")
        self.next_id = 1

    def _error(self) -> str:
        return (self.lib.CPLGetLastErrorMsg() or b"").decode(errors="replace")

    def _feature(self, layer_name: str, fields: dict, wkt: str | None = None) -> None:
        lib = self.lib
        layer = lib.GDALDatasetGetLayerByName(self.ds, layer_name.encode())
        if not layer:
            raise RuntimeError(f"the S-57 dataset has no layer {layer_name}")
        feature = lib.OGR_F_Create(lib.OGR_L_GetLayerDefn(layer))
        try:
            for key, value in fields.items():
                i = lib.OGR_F_GetFieldIndex(feature, key.encode())
                if i < 0:
                    raise RuntimeError(f"layer {layer_name} has no field {key}")
                if isinstance(value, list):
                    lib.OGR_F_SetFieldIntegerList(feature, i, len(value), (ctypes.c_int * len(value))(*value))
                elif isinstance(value, float):
                    lib.OGR_F_SetFieldDouble(feature, i, value)
                else:
                    lib.OGR_F_SetFieldInteger(feature, i, int(value))
            if wkt is not None:
                geom, text = _VP(), ctypes.c_char_p(wkt.encode())
                if lib.OGR_G_CreateFromWkt(ctypes.byref(text), None, ctypes.byref(geom)) != 0:
                    raise RuntimeError(f"bad WKT {wkt!r}")
                lib.OGR_F_SetGeometry(feature, geom)
                lib.OGR_G_DestroyGeometry(geom)
            if lib.OGR_L_CreateFeature(layer, feature) != 0:
                raise RuntimeError(f"GDAL cannot write the {layer_name} record: {self._error()}")
        finally:
            lib.OGR_F_Destroy(feature)

    def area(self, object_class: str, ring: Sequence[tuple[float, float]], **attributes: float) -> None:
        """An area feature of ``object_class`` bounded by the closed ``ring`` (lon, lat)."""
        if tuple(ring[0]) != tuple(ring[-1]) or len(ring) < 4:
            raise ValueError("ring: a closed ring of at least 3 distinct vertices")
        node, edge, record = self.next_id, self.next_id + 1, self.next_id + 2
        self.next_id += 3
        x0, y0 = ring[0]
        self._feature("ConnectedNode", {"RCNM": RCNM_CONNECTED_NODE, "RCID": node}, f"POINT ({x0} {y0})")
        # the edge's own coordinates are its interior vertices: its two ends are the node (TOPI 1, 2)
        ends = {f"{k}_{i}": v for i, topi in ((0, 1), (1, 2)) for k, v in (
            ("NAME_RCNM", RCNM_CONNECTED_NODE), ("NAME_RCID", node), ("ORNT", 255), ("USAG", 255),
            ("TOPI", topi), ("MASK", 255))}
        inner = ", ".join(f"{x} {y}" for x, y in ring[1:-1])
        self._feature("Edge", {"RCNM": RCNM_EDGE, "RCID": edge, **ends}, f"LINESTRING ({inner})")
        # PRIM 3: area; the edge forward (ORNT 1), exterior boundary (USAG 1), shown (MASK 2)
        self._feature(object_class, {"RCID": record, "PRIM": 3, "GRUP": 1, "OBJL": OBJL[object_class],
                                     "AGEN": 550, "FIDN": record, "FIDS": 1, "NAME_RCNM": [RCNM_EDGE],
                                     "NAME_RCID": [edge], "ORNT": [1], "USAG": [1], "MASK": [2], **attributes})

    def close(self) -> None:
        self.lib.GDALClose(self.ds)


def write_chart(path: str | Path, areas: Sequence[tuple[str, Sequence[tuple[float, float]], dict]]) -> Path:
    """An S-57 file (``.000``) at ``path`` with ``areas``: (object class, closed lon/lat ring,
    attributes such as ``{"DRVAL1": 1.5}``). Raises RuntimeError where GDAL refuses."""
    lib = gdal_library()
    if lib is None:
        raise RuntimeError("no GDAL library found (pyogrio's bundled one or a system libgdal)")
    chart = _Chart(lib, Path(path))
    try:
        for object_class, ring, attributes in areas:
            chart.area(object_class, ring, **attributes)
    finally:
        chart.close()
    return Path(path)
