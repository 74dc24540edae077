"""Barriers: GeoJSON lines and polygons burnt into a field as impassable cells.

A barrier (a fence, a wall, a river drawn as a line, a closed area drawn as a polygon)
makes every cell it touches impassable: the cells a line passes through or touches, and
for a polygon the cells of its inside and of its outline
(``rasterio.features.rasterize(..., all_touched=True)``). The field's elevation is kept as
it is (a barrier blocks the way, it does not change the ground's slope); only the
landcover of those cells becomes a class of no friction (``None`` in the friction table,
named ``barrier``). With the corner-cutting rule of the lattice moves
(:func:`ompl_field._physics_kernel.corner_cut`) a barrier one cell wide stops every move
of every move set, also where its cells touch only at their corners.

>>> import numpy as np, ompl_field as of
>>> f = of.FieldModel.from_arrays(np.zeros((4, 4)), np.full((4, 4), 2), 10.0)
>>> line = {"type": "LineString", "coordinates": [[0.0, 35.0], [40.0, 35.0]]}
>>> g = of.with_barriers(f, [line], crs=None)     # coordinates in the field's own units
>>> g.passable.astype(int).tolist()
[[0, 0, 0, 0], [1, 1, 1, 1], [1, 1, 1, 1], [1, 1, 1, 1]]
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Optional, Sequence, Union

import numpy as np

from .errors import FieldError
from .inputs import parse_json, read_bounded
from .terrain import FieldModel

__all__ = ["BarrierError", "BARRIER_TYPES", "read_barriers", "barrier_mask", "with_barriers", "burn_barriers"]

#: The GeoJSON geometry types a barrier may be.
BARRIER_TYPES = ("LineString", "MultiLineString", "Polygon", "MultiPolygon")
#: The CRS of a GeoJSON file (RFC 7946): lon/lat.
GEOJSON_CRS = "EPSG:4326"


class BarrierError(FieldError):
    """A barrier file is not GeoJSON, has a geometry of another type than lines and
    polygons, or one that lies outside the raster."""


def read_barriers(path: Union[str, Path]) -> list[dict]:
    """The barrier geometries of a GeoJSON file (a FeatureCollection, a Feature or a bare
    geometry; GeometryCollections are opened), in RFC 7946 lon/lat. Raises
    :class:`BarrierError` naming the file and the feature at fault."""
    p = Path(path)
    try:
        raw = read_bounded(p, "barrier file", BarrierError)
    except OSError as exc:
        raise BarrierError(f"{p}: cannot read the barrier file ({exc.strerror})") from None
    try:
        data = parse_json(raw)
    except ValueError as exc:
        raise BarrierError(f"{p}: the barrier file is not GeoJSON (not valid JSON: {exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("type"), str):
        raise BarrierError(f"{p}: the barrier file is not GeoJSON (no object with a 'type')")
    if data.get("crs") is not None:
        raise BarrierError(f"{p}: barrier files are RFC 7946 GeoJSON in lon/lat; drop the 'crs' member "
                           f"({json.dumps(data['crs'])[:60]}) and give lon/lat coordinates")
    kind = data["type"]
    if kind == "FeatureCollection":
        feats = data.get("features")
        if not isinstance(feats, list):
            raise BarrierError(f"{p}: the barrier file is not GeoJSON (a FeatureCollection without a list of features)")
        items = [(f"feature {i}", f.get("geometry") if isinstance(f, dict) else None) for i, f in enumerate(feats)]
    elif kind == "Feature":
        items = [("feature 0", data.get("geometry"))]
    else:
        items = [("the geometry", data)]
    out: list[dict] = []
    for where, geom in items:
        _collect(p, where, geom, out)
    if not out:
        raise BarrierError(f"{p}: no barrier in the file (it needs LineString or Polygon geometries)")
    return out


def _collect(p: Path, where: str, geom: Any, out: list) -> None:
    if not isinstance(geom, dict) or not isinstance(geom.get("type"), str):
        raise BarrierError(f"{p}: {where} has no geometry")
    kind = geom["type"]
    if kind == "GeometryCollection":
        parts = geom.get("geometries")
        if not isinstance(parts, list):
            raise BarrierError(f"{p}: {where}: a GeometryCollection without a list of geometries")
        for j, g in enumerate(parts):
            _collect(p, f"{where} (geometry {j})", g, out)
        return
    if kind not in BARRIER_TYPES:
        raise BarrierError(f"{p}: {where} is a {kind}; a barrier must be one of {', '.join(BARRIER_TYPES)}")
    depth = {"LineString": 2, "MultiLineString": 3, "Polygon": 3, "MultiPolygon": 4}[kind]
    ok = _ragged_ok(geom.get("coordinates"), depth)
    if not ok:
        raise BarrierError(f"{p}: {where}: the {kind}'s coordinates are not a valid list of finite [x, y] positions")
    out.append({"type": kind, "coordinates": geom["coordinates"], "where": where})


def _ragged_ok(coords: Any, depth: int) -> bool:
    """Whether nested lists of ``depth`` levels end in finite [x, y(, z)] positions."""
    if depth == 1:
        try:
            v = np.asarray(coords, dtype=np.float64)
        except (TypeError, ValueError):
            return False
        return v.ndim == 1 and v.shape[0] >= 2 and bool(np.isfinite(v).all())
    return isinstance(coords, list) and len(coords) > 0 and all(_ragged_ok(c, depth - 1) for c in coords)


def barrier_mask(field: FieldModel, geometries: Sequence[dict], crs: Optional[str] = GEOJSON_CRS,
                 source: str = "barriers") -> np.ndarray:
    """The (rows, cols) bool mask of the cells the geometries touch, the geometries given
    in ``crs`` (default lon/lat; None: the field's own coordinates). A geometry that
    touches no cell of the raster is a :class:`BarrierError` (``source`` names it)."""
    from rasterio.features import rasterize

    shapes = []
    if crs is not None:
        if field.crs is None:
            raise BarrierError(f"{source}: the field {field.name} has no CRS, so lon/lat barriers cannot be placed on it")
        from rasterio.warp import transform_geom

        for g in geometries:
            shapes.append((transform_geom(crs, field.crs, {"type": g["type"], "coordinates": g["coordinates"]}), g))
    else:
        shapes = [({"type": g["type"], "coordinates": g["coordinates"]}, g) for g in geometries]
    mask = np.zeros(field.shape, dtype=bool)
    for geom, g in shapes:
        one = rasterize([(geom, 1)], out_shape=field.shape, transform=field.transform, fill=0, all_touched=True,
                        dtype="uint8").astype(bool)
        if not one.any():
            raise BarrierError(f"{source}: {g.get('where', 'a geometry')} ({g['type']}) lies outside the raster "
                               f"(bounds {', '.join(f'{v:.1f}' for v in field.bounds)} in the working CRS)")
        mask |= one
    return mask


def with_barriers(field: FieldModel, geometries: Sequence[dict], crs: Optional[str] = GEOJSON_CRS,
                  source: str = "barriers") -> FieldModel:
    """A new field: ``field`` with every cell the barrier geometries touch impassable
    (:func:`barrier_mask`; GeoJSON geometry dicts of :data:`BARRIER_TYPES`)."""
    return _burnt(field, barrier_mask(field, geometries, crs, source))


def burn_barriers(field: FieldModel, path: Union[str, Path]) -> FieldModel:
    """:func:`with_barriers` of the barrier file ``path`` (:func:`read_barriers`)."""
    return with_barriers(field, read_barriers(path), GEOJSON_CRS, str(path))


def _burnt(field: FieldModel, mask: np.ndarray) -> FieldModel:
    """``field`` with the cells of ``mask`` on a new impassable landcover class."""
    table = dict(field.friction_table)
    codes = [int(c) for c in field.class_codes] + list(table)
    if field.landcover_nodata is not None:
        codes.append(int(field.landcover_nodata))
    code = max(codes) + 1
    lc = np.array(field.landcover)
    lc[mask] = code
    table[code] = None
    names = dict(field.class_names)
    names[code] = "barrier"
    out = FieldModel(field.elevation, lc, table, field.cell_size, field.transform, field.crs, class_names=names,
                     name=field.name, landcover_nodata=field.landcover_nodata,
                     landcover_name=getattr(field, "landcover_name", None), source_crs=field.source_crs)
    for attr in ("source_bounds", "vertical_units"):
        if hasattr(field, attr):
            setattr(out, attr, getattr(field, attr))
    return out
