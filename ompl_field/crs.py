"""Coordinate reference systems: a field's working CRS, and points given in another CRS.

A field is planned on in a metric *working* CRS (``field.crs``): the DEM's own CRS when it
is projected, else the UTM zone of the DEM's centre, chosen from the EPSG database
through pyproj. Points may be given in any CRS (``crs=`` in Python, ``--crs`` on the
command line) and are transformed with pyproj, always in (x, y) = (easting, northing) or
(lon, lat) order, whatever the CRS's declared axis order (as GIS tools and RFC 7946 do).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Optional, Sequence

from .errors import FieldError

if TYPE_CHECKING:
    from rasterio.crs import CRS

__all__ = ["utm_crs_for", "as_crs", "crs_label", "field_crs_label", "to_working", "from_working", "bounds_in",
           "format_xy", "format_bounds"]


def _utm_zone_exception(lon: float, lat: float) -> Optional[int]:
    """The UTM grid's two irregular areas (south-west Norway, Svalbard), whose zones the
    EPSG areas of use (plain 6-degree boxes) do not record."""
    if 56.0 <= lat < 64.0 and 3.0 <= lon < 12.0:
        return 32
    if 72.0 <= lat < 84.0 and 0.0 <= lon < 42.0:
        return 31 if lon < 9.0 else 33 if lon < 21.0 else 35 if lon < 33.0 else 37
    return None


def utm_crs_for(lon: float, lat: float) -> "CRS":
    """The WGS 84 UTM zone (a rasterio CRS) of a point in lon/lat: the zone of the EPSG
    database whose area of use contains it (on a zone border, the zone whose central
    meridian is nearer), with the Norway and Svalbard exceptions of the UTM grid."""
    from pyproj.aoi import AreaOfInterest
    from pyproj.database import query_utm_crs_info
    from rasterio.crs import CRS

    if not (math.isfinite(lon) and math.isfinite(lat) and -80.0 <= lat <= 84.0):
        raise FieldError(f"no UTM zone for lon {lon:g}, lat {lat:g} (UTM covers 80S to 84N)")
    lon = (lon + 180.0) % 360.0 - 180.0
    zone = _utm_zone_exception(lon, lat)
    if zone is not None:
        return CRS.from_epsg((32600 if lat >= 0 else 32700) + zone)
    found = query_utm_crs_info(datum_name="WGS 84", area_of_interest=AreaOfInterest(lon, lat, lon, lat))
    north = [i for i in found if i.code.startswith("326" if lat >= 0 else "327")] or found
    if not north:  # pragma: no cover - the database covers every lon/lat in range
        z = int(math.floor((lon + 180.0) / 6.0)) % 60 + 1
        return CRS.from_epsg((32600 if lat >= 0 else 32700) + z)
    def off(i: Any) -> float:
        a = i.area_of_use
        return abs((a.west + a.east) / 2 - lon) if a is not None else math.inf

    best = min(north, key=off)
    return CRS.from_epsg(int(best.code))


def as_crs(crs: Any, what: str = "crs") -> Any:
    """``crs`` (an EPSG code, ``"EPSG:4326"``, WKT, a PROJ string, a rasterio or pyproj CRS)
    as a rasterio CRS; FieldError naming ``what`` when it is not one."""
    if crs is None:  # before rasterio is imported: the working CRS's points need none
        return None
    from rasterio.crs import CRS
    from rasterio.errors import CRSError

    if isinstance(crs, CRS):
        return crs
    try:
        if hasattr(crs, "to_wkt"):  # a pyproj CRS
            return CRS.from_wkt(crs.to_wkt())
        return CRS.from_user_input(crs)
    except (CRSError, ValueError, TypeError):
        raise FieldError(f"{what} must name a coordinate reference system (e.g. EPSG:4326), got {crs!r}") from None


def crs_label(crs: Any) -> Optional[str]:
    """``"EPSG:32616"`` where the CRS has an EPSG code, else its PROJ/WKT text; None for None."""
    if crs is None:
        return None
    crs = as_crs(crs)
    code = crs.to_epsg()
    return f"EPSG:{code}" if code else crs.to_string()


def field_crs_label(field: Any, which: str = "crs") -> Optional[str]:
    """:func:`crs_label` of ``field.crs`` (``which="source_crs"``: of ``field.source_crs``);
    a FieldModel gives the label it keeps, so that a field read back from the demo cache
    names its CRS without making it (and importing rasterio)."""
    kept = getattr(field, "_crs_label", None)
    return kept(which) if kept is not None else crs_label(getattr(field, which))


def _transformer(src: Any, dst: Any) -> Any:
    from pyproj import Transformer

    return Transformer.from_crs(as_crs(src).to_wkt(), as_crs(dst).to_wkt(), always_xy=True)


def _check_field_crs(field: Any) -> None:
    if field.crs is None:
        raise FieldError(f"{field.name}: the field has no CRS, so points in another CRS cannot be placed on it")


def to_working(field: Any, xy: Sequence[float], crs: Any) -> tuple:
    """``xy`` (x, y[, yaw]) given in ``crs`` as coordinates of ``field.crs`` (unchanged when
    ``crs`` is None or the working CRS; a yaw is kept as given)."""
    if crs is None:
        return tuple(xy)
    crs = as_crs(crs)
    _check_field_crs(field)
    if crs == field.crs:
        return tuple(xy)
    x, y = _transformer(crs, field.crs).transform(float(xy[0]), float(xy[1]))
    return (float(x), float(y), *tuple(xy)[2:])


def from_working(field: Any, xy: Sequence[float], crs: Any) -> tuple:
    """The inverse of :func:`to_working`."""
    if crs is None or as_crs(crs) == field.crs:
        return tuple(xy)
    _check_field_crs(field)
    x, y = _transformer(field.crs, crs).transform(float(xy[0]), float(xy[1]))
    return float(x), float(y)


def bounds_in(field: Any, crs: Any) -> tuple[float, float, float, float]:
    """The field's (left, bottom, right, top) in ``crs`` (the box around the densified
    edges of the working-CRS bounds)."""
    if crs is None or as_crs(crs) == field.crs:
        return field.bounds
    _check_field_crs(field)
    from rasterio.warp import transform_bounds

    left, bottom, right, top = transform_bounds(field.crs, as_crs(crs), *field.bounds, densify_pts=21)
    return float(left), float(bottom), float(right), float(top)


def format_xy(x: float, y: float, crs: Any = None) -> str:
    """``"x, y"`` in full for messages: 6 decimals in a geographic CRS (about 0.1 m), 1 in
    metres (``crs`` None: map units, metres)."""
    geographic = crs is not None and bool(getattr(as_crs(crs), "is_geographic", False))
    d = 6 if geographic else 1
    return f"{x:.{d}f}, {y:.{d}f}"


def format_bounds(bounds: Sequence[float], crs: Any = None) -> str:
    """``"x [left, right], y [bottom, top]"`` of ``(left, bottom, right, top)`` (``lon``,
    ``lat`` in a geographic CRS), with the decimals of :func:`format_xy`."""
    left, bottom, right, top = bounds
    geographic = crs is not None and bool(getattr(as_crs(crs), "is_geographic", False))
    d, a, b = (6, "lon", "lat") if geographic else (1, "x", "y")
    return f"{a} [{left:.{d}f}, {right:.{d}f}], {b} [{bottom:.{d}f}, {top:.{d}f}]"

