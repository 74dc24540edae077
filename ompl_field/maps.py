"""PNG maps of routes and tours: hillshade under translucent landcover, the routes on top,
scale bar and north arrow inside the map frame, the legend beside it.

Drawn from the raster sampled down to the figure's pixels (:func:`display_grid`), so a
map's memory and time are bounded whatever the raster's size.
"""

from __future__ import annotations

import colorsys
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Optional, Sequence

import numpy as np

from .outputs import Dest, atomic_write
from .route import Route
from .terrain import FieldModel

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["MAP_SAMPLES", "CLASS_COLOURS", "display_grid", "nice_length", "route_colours", "save_figure",
           "write_png"]

#: Map colour of a landcover class, by class name: the paper's classes (stone a warm grey
#: that does not read as snow), ESA WorldCover's and USGS NLCD's own legend colours.
CLASS_COLOURS = {"road": "#3a3a3a", "soil": "#c8a26b", "grass": "#8fd16a", "stone": "#8a6f5a",
                 "bush": "#2f7d32", "water": "#3b7dd8",
                 "tree": "#006400", "shrub": "#ffbb22", "crop": "#f096ff", "built": "#fa0000",
                 "bare": "#b4b4b4", "snow": "#f0f0f0", "wetland": "#0096a0", "mangrove": "#00cf75",
                 "moss": "#fae6a0",
                 "open water": "#466b9f", "ice/snow": "#d1def8", "developed open": "#dec5c5",
                 "developed low": "#d99282", "developed medium": "#eb0000", "developed high": "#ab0000",
                 "barren": "#b3ac9f", "deciduous forest": "#68ab5f", "evergreen forest": "#1c5f2c",
                 "mixed forest": "#b5c58f", "dwarf scrub": "#af963c", "shrub/scrub": "#ccb879",
                 "grassland": "#dfdfc2", "sedge": "#d1d182", "lichens": "#a3cc51", "pasture/hay": "#dcd939",
                 "crops": "#ab6c28", "woody wetland": "#b8d9eb", "herbaceous wetland": "#6c9fb8"}
_OTHER_COLOURS = ["#8c564b", "#e377c2", "#bcbd22", "#17becf", "#9467bd", "#ff9896", "#c49c94", "#dbdb8d"]
#: an unnamed impassable class: blue-grey, hatched in the legend
_IMPASSABLE_COLOUR = "#4a6fa5"

#: Route and leg colours: saturated, none green (they would vanish on vegetation) and
#: none grey or black (they would read as the road class).
_ROUTE_COLOURS = ["#e6194b", "#4363d8", "#f58231", "#911eb4", "#f032e6", "#ffe119", "#42d4f4", "#800000",
                  "#000075", "#ff6f61"]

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


def nice_length(span_m: float) -> float:
    """A round scale-bar length (1, 2 or 5 times a power of ten metres) near a fifth of ``span_m``."""
    target = max(span_m / 5.0, 1e-9)
    e = 10 ** math.floor(math.log10(target))
    return max(m * e for m in (1, 2, 5) if m * e <= target) if target >= e else e


def route_colours(n: int) -> list:
    """``n`` distinct colours for routes or legs, none green or grey: a fixed list of ten,
    beyond it evenly spaced hues outside the greens."""
    if n <= len(_ROUTE_COLOURS):
        return _ROUTE_COLOURS[:n]
    # hues from 175 deg (cyan) round to 65 deg (yellow), skipping the greens between
    return [colorsys.hsv_to_rgb(((175.0 + 250.0 * i / n) % 360.0) / 360.0, 0.9, 0.85) for i in range(n)]


def _map_furniture(ax: Any, extent: tuple[float, float, float, float]) -> None:
    """Inside the map frame: a scale bar of four alternating segments with ticks labelled
    0, half and the whole length (lower left) and a north arrow (upper right; grid north of
    the working CRS)."""
    from matplotlib.patches import Rectangle

    left, right, bottom, top = extent
    w, h = right - left, top - bottom
    length = nice_length(w)
    x0, y0, bh = left + 0.04 * w, bottom + 0.04 * h, 0.012 * h
    ax.add_patch(Rectangle((x0 - 0.025 * w, y0 - 0.02 * h), length + 0.09 * w, bh + 0.075 * h, fc="white",
                           ec="0.4", lw=0.6, alpha=0.85, zorder=8))
    for i in range(4):
        ax.add_patch(Rectangle((x0 + i * length / 4, y0), length / 4, bh, fc="black" if i % 2 == 0 else "white",
                               ec="black", lw=0.8, zorder=9))
    div, unit = (1000.0, "km") if length >= 1000 else (1.0, "m")
    for frac, text in ((0.0, "0"), (0.5, f"{length / 2 / div:g}"), (1.0, f"{length / div:g} {unit}")):
        x = x0 + frac * length
        ax.plot([x, x], [y0 + bh, y0 + bh + 0.01 * h], color="black", lw=0.8, zorder=9)
        ax.text(x, y0 + bh + 0.013 * h, text, ha="center", va="bottom", fontsize=7.5, zorder=10)
    ax.annotate("", xy=(0.95, 0.92), xytext=(0.95, 0.80), xycoords="axes fraction", zorder=10,
                arrowprops={"arrowstyle": "-|>", "color": "black", "lw": 1.8, "mutation_scale": 16})
    ax.text(0.95, 0.955, "N", transform=ax.transAxes, ha="center", va="center", fontsize=11, fontweight="bold",
            zorder=10, bbox={"boxstyle": "circle,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})


def _class_colours(field: FieldModel, codes: list) -> list:
    out = []
    for i, c in enumerate(codes):
        name = field.class_names.get(c, "")
        if name in CLASS_COLOURS:
            out.append(CLASS_COLOURS[name])
        elif field.friction_table.get(c) is None:
            out.append(_IMPASSABLE_COLOUR)
        else:
            out.append(_OTHER_COLOURS[i % len(_OTHER_COLOURS)])
    return out


def _stop_labels(stops: Sequence[str]) -> dict:
    """``{name: "name (1, 10)"}``: each stop's visits, 1-based, in the order of ``stops``."""
    visits: dict = {}
    for i, n in enumerate(stops):
        visits.setdefault(n, []).append(i + 1)
    return {n: f"{n} ({', '.join(map(str, v))})" for n, v in visits.items()}


def _draw_routes(ax: Any, routes: Sequence[tuple[str, Route]], tour: bool) -> None:
    """The routes over white halos; on a map of alternatives (not a tour's legs) each
    route is drawn wider than the ones after it, on top of it, so a route that another
    follows shows as a band either side of it."""
    palette = route_colours(len(routes))
    n = len(routes)
    step = 0.0 if tour or n < 2 else min(1.6, 4.8 / (n - 1))
    for i, (name, r) in enumerate(routes):
        lw = 2.2 + step * (n - 1 - i)
        ax.plot(r.xs, r.ys, color="white", lw=lw + 2.0, alpha=0.8, zorder=2.5, solid_capstyle="round")
        ax.plot(r.xs, r.ys, color=palette[i], lw=lw, zorder=3 + 0.01 * i, solid_capstyle="round",
                label=f"{name}: {r.energy_j / 1e6:.4g} MJ, {r.length_m / 1000:.3g} km, "
                      f"+{r.elevation_gain_m:.0f}/-{r.elevation_loss_m:.0f} m")


def _label(ax: Any, x: float, y: float, text: str) -> None:
    ax.annotate(text, (x, y), xytext=(6, 6), textcoords="offset points", fontsize=9, fontweight="bold",
                zorder=7, bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.85})


def write_png(field: FieldModel, routes: Sequence[tuple[str, Route]], dest: Dest, title: str = "",
              points: Optional[Mapping[str, tuple[float, float]]] = None, total_energy: bool = False,
              ends: tuple[str, str] = ("start", "goal"), stops: Optional[Sequence[str]] = None) -> None:
    """Hillshade with translucent landcover and the routes on top (nodata cells blank:
    white, "nodata" in the legend; impassable classes labelled so in the legend, hatched).
    Axes in km of the field's working CRS, a segmented scale bar and a north arrow inside
    the frame, one colour per route. Without ``points``: start (circle) and goal (square)
    labelled ``ends`` on the map. With ``points`` (``{name: (x, y)}``, a tour's targets)
    each is labelled with its name and, with ``stops`` (the visiting sequence, a closed
    tour's return included), its visit numbers; the first stop a triangle, the last a
    square. The title names the vehicle and the energy: the route's, the least of several
    routes', or with ``total_energy`` the sum (a tour's legs)."""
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
    cols = _class_colours(field, codes)
    idx = np.full(z.shape, np.nan)
    for i, c in enumerate(codes):
        idx[lc == c] = i
    idx[nodata] = np.nan
    ax.imshow(idx, cmap=ListedColormap(cols), vmin=-0.5, vmax=len(codes) - 0.5, alpha=0.45,
              extent=extent, origin="upper", interpolation="nearest")
    _draw_routes(ax, routes, tour=bool(points))
    handles, _ = ax.get_legend_handles_labels()
    mark: dict[str, Any] = {"mec": "black", "mew": 1.3, "ls": ""}
    if points:
        names = _stop_labels(stops) if stops else {n: n for n in points}
        first, last = (stops[0], stops[-1]) if stops else (None, None)
        for n, (x, y) in points.items():
            if n == first:
                ax.plot([x], [y], marker="^", color="#ffe119", ms=12, zorder=6, **mark)
            elif n == last:
                ax.plot([x], [y], marker="s", color="#e6194b", ms=10, zorder=6, **mark)
            else:
                ax.plot([x], [y], marker="o", color="white", ms=7, zorder=6, **mark)
            _label(ax, x, y, names.get(n, n))
        if stops:
            handles.append(Line2D([], [], marker="^", color="#ffe119", ms=9, label=f"start {first}"
                                  + (" (and end: closed tour)" if first == last else ""), **mark))
            if first != last:
                handles.append(Line2D([], [], marker="s", color="#e6194b", ms=8, label=f"end {last}", **mark))
            handles.append(Line2D([], [], marker="o", color="white", label="target (visit order)", **mark))
        else:
            handles.append(Line2D([], [], marker="o", color="white", label="target (name)", **mark))
    elif routes:
        r0 = routes[0][1]
        ax.plot(r0.xs[:1], r0.ys[:1], marker="o", color="white", ms=9, zorder=6, **mark)
        ax.plot(r0.xs[-1:], r0.ys[-1:], marker="s", color="white", ms=9, zorder=6, **mark)
        _label(ax, float(r0.xs[0]), float(r0.ys[0]), ends[0])
        _label(ax, float(r0.xs[-1]), float(r0.ys[-1]), ends[1])
        handles += [Line2D([], [], marker=m, color="white", ms=8, label=role if n == role else f"{role} ({n})", **mark)
                    for m, role, n in (("o", "start", ends[0]), ("s", "goal", ends[1]))]
    for code, c in zip(codes, cols):
        if (lc == code).any():
            blocked = field.friction_table.get(code) is None
            handles.append(Patch(fc=c, alpha=0.6, hatch="///" if blocked else None, ec="0.2" if blocked else c,
                                 label=f"{field.class_names.get(code, str(code))} ({code})"
                                       + (", impassable" if blocked else "")))
    if nodata.any() or (field.landcover_nodata is not None and (lc == field.landcover_nodata).any()):
        handles.append(Patch(fc="white", ec="0.6", label="nodata"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7.5, framealpha=0.9,
              borderaxespad=0.0)
    ax.set_title((title or field.name) + _title_info(routes, total_energy), fontsize=10)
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


def _title_info(routes: Sequence[tuple[str, Route]], total_energy: bool) -> str:
    veh = next((r.vehicle for _, r in routes if r.vehicle), "")
    info = [f"vehicle {veh}"] if veh else []
    if routes and (total_energy or len(routes) == 1):
        info.append(f"energy {sum(r.energy_j for _, r in routes) / 1e6:.1f} MJ, "
                    f"{sum(r.length_m for _, r in routes) / 1000:.2f} km")
    elif routes:
        name, best = min(routes, key=lambda nr: nr[1].energy_j)
        info.append(f"least energy {best.energy_j / 1e6:.1f} MJ ({name}, {best.length_m / 1000:.2f} km)")
    return "\n" + ", ".join(info) if info else ""


def save_figure(fig: Figure, dest: Dest, **savefig_kw: Any) -> str:
    """Save a matplotlib figure as PNG, atomically, and close it; returns the path."""
    import matplotlib.pyplot as plt

    try:
        with atomic_write(dest) as tmp:
            fig.savefig(tmp, format="png", **savefig_kw)
    finally:
        plt.close(fig)
    return str(dest)
