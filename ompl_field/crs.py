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
from .inputs import is_path_like, read_bounded

if TYPE_CHECKING:
    from rasterio.crs import CRS

__all__ = ["utm_crs_for", "as_crs", "crs_label", "field_crs_label", "to_working", "from_working", "bounds_in",
           "vertical_units", "horizontal_crs", "US_SURVEY_FOOT_M",
           "format_xy", "format_bounds"]

#: Metres in a US survey foot (exactly 1200/3937).
US_SURVEY_FOOT_M = 1200.0 / 3937.0

#: Band unit texts (GDAL's ``units`` metadata, as tools write it) of the usual vertical
#: units, as PROJ names them; any other text is looked up in PROJ's linear units.
_UNIT_ALIASES = {"m": "metre", "meter": "metre", "meters": "metre", "metre": "metre", "metres": "metre",
                 "ft": "foot", "feet": "foot", "foot": "foot", "international foot": "foot",
                 "international feet": "foot", "us-ft": "US survey foot", "ftus": "US survey foot",
                 "us_survey_foot": "US survey foot", "us survey foot": "US survey foot",
                 "us survey feet": "US survey foot", "survey foot": "US survey foot", "survey feet": "US survey foot",
                 "km": "kilometre", "cm": "centimetre", "mm": "millimetre", "dm": "decimetre"}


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
    if is_path_like(crs):  # GDAL reads a CRS from a file it names: a small regular file only
        try:
            read_bounded(crs, f"{what} file", FieldError)
        except OSError as exc:
            raise FieldError(f"{crs}: cannot read the {what} file ({exc.strerror})") from None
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


def _metres_per(unit: str, what: str) -> tuple[float, str]:
    """(metres per ``unit``, PROJ's name of it) for a linear unit named as PROJ or a band's
    ``units`` metadata names it; FieldError when it is not a known length unit."""
    from pyproj.database import get_units_map

    name = _UNIT_ALIASES.get(unit.strip().lower(), unit.strip())
    if name == "US survey foot":
        return US_SURVEY_FOOT_M, name
    linear = get_units_map(category="linear")
    found = linear.get(name) or next((u for k, u in linear.items() if k.lower() == name.lower()), None)
    if found is None:
        raise FieldError(f"{what}: the vertical unit {unit!r} is not a known length unit (metres, feet, US survey "
                         f"feet, or a linear unit PROJ names); convert the elevations to metres")
    return float(found.conv_factor), str(found.name)


def _vertical_axis_unit(crs: Any) -> Optional[str]:
    """The unit of the CRS's vertical axis (a compound CRS's vertical part, a vertical or 3-D
    CRS's height axis), None when it has none."""
    from pyproj import CRS as PCRS

    c = PCRS.from_wkt(as_crs(crs).to_wkt())
    parts = c.sub_crs_list if c.is_compound else [c]
    for part in parts:
        axes = part.axis_info
        if part.is_vertical and axes:
            return str(axes[0].unit_name)
        if len(axes) == 3:
            return str(axes[2].unit_name)
    return None


def vertical_units(crs: Any, band_unit: Optional[str], what: str) -> tuple[float, str]:
    """How a DEM's elevations convert to metres: ``(metres per unit, the unit's name)``,
    from the vertical part of its ``crs`` (e.g. EPSG:32616+6360, NAVD88 height in US
    survey feet), else from its band's ``units`` metadata (``"ft"``, ``"US survey foot"``),
    else metres. FieldError (naming ``what``) when the unit is not a length unit, or the
    CRS and the band disagree."""
    axis = _vertical_axis_unit(crs) if crs is not None else None
    band = band_unit.strip() if band_unit and band_unit.strip() else None
    if axis is None and band is None:
        return 1.0, "metre"
    factor, name = _metres_per(axis if axis is not None else str(band), what)
    if axis is not None and band is not None:
        f2, n2 = _metres_per(band, what)
        if not math.isclose(f2, factor, rel_tol=1e-6):
            raise FieldError(f"{what}: the vertical CRS says the elevations are in {name}, the band's units say "
                             f"{band!r}; fix one of them")
    return factor, name


def horizontal_crs(crs: Any) -> Any:
    """The horizontal part of a compound CRS (a rasterio CRS); any other CRS as it is."""
    from pyproj import CRS as PCRS
    from rasterio.crs import CRS

    c = PCRS.from_wkt(as_crs(crs).to_wkt())
    if not c.is_compound:
        return crs
    h = c.sub_crs_list[0]
    code = h.to_epsg()
    return CRS.from_epsg(code) if code else CRS.from_wkt(h.to_wkt())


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

