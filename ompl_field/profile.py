"""Elevation profile of a route: horizontal distance against elevation, each piece
coloured by its slope (uphill red, downhill blue), written beside the route's map."""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np

from .maps import save_figure
from .outputs import Dest
from .route import Route
from .terrain import FieldModel

__all__ = ["profile_of", "write_profile"]


def profile_of(field: FieldModel, xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(distance_m, elevation_m)`` along the polyline ``xs, ys``: every segment cut into
    pieces of at most half a cell, the elevation the field's bilinear surface's there
    (:meth:`ompl_field.FieldModel.elevation_at`), the distance horizontal from the start."""
    xs, ys = np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64)
    if len(xs) < 2:
        return np.zeros(len(xs)), field.elevation_at(xs, ys)
    step = field.cell_size / 2
    px, py = [xs[:1]], [ys[:1]]
    for x0, y0, x1, y1 in zip(xs[:-1], ys[:-1], xs[1:], ys[1:]):
        n = max(1, math.ceil(math.hypot(x1 - x0, y1 - y0) / step))
        t = np.arange(1, n + 1) / n
        px.append(x0 + (x1 - x0) * t)
        py.append(y0 + (y1 - y0) * t)
    fx, fy = np.concatenate(px), np.concatenate(py)
    d = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(fx), np.diff(fy)))])
    return d, field.elevation_at(fx, fy)


def write_profile(field: FieldModel, routes: Sequence[tuple[str, Route]], dest: Dest, title: str = "",
                  stops: Optional[Sequence[str]] = None) -> str:
    """The elevation profile PNG of ``routes``: one panel per route, or with ``stops`` (a
    tour's visiting sequence) one panel of the legs end to end, each stop marked. Pieces
    are coloured by their slope in degrees (diverging: uphill red, downhill blue, the
    colour bar symmetric about 0). Returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    if stops and routes:  # a tour: its legs end to end
        panels = [("tour " + " -> ".join(stops), [r for _, r in routes])]
    else:
        panels = [(name, [r]) for name, r in routes]
    curves = []
    for name, rs in panels:
        ds, zs, marks, off = [], [], [0.0], 0.0
        for r in rs:
            d, z = profile_of(field, r.xs, r.ys)
            ds.append(d + off)
            zs.append(z)
            off += float(d[-1]) if len(d) else 0.0
            marks.append(off)
        curves.append((name, np.concatenate(ds) if ds else np.zeros(0), np.concatenate(zs) if zs else np.zeros(0),
                       marks))
    slopes = [np.degrees(np.arctan2(np.diff(z), np.maximum(np.diff(d), 1e-9))) for _, d, z, _ in curves]
    steepest = max([float(np.max(np.abs(s))) for s in slopes if len(s)] + [1.0])
    lim = float(min(30.0, max(5.0, math.ceil(steepest))))
    norm = Normalize(-lim, lim)
    fig, axes = plt.subplots(max(1, len(curves)), 1, figsize=(8, 1.2 + 2.0 * max(1, len(curves))), dpi=110,
                             sharex=True, squeeze=False, layout="constrained")
    mappable = None
    for ax, (name, d, z, marks), s in zip(axes[:, 0], curves, slopes):
        km = d / 1000.0
        ax.fill_between(km, z, np.nanmin(z) if len(z) else 0.0, color="0.92", zorder=1)
        segs = np.stack([np.column_stack([km[:-1], z[:-1]]), np.column_stack([km[1:], z[1:]])], axis=1)
        ax.plot(km, z, color="0.25", lw=3.4, zorder=2)  # an outline: the near-flat pieces are near white
        lc = LineCollection(list(segs), cmap="RdBu_r", norm=norm, linewidths=2.2, zorder=3)
        lc.set_array(s)
        mappable = ax.add_collection(lc)
        ax.set_xlim(0.0, km[-1] if len(km) and km[-1] > 0 else 1.0)
        if len(z):
            pad = max(1.0, 0.08 * float(np.ptp(z)))
            ax.set_ylim(float(np.min(z)) - pad, float(np.max(z)) + pad)
        if stops and len(marks) == len(stops):
            for m, n in zip(marks, stops):
                ax.axvline(m / 1000.0, color="0.5", lw=0.6, zorder=2)
                ax.text(m / 1000.0, 1.01, n, transform=ax.get_xaxis_transform(), ha="center", va="bottom",
                        fontsize=8, fontweight="bold")
        ax.set_ylabel("elevation (m)")
        if not stops:  # a tour's one panel: the figure's title names it, the stops sit above the frame
            ax.set_title(name, fontsize=9, loc="left")
    axes[-1, 0].set_xlabel("distance (km, horizontal)")
    fig.suptitle((title or field.name) + ": elevation profile", fontsize=10)
    if mappable is not None:
        fig.colorbar(mappable, ax=list(axes[:, 0]), label="slope (deg; + uphill)", shrink=0.9, pad=0.02)
    return save_figure(fig, dest)
