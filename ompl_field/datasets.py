"""Embedded data: the Jacksboro fault DEM shipped in matplotlib, and seeded synthetic terrain.

``demo_field()`` is the real USGS DEM of the Jacksboro fault, Tennessee (3 arc-second,
344x403 cells, 236-1076 m) from ``matplotlib.cbook.get_sample_data``, reprojected to
UTM zone 16N. Its landcover is **synthetic**: derived from the terrain by the
deterministic rules of :func:`landcover_from_terrain`, so that all six classes of the
paper's Table 1 occur. No download happens at run time.
"""

from __future__ import annotations

import copy
import logging
import math
import os
from functools import lru_cache
from pathlib import Path
from typing import Optional

import numpy as np

from .errors import RasterError
from .friction import PAPER_FRICTION
from .inputs import as_real
from .terrain import FieldModel

_logger = logging.getLogger("ompl_field")

__all__ = ["demo_field", "demo_points", "demo_turning_window", "synthetic_field", "landcover_from_terrain",
           "DEMO_POINTS", "TURNING_WINDOW"]

#: Named demo points as fractions (x, y) of the demo extent, A..I as in the paper's
#: Fig. 12; :func:`demo_points` moves each to the nearest passable cell centre.
DEMO_POINTS: dict = {
    "A": (0.12, 0.15), "B": (0.85, 0.80), "C": (0.10, 0.55), "D": (0.30, 0.88), "E": (0.90, 0.20),
    "F": (0.55, 0.50), "G": (0.35, 0.30), "H": (0.70, 0.62), "I": (0.60, 0.12),
}


def demo_points(field: FieldModel) -> dict:
    """The named demo points A..I in map coordinates, on passable cell centres of ``field``."""
    memo = _DEMO_POINTS.get(field.fingerprint)  # the demo field's is computed once, when it is made
    if memo is None:
        memo = _DEMO_POINTS[field.fingerprint] = _points(field, DEMO_POINTS)
    return dict(memo)


#: fingerprint -> demo points of that field (each needs a distance transform of the grid)
_DEMO_POINTS: dict[str, dict] = {}


#: A window of the 30 m demo grid where the turning rule binds once it is resampled to
#: 6 m: ``row``, ``col`` (its top-left cell) and ``size`` (cells a side, 900 m), and its
#: two points as fractions (x, y) of the window's extent, S near the north-east corner and
#: T near the south-west one. From S to T the medium vehicle's optimal route turns 90
#: degrees between two straight moves (allowed for it at 6 m, forbidden for the large
#: class), the large vehicle's cannot; without the turning rule both have the same
#: optimum, so the slope limits do not bind there (README, "Where the turning rule binds").
TURNING_WINDOW: dict = {"row": 848, "col": 587, "size": 30, "S": (0.963, 0.963), "T": (0.037, 0.037)}


def demo_turning_window(cell_size: float = 6.0) -> tuple[FieldModel, dict]:
    """:data:`TURNING_WINDOW` of the 30 m demo terrain, resampled to ``cell_size`` metres
    (bilinear DEM, nearest landcover), and its points ``{"S": (x, y), "T": (x, y)}`` in map
    coordinates (UTM 16N), on passable cell centres."""
    from affine import Affine

    w = TURNING_WINDOW
    base = demo_field(30.0)
    r0, c0, n = w["row"], w["col"], w["size"]
    win = FieldModel.from_arrays(base.elevation[r0:r0 + n, c0:c0 + n], base.landcover_at(slice(r0, r0 + n),
                                                                                         slice(c0, c0 + n)),
                                 base.cell_size, friction=base.friction_table,
                                 transform=base.transform * Affine.translation(c0, r0), crs=base.crs,
                                 name=f"jacksboro-demo-window@{cell_size:g}m")
    field = win.resampled(cell_size)
    field.name = f"jacksboro-demo-window@{cell_size:g}m"
    return field, _points(field, {k: w[k] for k in ("S", "T")})


def _points(field: FieldModel, fractions: dict) -> dict:
    """Points given as fractions (x, y) of the extent, moved to the nearest passable cell centre."""
    from scipy.ndimage import distance_transform_edt

    left, bottom, right, top = field.bounds
    idx = distance_transform_edt(~field.pass_lut[field.class_index], return_distances=False, return_indices=True)
    out = {}
    for name, (fx, fy) in fractions.items():
        r, c = field.world_to_cell(left + fx * (right - left), bottom + fy * (top - bottom), name)
        r, c = int(idx[0][r, c]), int(idx[1][r, c])
        x, y = field.cell_to_world(r, c)
        out[name] = (float(x), float(y))
    return out


def _slope_deg(z: np.ndarray, s: float) -> np.ndarray:
    gy, gx = np.gradient(z, s)
    return np.degrees(np.arctan(np.hypot(gx, gy)))


def landcover_from_terrain(z: np.ndarray, cell_size: float) -> np.ndarray:
    """Paper class codes (1 road .. 6 water) from elevation by deterministic rules.

    - water (6): the lowest 3 % of elevations where the slope is under 6 deg;
    - stone (4): slope over 22 deg, or the highest 8 % of elevations;
    - road (1): two fixed tracks (a sine along the rows and one along the columns),
      two cells wide, where the slope is under 15 deg;
    - bush (5): slope 10-22 deg; grass (3): slope 4-10 deg; soil (2): the rest.
    """
    z = np.asarray(z, float)
    zf = np.where(np.isfinite(z), z, np.nanmean(z))
    slope = _slope_deg(zf, cell_size)
    rows, cols = z.shape
    lc = np.full(z.shape, 2, dtype=np.int16)
    lc[slope >= 4] = 3
    lc[slope >= 10] = 5
    r, c = np.mgrid[0:rows, 0:cols]
    track1 = np.abs(r - (rows * (0.5 + 0.25 * np.sin(2 * math.pi * c / cols)))) <= 1.0
    track2 = np.abs(c - (cols * (0.35 + 0.15 * np.sin(3 * math.pi * r / rows)))) <= 1.0
    lc[(track1 | track2) & (slope < 15)] = 1
    hi = np.nanpercentile(zf, 92)
    lc[(slope >= 22) | (zf >= hi)] = 4
    lo = np.nanpercentile(zf, 3)
    lc[(zf <= lo) & (slope < 6)] = 6
    return lc


#: The folder where built demo fields are kept between processes (the reprojection of the
#: matplotlib sample, its landcover, slopes and filled elevation are the slowest part of a
#: small demo command): ``$OMPL_FIELD_CACHE``, else ``$XDG_CACHE_HOME/ompl-field``, else
#: ``~/.cache/ompl-field``; ``OMPL_FIELD_CACHE=off`` keeps nothing on disk.
CACHE_ENV = "OMPL_FIELD_CACHE"
#: Demo grids up to this many cells are kept on disk (30 m: 1.1 M cells, about 55 MB).
DISK_CACHE_MAX_CELLS = 2_000_000


def _cache_dir() -> Optional[Path]:
    where = os.environ.get(CACHE_ENV)
    if where is not None:
        return None if where.strip().lower() in ("", "off", "0", "no", "false") else Path(where)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ompl-field"


def _demo_cache_key(cell_size: float) -> str:
    """Changes whenever anything that makes the demo field may have: this package's code,
    the sample file, numpy, rasterio (GDAL's reprojection) and the cache's format. Only
    files are looked at (``stat``), nothing is imported."""
    import hashlib
    import importlib.util

    from .demo_cache import FORMAT

    h = hashlib.sha256(f"demo-v4 {cell_size!r} {FORMAT} {np.__version__}".encode())
    here = Path(__file__).resolve().parent
    files = sorted(here.glob("*.py")) + sorted(here.glob("*/*.py"))
    for pkg, rel in (("matplotlib", "mpl-data/sample_data/jacksboro_fault_dem.npz"), ("rasterio", "__init__.py")):
        spec = importlib.util.find_spec(pkg)
        locations = list(spec.submodule_search_locations or []) if spec is not None else []
        files += [Path(loc) / rel for loc in locations[:1]]
    for f in files:
        try:
            st = f.stat()
        except OSError:
            continue
        h.update(f"{f}:{st.st_size}:{st.st_mtime_ns};".encode())
    return h.hexdigest()[:24]


def _demo_cache_path(d: Path, cell_size: float) -> tuple[Path, str]:
    """The cache file for ``cell_size`` and the prefix of every file this installation
    (this package folder) keeps for it: checkouts side by side do not evict each other's."""
    import hashlib

    where = hashlib.sha256(str(Path(__file__).resolve().parent).encode()).hexdigest()[:8]
    prefix = f"jacksboro-{cell_size:g}m-{where}-"
    return d / f"{prefix}{_demo_cache_key(cell_size)}.npz", prefix


def _demo_from_disk(cell_size: float) -> Optional[FieldModel]:
    """The demo field built by an earlier process (and its demo points), or None (no
    cache, or a file that is not a valid cache file: see :mod:`ompl_field.demo_cache`)."""
    from .demo_cache import load_field, usable_dir

    d = _cache_dir()
    if d is None or not d.is_dir() or not usable_dir(d):
        return None
    got = load_field(_demo_cache_path(d, cell_size)[0])
    if got is None:
        return None
    field, points = got
    _DEMO_POINTS[field.fingerprint] = points
    return field


def _demo_to_disk(cell_size: float, field: FieldModel) -> None:
    """Keep ``field`` (with its filled elevation, fingerprint, CRS labels and demo points)
    for later processes; a cache that cannot be written is skipped."""
    from .demo_cache import save_field, usable_dir

    d = _cache_dir()
    if d is None or not usable_dir(d):
        return
    path, prefix = _demo_cache_path(d, cell_size)
    try:
        for pattern in (f"{prefix}*.pickle", f"{prefix}*.npz"):  # earlier versions': never read again
            for old in d.glob(pattern):
                if old != path:
                    old.unlink(missing_ok=True)
        for which in ("crs", "source_crs"):  # kept in the file: a plan names the CRS without rasterio
            field._crs_label(which)
        field.z_filled
        save_field(path, field, demo_points(field))
    except (OSError, ValueError) as exc:  # a read-only or full disk, a field the format cannot hold
        _logger.info("demo cache %s not written: %s", path, exc)


@lru_cache(maxsize=4)
def _demo_cached(cell_size: float) -> FieldModel:
    """The demo field at ``cell_size``: from this process's cache, else from the disk cache
    (:data:`CACHE_ENV`), else built (:func:`_demo_built`) and kept in both."""
    f = _demo_from_disk(cell_size)
    if f is None:
        f = _demo_built(cell_size)
        if f.shape[0] * f.shape[1] <= DISK_CACHE_MAX_CELLS:
            f.z_filled  # computed once here too, for the disk copy
            _demo_to_disk(cell_size, f)
    return f


def _demo_built(cell_size: float) -> FieldModel:
    import matplotlib.cbook as cbook
    from affine import Affine
    from rasterio.crs import CRS
    from rasterio.enums import Resampling
    from rasterio.warp import calculate_default_transform, reproject

    # the file's path, loaded here: matplotlib's stub types get_sample_data's loaded result
    # as ndarray | IO, but for .npz it is an NpzFile
    with np.load(cbook.get_sample_data("jacksboro_fault_dem.npz", asfileobj=False)) as d:
        z = d["elevation"].astype(np.float32)  # int16 metres: exact
        dx, dy = float(d["dx"]), float(d["dy"])
        west, north = float(d["xmin"]), float(d["ymin"])  # the file labels the top edge 'ymin'
    rows, cols = z.shape
    src_tf = Affine(dx, 0.0, west, 0.0, -dy, north)
    src_crs = CRS.from_epsg(4326)
    dst_crs = CRS.from_epsg(32616)
    bounds = (west, north - rows * dy, west + cols * dx, north)
    tf, w, h = calculate_default_transform(src_crs, dst_crs, cols, rows, *bounds, resolution=cell_size)
    from ._rasterio_io import check_grid

    check_grid("demo terrain", h, w, cell_size, w * cell_size, h * cell_size, source_cells=rows * cols)
    # in float32, as FieldModel.from_files reprojects a DEM: the field's values, rounded once
    dst = np.full((h, w), np.nan, dtype=np.float32)
    reproject(z, dst, src_transform=src_tf, src_crs=src_crs, dst_transform=tf, dst_crs=dst_crs,
              resampling=Resampling.bilinear, src_nodata=np.nan, dst_nodata=np.nan)
    lc = landcover_from_terrain(dst, cell_size)
    lc = np.where(np.isfinite(dst), lc, np.int16(-1))
    f = FieldModel(dst, lc, PAPER_FRICTION, float(cell_size), Affine(cell_size, 0, tf.c, 0, -cell_size, tf.f),
                   dst_crs, name=f"jacksboro-demo@{cell_size:g}m", landcover_nodata=-1, copy=False)
    # computed once here, shared by every copy demo_field hands out (as is whatever a copy
    # computes on first use: z_filled, gradient, ...)
    f.fingerprint
    return f


def demo_field(cell_size: float = 90.0) -> FieldModel:
    """The embedded Jacksboro fault terrain in UTM 16N at ``cell_size`` metres (synthetic landcover).

    Each call returns its own FieldModel; they share the (read-only) arrays of one cached
    field, so nothing done to one result reaches another."""
    s = as_real(cell_size)  # any real number type; not a bool
    if s is None or not (math.isfinite(s) and s > 0):
        raise RasterError(f"cell_size must be a positive finite number of metres, got {cell_size!r}")
    f = copy.copy(_demo_cached(s))
    f.friction_table = dict(f.friction_table)
    f.class_names = dict(f.class_names)
    return f


def synthetic_field(rows: int = 64, cols: int = 64, cell_size: float = 30.0, seed: int = 0,
                    relief_m: float = 300.0, smooth: float = 4.0, crs: Optional[str] = "EPSG:32616") -> FieldModel:
    """Seeded smooth random terrain with landcover from :func:`landcover_from_terrain`."""
    from scipy.ndimage import gaussian_filter

    if rows < 2 or cols < 2:
        raise ValueError(f"rows and cols must be at least 2, got {rows}x{cols}")
    rng = np.random.default_rng(seed)
    z = gaussian_filter(rng.standard_normal((rows, cols)), smooth, mode="reflect")
    z = (z - z.min()) / max(z.max() - z.min(), 1e-12) * relief_m + 200.0
    lc = landcover_from_terrain(z, cell_size)  # from the float64 terrain, before it is rounded to float32
    return FieldModel.from_arrays(z, lc, cell_size, "paper", crs=crs, name=f"synthetic-seed{seed}")
