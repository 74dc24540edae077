"""Route outputs: RFC 7946 GeoJSON (lon/lat, elevation as Z), CSV of states, PNG map.

Every file is written to a temporary file beside its destination and renamed into
place, so an interrupted run never leaves a half-written output; the files of one route
set (GeoJSON, CSV, PNG) are replaced together or not at all (``output_set``).
"""

from __future__ import annotations

import csv
import math
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from numpy.typing import ArrayLike

from .outputs import Dest, atomic_write, output_set
from .errors import FieldError
from .route import Route
from .terrain import FieldModel

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["to_lonlat", "to_jsonable", "write_geojson", "write_csv", "write_png", "write_json", "save_figure",
           "route_set_paths", "write_route_set"]


def to_lonlat(field: FieldModel, xs: ArrayLike, ys: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Longitudes and latitudes (degrees, WGS 84) of map points ``xs, ys`` of the field's
    CRS; FieldError for a field without a CRS."""
    if field.crs is None:
        raise FieldError(f"{field.name}: cannot write lon/lat GeoJSON for a field without a CRS")
    from rasterio.warp import transform

    lon, lat = transform(field.crs, "EPSG:4326", np.asarray(xs, dtype=np.float64).ravel().tolist(),
                         np.asarray(ys, dtype=np.float64).ravel().tolist())
    return np.asarray(lon), np.asarray(lat)


def to_jsonable(v: Any) -> Any:
    """``v`` with numpy scalars as Python numbers, tuples as lists, keys as strings and
    non-finite floats as None (JSON has no inf or NaN)."""
    if isinstance(v, dict):
        return {str(k): to_jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [to_jsonable(x) for x in v]
    if isinstance(v, (np.floating, float)):
        return float(v) if np.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    return v


def _route_zs(field: FieldModel, r: Route) -> np.ndarray:
    """The route's vertex elevations: its own, or looked up on ``field`` for a Route made
    without them (``zs`` is optional in the constructor)."""
    return r.zs if r.zs is not None else field.elevation_at(r.xs, r.ys)


def write_json(obj: Any, dest: Dest) -> None:
    with atomic_write(dest) as tmp:
        tmp.write_text(json.dumps(to_jsonable(obj), indent=2) + "\n")


def write_geojson(field: FieldModel, routes: Sequence[tuple[str, Route]], dest: Dest) -> None:
    """One LineString feature per (name, route), properties = the route's figures."""
    feats = []
    for name, r in routes:
        lon, lat = to_lonlat(field, r.xs, r.ys)
        coords = [[round(float(a), 8), round(float(b), 8), round(float(z), 2)]
                  for a, b, z in zip(lon, lat, _route_zs(field, r))]
        feats.append({"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords},
                      "properties": {"name": name, **to_jsonable(r.stats())}})
    write_json({"type": "FeatureCollection", "features": feats}, dest)


def write_csv(field: FieldModel, routes: Sequence[tuple[str, Route]], dest: Dest) -> None:
    """Rows: route name, vertex index, x, y, lon, lat, z, landcover class."""
    with atomic_write(dest) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["route", "i", "x", "y", "lon", "lat", "z", "landcover"])
        for name, r in routes:
            lon, lat = to_lonlat(field, r.xs, r.ys) if field.crs is not None else (r.xs * np.nan, r.ys * np.nan)
            rows, cols, _ = field.cells_of(r.xs, r.ys)
            for i, (x, y, a, b, z, rr, cc) in enumerate(zip(r.xs, r.ys, lon, lat, _route_zs(field, r), rows, cols)):
                w.writerow([name, i, f"{x:.3f}", f"{y:.3f}", f"{a:.8f}", f"{b:.8f}", f"{z:.2f}",
                            field.class_name_at(rr, cc)])


_CLASS_COLOURS = {"road": "#7f7f7f", "soil": "#c8a26b", "grass": "#8fd16a", "stone": "#b0b0c8",
                  "bush": "#2f7d32", "water": "#3b7dd8"}


#: Longest side, in raster samples, of the grid a map is drawn from (the figure is about
#: 900 pixels wide: finer samples would only be averaged away by the renderer).
MAP_SAMPLES = 1000


def display_grid(field: FieldModel, max_samples: int = MAP_SAMPLES
                 ) -> tuple[np.ndarray, np.ndarray, int, tuple[float, float, float, float]]:
    """The field's elevation and landcover sampled every ``k``-th cell (views, no copies of
    the full grid), ``k`` the smallest stride that keeps both sides within ``max_samples``,
    and the extent ``(left, right, bottom, top)`` the samples cover. Memory and time of a
    map are bounded whatever the raster's size."""
    rows, cols = field.shape
    k = max(1, math.ceil(max(rows, cols) / max_samples))
    o = k // 2  # the sample at the centre of each k x k block
    z = field.elevation[o::k, o::k]
    lc = field.landcover[o::k, o::k]
    left, _, _, top = field.bounds
    s = field.cell_size
    extent = (left, left + z.shape[1] * k * s, top - z.shape[0] * k * s, top)
    return z, lc, k, extent


def write_png(field: FieldModel, routes: Sequence[tuple[str, Route]], dest: Dest, title: str = "") -> None:
    """Hillshade with translucent landcover and the routes on top, drawn from the raster
    sampled down to the figure's pixels (:func:`display_grid`); nodata cells are left blank.
    Axes in km of the field's CRS."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LightSource, ListedColormap
    from matplotlib.ticker import FuncFormatter

    dest = Path(dest)
    z, lc, k, extent = display_grid(field)
    fig, ax = plt.subplots(figsize=(8, 8 * z.shape[0] / max(z.shape[1], 1) + 0.6), dpi=110)
    nodata = ~np.isfinite(z)
    zf = np.where(nodata, np.nanmean(z) if not nodata.all() else 0.0, z)
    ls = LightSource(azdeg=315, altdeg=45)
    hs = ls.hillshade(zf, dx=field.cell_size * k, dy=field.cell_size * k)
    ax.imshow(np.ma.masked_array(hs, nodata), cmap="gray", extent=extent, origin="upper", interpolation="nearest")
    codes = sorted(field.friction_table)
    cols = [_CLASS_COLOURS.get(field.class_names.get(c, ""), "#ff00ff") for c in codes]
    idx = np.full(z.shape, np.nan)
    for i, c in enumerate(codes):
        idx[lc == c] = i
    idx[nodata] = np.nan
    ax.imshow(idx, cmap=ListedColormap(cols), vmin=-0.5, vmax=len(codes) - 0.5, alpha=0.45,
              extent=extent, origin="upper", interpolation="nearest")
    palette = ["#d62728", "#ff7f0e", "#1f1fff", "#000000", "#e377c2", "#17becf"]
    for i, (name, r) in enumerate(routes):
        ax.plot(r.xs, r.ys, color=palette[i % len(palette)], lw=2.0, label=f"{name}: {r.energy_j / 1e6:.1f} MJ")
        ax.plot(r.xs[:1], r.ys[:1], "o", color="white", mec="black")
        ax.plot(r.xs[-1:], r.ys[-1:], "s", color="white", mec="black")
    from matplotlib.patches import Patch

    handles, _ = ax.get_legend_handles_labels()
    handles += [Patch(color=c, alpha=0.6, label=field.class_names.get(code, str(code))) for code, c in zip(codes, cols)]
    ax.legend(handles=handles, loc="best", fontsize=7, framealpha=0.85)
    ax.set_title(title or field.name, fontsize=10)
    km = FuncFormatter(lambda v, _pos: f"{v / 1000:.0f}" if abs(v) >= 10000 else f"{v / 1000:g}")
    ax.xaxis.set_major_formatter(km)
    ax.yaxis.set_major_formatter(km)
    ax.set_xlabel("easting (km)")
    ax.set_ylabel("northing (km)")
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    fig.tight_layout()
    save_figure(fig, dest)


def save_figure(fig: Figure, dest: Dest) -> str:
    """Save a matplotlib figure as PNG, atomically, and close it; returns the path."""
    import matplotlib.pyplot as plt

    try:
        with atomic_write(dest) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
    return str(dest)


def route_set_paths(geojson: Dest) -> list[Path]:
    """The files :func:`write_route_set` writes: ``geojson`` and the CSV and PNG beside it."""
    geojson = Path(geojson)
    return [geojson, geojson.with_suffix(".csv"), geojson.with_suffix(".png")]


def write_route_set(field: FieldModel, routes: Sequence[tuple[str, Route]], geojson: Dest,
                    title: str = "") -> list[str]:
    """GeoJSON, CSV and PNG of ``routes`` (``[(name, Route)]``), all replaced or none
    (inside an enclosing ``output_set``: with the rest of that set); returns the paths."""
    gj, csv_path, png = route_set_paths(geojson)
    with output_set():
        write_geojson(field, routes, gj)
        write_csv(field, routes, csv_path)
        write_png(field, routes, png, title=title)
    return [str(gj), str(csv_path), str(png)]
