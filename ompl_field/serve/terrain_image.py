"""The web map's background: the field's hillshade under its landcover colours, as a PNG
in Web Mercator (EPSG:3857, the map's own projection), with its corners in lon/lat, so
that the page lays it out with no tile service and the routes' lon/lat line up with it.

The image is drawn from :func:`ompl_field.maps.display_grid` (at most
:data:`ompl_field.maps.MAP_SAMPLES` samples a side, so its memory and time are bounded
whatever the raster's size) and reprojected with nearest-neighbour resampling;
cells outside the field are transparent.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

__all__ = ["terrain_png", "class_legend"]

#: a class with no colour of its own, and an impassable class without one
_OTHER = "#9467bd"
_IMPASSABLE = "#4a6fa5"


def _rgb(hex_colour: str) -> np.ndarray:
    h = hex_colour.lstrip("#")
    return np.array([int(h[i:i + 2], 16) for i in (0, 2, 4)], dtype=np.float64)


def class_legend(field: Any) -> list[dict[str, Any]]:
    """``[{code, name, colour, passable}]`` of the field's landcover classes."""
    from ..maps import CLASS_COLOURS

    out = []
    for code in sorted(field.friction_table):
        name = field.class_names.get(code, str(code))
        passable = field.friction_table.get(code) is not None
        colour = CLASS_COLOURS.get(name) or (_OTHER if passable else _IMPASSABLE)
        out.append({"code": int(code), "name": name, "colour": colour, "passable": passable})
    return out


def terrain_png(field: Any) -> tuple[bytes, list[list[float]]]:
    """The PNG bytes and its bounds ``[[south, west], [north, east]]`` (degrees)."""
    import matplotlib

    matplotlib.use("Agg")
    from affine import Affine
    from matplotlib.colors import LightSource
    from matplotlib.image import imsave
    from rasterio.warp import Resampling, calculate_default_transform, reproject, transform

    from ..maps import display_grid

    z, lc, k, (left, right, bottom, top) = display_grid(field)
    nodata = ~np.isfinite(z)
    zf = np.where(nodata, np.nanmean(z) if not nodata.all() else 0.0, z).astype(np.float64)
    hs = LightSource(azdeg=315, altdeg=45).hillshade(zf, dx=field.cell_size * k, dy=field.cell_size * k)
    colour = np.full(z.shape + (3,), 200.0)
    for entry in class_legend(field):
        colour[lc == entry["code"]] = _rgb(entry["colour"])
    shade = (0.35 + 0.65 * hs)[..., None]
    rgb = np.clip(colour * 0.55 * shade + 255.0 * hs[..., None] * 0.45 * shade, 0, 255)
    rgba = np.concatenate([rgb, np.where(nodata, 0.0, 255.0)[..., None]], axis=2).astype(np.uint8)
    src = np.ascontiguousarray(np.moveaxis(rgba, 2, 0))
    h, w = z.shape
    src_transform = Affine(field.cell_size * k, 0.0, left, 0.0, -field.cell_size * k, top)
    dst_t, dw, dh = calculate_default_transform(field.crs, "EPSG:3857", w, h, left, bottom, right, top)
    dst = np.zeros((4, dh, dw), dtype=np.uint8)
    reproject(src, dst, src_transform=src_transform, src_crs=field.crs, dst_transform=dst_t, dst_crs="EPSG:3857",
              resampling=Resampling.nearest, src_nodata=None, dst_nodata=0)
    x0, y0 = dst_t.c, dst_t.f
    x1, y1 = x0 + dst_t.a * dw, y0 + dst_t.e * dh
    lon, lat = transform("EPSG:3857", "EPSG:4326", [x0, x1], [y1, y0])
    buf = io.BytesIO()
    imsave(buf, np.moveaxis(dst, 0, 2), format="png")
    return buf.getvalue(), [[float(lat[0]), float(lon[0])], [float(lat[1]), float(lon[1])]]
