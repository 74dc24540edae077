"""A cost surface's outputs: the cost and direction GeoTIFFs, isochrones as RFC 7946
GeoJSON polygons, a PNG map; written as one output set (all replaced or none)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable, Optional, Protocol, Sequence, Union

import numpy as np

from .outputs import atomic_write, output_set
from .terrain import FieldModel

__all__ = ["level_features", "write_surface_outputs", "COST_NODATA", "DIRECTION_NODATA"]

#: The cost raster's value where a cell is unreachable (or over the budget).
COST_NODATA = -1.0
#: The direction raster's value where a cell has no route (unreachable, or a source).
DIRECTION_NODATA = -1.0


class CostSurface(Protocol):
    """What the outputs read of an :class:`ompl_field.surface.CostSurface` (defined there,
    above this module)."""

    field: FieldModel
    physics: Any
    sources: list
    to: bool
    objective: str
    energy: np.ndarray

    def direction_rows(self, r0: int, r1: int) -> np.ndarray: ...


def _ring_area(ring: list) -> float:
    a = np.asarray(ring, dtype=np.float64)
    return 0.5 * float(np.sum(a[:-1, 0] * a[1:, 1] - a[1:, 0] * a[:-1, 1]))


def _oriented(poly: list) -> list:
    """A polygon's rings as RFC 7946 wants them: the outer ring counterclockwise, holes clockwise."""
    out = []
    for j, ring in enumerate(poly):
        ccw = _ring_area(ring) > 0
        out.append(ring if ccw == (j == 0) else ring[::-1])
    return out


def level_features(field: FieldModel, cost: np.ndarray, levels: Sequence[float]) -> dict:
    """One MultiPolygon feature per level (lon/lat, RFC 7946): the union of the cells whose
    ``cost`` is at most the level (``properties``: ``level``, ``cells``, ``area_m2``)."""
    from rasterio.features import shapes
    from rasterio.warp import transform_geom

    if field.crs is None:
        raise ValueError(f"{field.name}: a field without a CRS has no lon/lat isochrones")
    feats = []
    for lev in levels:
        mask = cost <= lev  # (inf, no cost, is above every level; one whole-grid array a level, no more)
        polys = []
        if mask.any():
            for geom, _ in shapes(mask.view(np.uint8), mask=mask, transform=field.transform, connectivity=4):
                g = transform_geom(field.crs, "EPSG:4326", geom)
                rings = [[[round(float(x), 8), round(float(y), 8)] for x, y in ring] for ring in g["coordinates"]]
                polys.append(_oriented(rings))
        n = int(np.count_nonzero(mask))
        del mask
        feats.append({"type": "Feature", "geometry": {"type": "MultiPolygon", "coordinates": polys},
                      "properties": {"level": float(lev), "cells": n, "area_m2": n * field.cell_size ** 2}})
    return {"type": "FeatureCollection", "features": feats}


#: Rows per window a GeoTIFF is written in (its tiles' height): no whole-grid copy is made.
WRITE_ROWS = 256


def _write_tif(field: FieldModel, dest: Path, rows_of: Callable[[int, int], np.ndarray], nodata: float,
               predictor: int = 1) -> None:
    """A float32 GeoTIFF of the field's grid, window by window: ``rows_of(r0, r1)`` gives
    rows ``r0`` to ``r1 - 1``. Deflate at level 1 (``predictor`` 3: the floating-point
    predictor first): on the 3601² tile's surface, the costs in 0.44 s and 23 MB, the
    directions in 0.17 s and 3.4 MB, where level 6 without a predictor took 0.87 s and
    40 MB, 0.94 s and 2.4 MB."""
    import rasterio
    from rasterio.windows import Window

    if field.crs is None:
        raise ValueError(f"{field.name}: cannot write a GeoTIFF of a field without a CRS")
    rows, cols = field.shape
    with atomic_write(dest) as tmp, rasterio.open(tmp, "w", driver="GTiff", width=cols, height=rows, count=1,
                                                  dtype="float32", crs=field.crs, transform=field.transform,
                                                  nodata=nodata, compress="deflate", zlevel=1,
                                                  predictor=predictor, tiled=True, blockxsize=WRITE_ROWS,
                                                  blockysize=WRITE_ROWS) as dst:
        for r0 in range(0, rows, WRITE_ROWS):
            r1 = min(rows, r0 + WRITE_ROWS)
            dst.write(np.ascontiguousarray(rows_of(r0, r1), dtype=np.float32), 1, window=Window(0, r0, cols, r1 - r0))


def _cost_rows(energy: np.ndarray) -> Callable[[int, int], np.ndarray]:
    def rows_of(r0: int, r1: int) -> np.ndarray:
        out = energy[r0:r1].astype(np.float32)
        out[~np.isfinite(out)] = COST_NODATA
        return out
    return rows_of


def write_surface_outputs(surface: CostSurface, tif: Union[str, Path], direction: Optional[Union[str, Path]],
                          isochrones: Optional[Union[str, Path]], levels: Sequence[float],
                          png: Optional[Union[str, Path]], release: Optional[Callable[[], None]] = None) -> list[str]:
    """:meth:`CostSurface.write`: the files written, in order. ``release()``, called once
    the rasters and isochrones are written, before the map is drawn (from a copy of
    every n-th cell), may drop the surface's arrays."""
    f = surface.field
    written: list[str] = []
    with output_set():
        _write_tif(f, Path(tif), _cost_rows(surface.energy), COST_NODATA, predictor=3)
        written.append(str(tif))
        if direction is not None:
            _write_tif(f, Path(direction), surface.direction_rows, DIRECTION_NODATA)
            written.append(str(direction))
        if isochrones is not None:
            with atomic_write(Path(isochrones)) as tmp:
                tmp.write_text(json.dumps(level_features(f, surface.energy, levels)))
            written.append(str(isochrones))
        if png is not None:
            view = _MapView(surface)
            if release is not None:
                release()
            _write_png(view, Path(png), levels)
            written.append(str(png))
        elif release is not None:
            release()
    return written


#: The PNG map draws at most this many cells a side (a larger grid is drawn every n-th cell):
#: its axes are about 500 pixels wide, and matplotlib's resampling of a masked image for
#: the file took about 80 MB beside a 901² one, 40 MB beside a 601² one.
PNG_CELLS = 600


class _MapView:
    """What the PNG map draws of a surface: every n-th cell's cost (a copy), the sources,
    the field's extent and names."""

    def __init__(self, surface: CostSurface) -> None:
        f = surface.field
        self.bounds = f.bounds
        self.shape = f.shape
        self.name = f.name
        self.cell_size = f.cell_size
        self.step = max(1, -(-max(f.shape) // PNG_CELLS))  # every step-th cell: the map's pixels, not the grid's
        self.energy = np.array(surface.energy[::self.step, ::self.step])
        self.sources = list(surface.sources)
        self.objective = surface.objective
        self.to = surface.to
        self.vehicle = surface.physics.vehicle.name


def _write_png(view: _MapView, dest: Path, levels: Sequence[float]) -> None:
    """The surface over the field's extent (cells without a cost blank), the sources, and
    the isochrones' outlines at ``levels``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    left, bottom, right, top = view.bounds
    step = view.step
    e = np.ma.masked_invalid(view.energy)
    fig, ax = plt.subplots(figsize=(7, 6), dpi=110)
    try:
        im = ax.imshow(e, extent=(left, right, bottom, top), origin="upper", cmap="viridis", interpolation="nearest")
        fig.colorbar(im, ax=ax, label="J" if view.objective.startswith("energy") else view.objective)
        if len(levels) and np.isfinite(view.energy).any():
            xs = left + (np.arange(0, view.shape[1], step) + 0.5) * view.cell_size
            ys = top - (np.arange(0, view.shape[0], step) + 0.5) * view.cell_size
            filled = e.filled(float(e.max()) * 10 + 1)
            ax.contour(xs, ys, filled, levels=sorted(set(float(v) for v in levels)), colors="white", linewidths=0.8)
        sx, sy = zip(*view.sources)
        ax.plot(sx, sy, "r*", markersize=12, label="sources")
        ax.set_title(f"{view.name}: least {view.objective} {'to' if view.to else 'from'} the sources, "
                     f"vehicle {view.vehicle}", fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        with atomic_write(dest) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
