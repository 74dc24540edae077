"""The terrain model: elevation, landcover class, friction and passability on one grid.

Raster rules, written down where they are used:

- arrays are indexed ``[row, col]``; row 0 is the northern edge (north up);
- cells are square, ``cell_size`` metres on a side, in a metric CRS;
- a cell is impassable where the DEM has nodata (stored as NaN), where landcover is
  nodata or maps to ``None`` in the friction table, and everywhere outside the raster;
- map coordinates are ``(x, y)`` = (easting, northing); a cell's coordinates are those of
  its centre. Without a transform, cell ``(row, col)`` has its centre at
  ``x = (col + 0.5) * cell_size``, ``y = (rows - row - 0.5) * cell_size``.
"""

from __future__ import annotations

import hashlib
import logging
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np

from .errors import FrictionError, OutOfBoundsError, RasterError
from .friction import PAPER_CLASSES, WORLDCOVER_CLASSES, FrictionTable, load_friction

__all__ = ["FieldModel"]

log = logging.getLogger("ompl_field")


def _frozen(a: np.ndarray) -> np.ndarray:
    """``a`` marked read-only (``a`` is an array the field owns: nobody else holds it writeable)."""
    a.flags.writeable = False
    return a


def _affine(cell_size: float, rows: int, left: float = 0.0, bottom: float = 0.0):
    from affine import Affine

    return Affine(cell_size, 0.0, left, 0.0, -cell_size, bottom + rows * cell_size)


class FieldModel:
    """Elevation, landcover and friction on one north-up grid of square metric cells.

    Use :meth:`from_arrays` or :meth:`from_files` rather than the constructor.

    A field is read-only after construction: every array it exposes (``elevation``,
    ``landcover``, ``friction``, ``passable``, ``z_filled``, ``gradient``) is its own copy
    with ``flags.writeable = False``, so an assignment into one raises ValueError, and
    the arrays cannot be rebound. Make a new field for new content; :attr:`fingerprint`
    identifies the content (lattices are shared by it).

    ``landcover_name`` (default ``name``) names the landcover's source in errors.
    """

    def __init__(self, elevation: np.ndarray, landcover: np.ndarray, friction: FrictionTable,
                 cell_size: float, transform: Any = None, crs: Any = None,
                 class_names: Optional[Mapping[int, str]] = None, name: str = "field",
                 landcover_nodata: Optional[int] = None, landcover_name: Optional[str] = None) -> None:
        z = np.array(elevation, dtype=np.float64)  # a copy: the caller keeps theirs
        lc = np.asarray(landcover)
        if z.ndim != 2 or z.shape[0] < 2 or z.shape[1] < 2:
            raise RasterError(f"{name}: elevation must be a 2-D array of at least 2x2 cells, got shape {z.shape}")
        if lc.shape != z.shape:
            raise RasterError(f"{name}: landcover shape {lc.shape} differs from elevation shape {z.shape}")
        if not (isinstance(cell_size, (int, float)) and math.isfinite(cell_size) and cell_size > 0):
            raise RasterError(f"{name}: cell_size must be a positive number of metres, got {cell_size}")
        if not np.issubdtype(lc.dtype, np.integer):
            if not np.all(np.isfinite(lc) & (lc == np.round(lc))):
                raise RasterError(f"{name}: landcover classes must be integer codes")
            lc = lc.astype(np.int64)
        lc = lc.astype(np.int64)  # a copy
        self.name = name
        self._elevation = _frozen(z)
        self._landcover = _frozen(lc)
        self.cell_size = float(cell_size)
        self.transform = transform if transform is not None else _affine(self.cell_size, z.shape[0])
        self.crs = crs
        self.friction_table: FrictionTable = dict(friction)
        valid_lc = np.ones(lc.shape, dtype=bool) if landcover_nodata is None else lc != landcover_nodata
        present = np.unique(lc[valid_lc])
        missing = [int(c) for c in present if int(c) not in self.friction_table]
        if missing:
            raise FrictionError(
                f"{landcover_name or name}: landcover class code(s) {', '.join(map(str, missing[:12]))}"
                f"{f' and {len(missing) - 12} more' if len(missing) > 12 else ''} "
                f"missing from the friction table "
                f"(it has {', '.join(map(str, sorted(self.friction_table)))})")
        mu = np.full(z.shape, np.nan)
        for code, val in self.friction_table.items():
            if val is not None:
                mu[(lc == code) & valid_lc] = val
        self._friction = _frozen(mu)
        self._passable = _frozen(np.isfinite(z) & np.isfinite(mu))
        if not self._passable.any():
            raise RasterError(f"{name}: no passable cell (all nodata or impassable landcover)")
        if class_names is None:
            codes = set(self.friction_table)
            class_names = PAPER_CLASSES if codes <= set(PAPER_CLASSES) else (
                WORLDCOVER_CLASSES if codes <= set(WORLDCOVER_CLASSES) else {})
        self.class_names = {int(c): class_names.get(int(c), f"class{int(c)}") for c in self.friction_table}
        self.landcover_nodata = landcover_nodata
        self._z_filled: Optional[np.ndarray] = None
        self._grad: Optional[tuple[np.ndarray, np.ndarray]] = None
        self._fingerprint: Optional[str] = None

    def __setstate__(self, state: dict) -> None:
        # unpickled arrays (process pools, Dask workers) come back writeable
        self.__dict__.update(state)
        for v in state.values():
            for a in (v if isinstance(v, tuple) else (v,)):
                if isinstance(a, np.ndarray):
                    a.flags.writeable = False

    # ------------------------------------------------------------------ content (read-only)
    @property
    def elevation(self) -> np.ndarray:
        """Elevation, metres, NaN where the DEM has nodata (read-only)."""
        return self._elevation

    @property
    def landcover(self) -> np.ndarray:
        """Landcover class codes, int64 (read-only)."""
        return self._landcover

    @property
    def friction(self) -> np.ndarray:
        """Friction coefficient per cell, NaN where impassable (read-only)."""
        return self._friction

    @property
    def passable(self) -> np.ndarray:
        """True where a vehicle may stand: DEM data and a passable landcover class (read-only)."""
        return self._passable

    @property
    def fingerprint(self) -> str:
        """A digest of everything a lattice depends on: elevation, landcover, friction, the
        grid shape, the cell size and the friction table. Fields of the same content share
        it (and so their lattices); computed once, as the content cannot change."""
        if self._fingerprint is None:
            h = hashlib.blake2b(digest_size=16)
            for a in (self.elevation, self.landcover, self.friction):
                h.update(np.ascontiguousarray(a).tobytes())
            h.update(repr((self.shape, self.cell_size, sorted(self.friction_table.items(), key=lambda kv: kv[0])))
                     .encode())
            self._fingerprint = h.hexdigest()
        return self._fingerprint

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_arrays(cls, elevation: np.ndarray, landcover: np.ndarray, cell_size: float,
                    friction: Union[str, Path, Mapping, None] = "paper", transform: Any = None,
                    crs: Any = None, name: str = "arrays", nodata: Optional[float] = None) -> "FieldModel":
        """A field from NumPy arrays; ``nodata`` elevation values (and NaN) are impassable.

        ``elevation`` (metres) and ``landcover`` (integer class codes) are ``[row, col]``
        arrays of one shape, row 0 the northern edge, on square cells of ``cell_size``
        metres. ``friction``: ``"paper"`` (Table 1: 1 road .. 6 water), ``"worldcover"``, a
        ``.json``/``.toml`` table, or a mapping of class code to coefficient, ``None``
        marking a class impassable; every class present must be in it (FrictionError).
        Without a ``transform``, cell ``(row, col)`` has its centre at
        ``x = (col + 0.5) * cell_size``, ``y = (rows - row - 0.5) * cell_size`` (origin at
        the lower-left corner); ``crs`` is anything ``rasterio.crs.CRS.from_user_input``
        takes (None: no CRS, so no lon/lat outputs).

        The field keeps copies: later changes to the caller's arrays do not reach it.

        >>> import numpy as np
        >>> import ompl_field as of
        >>> z = np.array([[100.0, 101.0, 102.0], [100.0, 100.5, 101.0], [99.0, 99.5, 100.0]])
        >>> lc = np.array([[1, 2, 2], [1, 7, 2], [1, 1, 3]])
        >>> field = of.FieldModel.from_arrays(z, lc, cell_size=30.0,
        ...                                   friction={1: 0.1, 2: 0.4, 3: 0.5, 7: None})
        >>> field.bounds
        (0.0, 0.0, 90.0, 90.0)
        >>> field.passable.tolist()                 # class 7 is impassable
        [[True, True, True], [True, False, True], [True, True, True]]
        >>> [float(v) for v in field.cell_to_world(2, 1)], field.world_to_cell(45.0, 80.0)
        ([45.0, 15.0], (0, 1))
        """
        z = np.asarray(elevation, dtype=np.float64)
        if nodata is not None:
            z = np.where(z == nodata, np.nan, z)  # a new array: the caller's stays as it was
        if crs is not None:
            from rasterio.crs import CRS

            crs = CRS.from_user_input(crs)
        return cls(z, landcover, load_friction(friction), cell_size, transform, crs, name=name)

    @classmethod
    def from_files(cls, dem: Union[str, Path], landcover: Union[str, Path],
                   friction: Union[str, Path, Mapping, None] = "paper",
                   cell_size: Optional[float] = None) -> "FieldModel":
        """Read a DEM and a landcover GeoTIFF (any GDAL raster) through rasterio.

        The DEM defines the grid; a geographic DEM is reprojected to its local UTM zone
        (bilinear), non-square cells are resampled to square ones, and the landcover is
        aligned to the DEM grid with nearest-neighbour resampling.
        """
        from ._rasterio_io import read_field

        return read_field(cls, Path(dem), Path(landcover), load_friction(friction), cell_size)

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int]:
        return self.elevation.shape  # type: ignore[return-value]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(left, bottom, right, top) in map units, as rasterio."""
        t = self.transform
        rows, cols = self.shape
        return (t.c, t.f - rows * self.cell_size, t.c + cols * self.cell_size, t.f)

    def contains(self, x: float, y: float) -> bool:
        left, bottom, right, top = self.bounds
        return left <= x < right and bottom < y <= top

    def world_to_cell(self, x: float, y: float, what: str = "point") -> tuple[int, int]:
        """(row, col) of the cell containing ``(x, y)``; raises OutOfBoundsError outside."""
        if not (math.isfinite(x) and math.isfinite(y)) or not self.contains(x, y):
            left, bottom, right, top = self.bounds
            raise OutOfBoundsError(
                f"{what} ({x:.6g}, {y:.6g}) is outside the raster bounds "
                f"x [{left:.6g}, {right:.6g}], y [{bottom:.6g}, {top:.6g}]")
        left, _, _, top = self.bounds
        col = min(int((x - left) // self.cell_size), self.shape[1] - 1)
        row = min(int((top - y) // self.cell_size), self.shape[0] - 1)
        return row, col

    def cell_to_world(self, row, col):
        """Map coordinates of cell centres (works on scalars and arrays)."""
        left, _, _, top = self.bounds
        return left + (np.asarray(col) + 0.5) * self.cell_size, top - (np.asarray(row) + 0.5) * self.cell_size

    def cells_of(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised (row, col, inside) of points; rows/cols are clipped where outside."""
        left, bottom, right, top = self.bounds
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        inside = (x >= left) & (x < right) & (y > bottom) & (y <= top)
        col = np.clip(np.floor((x - left) / self.cell_size), 0, self.shape[1] - 1).astype(np.int64)
        row = np.clip(np.floor((top - y) / self.cell_size), 0, self.shape[0] - 1).astype(np.int64)
        return row, col, inside

    # ------------------------------------------------------------------ lookups
    @property
    def z_filled(self) -> np.ndarray:
        """Elevation with nodata replaced by the nearest valid value (for interpolation only)."""
        if self._z_filled is None:
            z = self.elevation
            bad = ~np.isfinite(z)
            if bad.any():
                from scipy.ndimage import distance_transform_edt

                idx = distance_transform_edt(bad, return_distances=False, return_indices=True)
                z = z[tuple(idx)]
            self._z_filled = _frozen(np.ascontiguousarray(z))
        return self._z_filled

    def elevation_at(self, x, y) -> np.ndarray:
        """Bilinear elevation between cell centres (exact at centres), metres."""
        zf = self.z_filled
        left, _, _, top = self.bounds
        fc = (np.asarray(x, dtype=np.float64) - left) / self.cell_size - 0.5
        fr = (top - np.asarray(y, dtype=np.float64)) / self.cell_size - 0.5
        rows, cols = self.shape
        fc = np.clip(fc, 0.0, cols - 1.0)
        fr = np.clip(fr, 0.0, rows - 1.0)
        c0 = np.minimum(np.floor(fc).astype(np.int64), cols - 2)
        r0 = np.minimum(np.floor(fr).astype(np.int64), rows - 2)
        tc = fc - c0
        tr = fr - r0
        z00 = zf[r0, c0]
        z01 = zf[r0, c0 + 1]
        z10 = zf[r0 + 1, c0]
        z11 = zf[r0 + 1, c0 + 1]
        top_row = z00 + (z01 - z00) * tc
        bot_row = z10 + (z11 - z10) * tc
        return top_row + (bot_row - top_row) * tr

    @property
    def gradient(self) -> tuple[np.ndarray, np.ndarray]:
        """Horn's gradient ``(dz/dx east, dz/dy north)`` per cell (edges replicate)."""
        if self._grad is None:
            z = np.pad(self.z_filled, 1, mode="edge")
            s = self.cell_size
            a, b, c = z[:-2, :-2], z[:-2, 1:-1], z[:-2, 2:]
            d, f = z[1:-1, :-2], z[1:-1, 2:]
            g, h, i = z[2:, :-2], z[2:, 1:-1], z[2:, 2:]
            gx = ((c + 2 * f + i) - (a + 2 * d + g)) / (8 * s)
            gy = ((a + 2 * b + c) - (g + 2 * h + i)) / (8 * s)  # row 0 is north
            self._grad = (_frozen(np.ascontiguousarray(gx)), _frozen(np.ascontiguousarray(gy)))
        return self._grad

    @property
    def mu_min(self) -> float:
        """Smallest friction of a passable class present in the raster."""
        return float(np.nanmin(self.friction[self.passable]))

    def class_name_at(self, row: int, col: int) -> str:
        code = int(self.landcover[row, col])
        return self.class_names.get(code, f"class{code}")

    def describe_cell(self, row: int, col: int) -> str:
        if not np.isfinite(self.elevation[row, col]):
            return "a nodata DEM cell"
        code = int(self.landcover[row, col])
        if self.landcover_nodata is not None and code == self.landcover_nodata:
            return "a nodata landcover cell"
        return f"a {self.class_name_at(row, col)} cell (class {code})"

    def resampled(self, cell_size: float) -> "FieldModel":
        """The same field on a coarser or finer square grid (bilinear DEM, nearest landcover)."""
        from ._rasterio_io import resample_field

        return resample_field(self, cell_size)

    def to_geotiffs(self, dem_path: Union[str, Path], landcover_path: Union[str, Path]) -> None:
        """Write the DEM (float32, nodata -9999) and landcover (int16, nodata -1) as GeoTIFFs."""
        from ._rasterio_io import write_field

        write_field(self, Path(dem_path), Path(landcover_path))

    def __repr__(self) -> str:
        rows, cols = self.shape
        return (f"FieldModel({self.name!r}, {rows}x{cols} cells of {self.cell_size:g} m, "
                f"crs={self.crs.to_string() if self.crs is not None else None})")
