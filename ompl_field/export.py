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
from typing import TYPE_CHECKING, Any, Mapping, Optional, Sequence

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
    """One LineString feature per (name, route), properties = the route's figures and
    ``working_crs``, the CRS the route was planned in (that of the CSV's x, y); the
    coordinates are RFC 7946 lon/lat whatever it is."""
    from .crs import crs_label

    working = crs_label(field.crs)
    feats = []
    for name, r in routes:
        lon, lat = to_lonlat(field, r.xs, r.ys)
        coords = [[round(float(a), 8), round(float(b), 8), round(float(z), 2)]
                  for a, b, z in zip(lon, lat, _route_zs(field, r))]
        feats.append({"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords},
                      "properties": {"name": name, "working_crs": working, **to_jsonable(r.stats())}})
    write_json({"type": "FeatureCollection", "features": feats}, dest)


def write_csv(field: FieldModel, routes: Sequence[tuple[str, Route]], dest: Dest) -> None:
    """Rows: route name, vertex index, x, y (the field's working CRS), lon, lat, z, landcover
    class, and from the route's first vertex to this one the horizontal distance and the
    elevation gained and lost (metres, between vertices)."""
    with atomic_write(dest) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["route", "i", "x", "y", "lon", "lat", "z", "landcover", "distance_m", "elevation_gain_m",
                    "elevation_loss_m"])
        for name, r in routes:
            lon, lat = to_lonlat(field, r.xs, r.ys) if field.crs is not None else (r.xs * np.nan, r.ys * np.nan)
            rows, cols, _ = field.cells_of(r.xs, r.ys)
            zs = _route_zs(field, r)
            dz = np.diff(zs, prepend=zs[:1])
            dist = np.cumsum(np.hypot(np.diff(r.xs, prepend=r.xs[:1]), np.diff(r.ys, prepend=r.ys[:1])))
            gain, loss = np.cumsum(np.clip(dz, 0, None)), np.cumsum(np.clip(-dz, 0, None))
            for i, (x, y, a, b, z, rr, cc) in enumerate(zip(r.xs, r.ys, lon, lat, zs, rows, cols)):
                w.writerow([name, i, f"{x:.3f}", f"{y:.3f}", f"{a:.8f}", f"{b:.8f}", f"{z:.2f}",
                            field.class_name_at(rr, cc), f"{dist[i]:.1f}", f"{gain[i]:.1f}", f"{loss[i]:.1f}"])


_CLASS_COLOURS = {"road": "#3a3a3a", "soil": "#c8a26b", "grass": "#8fd16a", "stone": "#b0b0c8",
                  "bush": "#2f7d32", "water": "#3b7dd8",
                  # ESA WorldCover's own legend colours
                  "tree": "#006400", "shrub": "#ffbb22", "crop": "#f096ff", "built": "#fa0000",
                  "bare": "#b4b4b4", "snow": "#f0f0f0", "wetland": "#0096a0", "mangrove": "#00cf75",
                  "moss": "#fae6a0"}
_OTHER_COLOURS = ["#8c564b", "#e377c2", "#bcbd22", "#17becf", "#9467bd", "#ff9896", "#c49c94", "#dbdb8d"]


#: Longest side, in raster samples, of the grid a map is drawn from: the map's axes are
#: about 600 of the figure's 880 pixels wide (8 in at 110 dpi, the legend beside them), so
#: finer samples would only be averaged away by the renderer (and the hillshade's
#: float64 temporaries grow with the samples: measured 106 MB to draw 1000 x 1000).
MAP_SAMPLES = 640


def display_grid(field: FieldModel, max_samples: int = MAP_SAMPLES
                 ) -> tuple[np.ndarray, np.ndarray, int, tuple[float, float, float, float]]:
    """The field's elevation and landcover sampled every ``k``-th cell (a view of the
    elevation and the samples' codes: no copy of the full grid), ``k`` the smallest stride that keeps both sides within ``max_samples``,
    and the extent ``(left, right, bottom, top)`` the samples cover. Memory and time of a
    map are bounded whatever the raster's size."""
    rows, cols = field.shape
    k = max(1, math.ceil(max(rows, cols) / max_samples))
    o = k // 2  # the sample at the centre of each k x k block
    z = field.elevation[o::k, o::k]
    lc = field.landcover_at(slice(o, None, k), slice(o, None, k))  # codes of the samples only
    left, _, _, top = field.bounds
    s = field.cell_size
    extent = (left, left + z.shape[1] * k * s, top - z.shape[0] * k * s, top)
    return z, lc, k, extent


def _nice_length(span_m: float) -> float:
    """A round scale-bar length (1, 2 or 5 times a power of ten metres) near a fifth of ``span_m``."""
    target = max(span_m / 5.0, 1e-9)
    e = 10 ** math.floor(math.log10(target))
    return max(m * e for m in (1, 2, 5) if m * e <= target) if target >= e else e


def _route_colours(n: int) -> list:
    """``n`` distinct colours: tab10, then tab20, then evenly spaced hues."""
    import matplotlib

    if n <= 10:
        return [matplotlib.colormaps["tab10"](i) for i in range(n)]
    if n <= 20:
        return [matplotlib.colormaps["tab20"](i) for i in range(n)]
    return [matplotlib.colormaps["hsv"](i / n) for i in range(n)]


def _map_furniture(ax: Any, extent: tuple[float, float, float, float]) -> None:
    """Scale bar (lower left) and north arrow (upper right) on a map in metres, north up."""
    from matplotlib.offsetbox import AnchoredOffsetbox, AuxTransformBox, VPacker, TextArea
    from matplotlib.patches import Rectangle

    left, right, bottom, top = extent
    length = _nice_length(right - left)
    bar = AuxTransformBox(ax.transData)
    h = (top - bottom) * 0.008
    bar.add_artist(Rectangle((0, 0), length / 2, h, fc="black", ec="black"))
    bar.add_artist(Rectangle((length / 2, 0), length / 2, h, fc="white", ec="black"))
    label = f"{length / 1000:g} km" if length >= 1000 else f"{length:g} m"
    box = VPacker(children=[bar, TextArea(label, textprops={"fontsize": 8})], align="center", pad=0, sep=3)
    ax.add_artist(AnchoredOffsetbox(loc="lower left", child=box, pad=0.4, borderpad=0.6, frameon=True))
    # beside the map, under the legend: it covers no route or target
    ax.annotate("N", xy=(1.06, 0.16), xytext=(1.06, 0.04), xycoords="axes fraction", ha="center", va="center",
                fontsize=11, fontweight="bold",
                arrowprops={"arrowstyle": "-|>", "color": "black", "lw": 1.5},
                bbox={"boxstyle": "circle,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.8})


def write_png(field: FieldModel, routes: Sequence[tuple[str, Route]], dest: Dest, title: str = "",
              points: Optional[Mapping[str, tuple[float, float]]] = None, total_energy: bool = False) -> None:
    """Hillshade with translucent landcover and the routes on top, drawn from the raster
    sampled down to the figure's pixels (:func:`display_grid`); nodata cells are left blank
    (white, "nodata" in the legend). Axes in km of the field's working CRS, a scale bar,
    a north arrow, one colour per route, start (circle) and goal (square) in the legend,
    ``points`` (``{name: (x, y)}``, e.g. a tour's targets) labelled on the map. The title
    names the vehicle and the energy (per route in the legend; with ``total_energy`` the
    sum of the routes, a tour's legs, in the title)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LightSource, ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from matplotlib.ticker import FuncFormatter

    from .crs import crs_label

    dest = Path(dest)
    z, lc, k, extent = display_grid(field)
    aspect = z.shape[0] / max(z.shape[1], 1)
    fig, ax = plt.subplots(figsize=(8, max(4.0, 7.5 * aspect + 0.9)), dpi=110)
    nodata = ~np.isfinite(z)
    zf = np.where(nodata, np.nanmean(z) if not nodata.all() else 0.0, z)
    ls = LightSource(azdeg=315, altdeg=45)
    hs = ls.hillshade(zf, dx=field.cell_size * k, dy=field.cell_size * k)
    ax.imshow(np.ma.masked_array(hs, nodata), cmap="gray", extent=extent, origin="upper", interpolation="nearest")
    codes = sorted(field.friction_table)
    cols = [_CLASS_COLOURS.get(field.class_names.get(c, ""), _OTHER_COLOURS[i % len(_OTHER_COLOURS)])
            for i, c in enumerate(codes)]
    idx = np.full(z.shape, np.nan)
    for i, c in enumerate(codes):
        idx[lc == c] = i
    idx[nodata] = np.nan
    ax.imshow(idx, cmap=ListedColormap(cols), vmin=-0.5, vmax=len(codes) - 0.5, alpha=0.45,
              extent=extent, origin="upper", interpolation="nearest")
    import matplotlib.patheffects as pe

    palette = _route_colours(len(routes))
    halo = [pe.Stroke(linewidth=4.0, foreground="white", alpha=0.8), pe.Normal()]  # readable over any class
    for i, (name, r) in enumerate(routes):
        ax.plot(r.xs, r.ys, color=palette[i], lw=2.2, path_effects=halo, label=f"{name}: {r.energy_j / 1e6:.4g} MJ, "
                f"{r.length_m / 1000:.3g} km, +{r.elevation_gain_m:.0f}/-{r.elevation_loss_m:.0f} m")
    if points:
        for n, (x, y) in points.items():
            ax.plot([x], [y], "o", color="white", mec="black", ms=7, zorder=5)
            ax.annotate(str(n), (x, y), xytext=(5, 5), textcoords="offset points", fontsize=9, fontweight="bold",
                        zorder=6, bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})
    else:
        for _, r in routes:
            ax.plot(r.xs[:1], r.ys[:1], "o", color="white", mec="black", ms=8, zorder=5)
            ax.plot(r.xs[-1:], r.ys[-1:], "s", color="white", mec="black", ms=8, zorder=5)
    handles, _ = ax.get_legend_handles_labels()
    if points:
        handles.append(Line2D([], [], ls="", marker="o", color="white", mec="black", label="target (name)"))
    else:
        handles += [Line2D([], [], ls="", marker="o", color="white", mec="black", ms=8, label="start"),
                    Line2D([], [], ls="", marker="s", color="white", mec="black", ms=8, label="goal")]
    handles += [Patch(color=c, alpha=0.6, label=f"{field.class_names.get(code, str(code))} ({code})")
                for code, c in zip(codes, cols) if (lc == code).any()]
    if nodata.any() or (field.landcover_nodata is not None and (lc == field.landcover_nodata).any()):
        handles.append(Patch(fc="white", ec="0.6", label="nodata"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7.5, framealpha=0.9,
              borderaxespad=0.0)
    veh = next((r.vehicle for _, r in routes if r.vehicle), "")
    info = [f"vehicle {veh}"] if veh else []
    if total_energy or len(routes) == 1:
        info.append(f"energy {sum(r.energy_j for _, r in routes) / 1e6:.1f} MJ, "
                    f"{sum(r.length_m for _, r in routes) / 1000:.2f} km")
    ax.set_title((title or field.name) + ("\n" + ", ".join(info) if info else ""), fontsize=10)
    crs = f", {crs_label(field.crs)}" if field.crs is not None else ""
    ax.set_xlabel(f"easting (km{crs})")
    ax.set_ylabel(f"northing (km{crs})")
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    for axis in (ax.xaxis, ax.yaxis):  # km, no offset, as many decimals as the tick step needs
        ticks = axis.get_majorticklocs()
        step_km = float(np.min(np.diff(ticks))) / 1000 if len(ticks) > 1 else 1.0
        dec = max(0, math.ceil(-math.log10(step_km) - 1e-9)) if step_km > 0 else 0
        axis.set_major_formatter(FuncFormatter(lambda v, _pos, d=dec: f"{v / 1000:.{d}f}"))
    _map_furniture(ax, extent)
    save_figure(fig, dest, bbox_inches="tight", pad_inches=0.15)  # the legend sits outside the axes


def save_figure(fig: Figure, dest: Dest, **savefig_kw: Any) -> str:
    """Save a matplotlib figure as PNG, atomically, and close it; returns the path."""
    import matplotlib.pyplot as plt

    try:
        with atomic_write(dest) as tmp:
            fig.savefig(tmp, format="png", **savefig_kw)
    finally:
        plt.close(fig)
    return str(dest)


def route_set_paths(geojson: Dest) -> list[Path]:
    """The files :func:`write_route_set` writes: ``geojson`` and the CSV and PNG beside it."""
    geojson = Path(geojson)
    return [geojson, geojson.with_suffix(".csv"), geojson.with_suffix(".png")]


def write_route_set(field: FieldModel, routes: Sequence[tuple[str, Route]], geojson: Dest,
                    title: str = "", points: Optional[Mapping[str, tuple[float, float]]] = None,
                    total_energy: bool = False) -> list[str]:
    """GeoJSON, CSV and PNG of ``routes`` (``[(name, Route)]``), all replaced or none
    (inside an enclosing ``output_set``: with the rest of that set); returns the paths."""
    gj, csv_path, png = route_set_paths(geojson)
    with output_set():
        write_geojson(field, routes, gj)
        write_csv(field, routes, csv_path)
        write_png(field, routes, png, title=title, points=points, total_energy=total_energy)
    return [str(gj), str(csv_path), str(png)]
