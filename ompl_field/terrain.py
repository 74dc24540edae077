"""The terrain model: elevation, landcover class, friction and passability on one grid.

Raster rules, written down where they are used:

- arrays are indexed ``[row, col]``; row 0 is the northern edge (north up);
- cells are square, ``cell_size`` metres on a side, in a metric CRS;
- a cell is impassable where the DEM has nodata (stored as NaN), where landcover is
  nodata or maps to ``None`` in the friction table, and everywhere outside the raster;
- map coordinates are ``(x, y)`` = (easting, northing); a cell's coordinates are those of
  its centre. Without a transform, cell ``(row, col)`` has its centre at
  ``x = (col + 0.5) * cell_size``, ``y = (rows - row - 0.5) * cell_size``;
- elevation is kept in float32, as GeoTIFF DEMs are; every component sees the same
  rounded values (a float64 array given to :meth:`FieldModel.from_arrays` is rounded once);
- landcover is kept as a small-integer class index (uint8, uint16 past 256 classes): each
  index stands for a pair (landcover code, the DEM has data there), and the friction and
  passability of a cell are looked up per index (``mu_lut``, ``pass_lut``).
"""

from __future__ import annotations

import hashlib
import logging
import math
import pickle
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Optional, Union, overload

import numpy as np
from numpy.typing import ArrayLike

from .errors import FrictionError, OutOfBoundsError, RasterError
from .crs import format_bounds, format_xy
from .friction import PRESETS, FrictionTable, load_friction
from .inputs import as_real

if TYPE_CHECKING:
    from affine import Affine

__all__ = ["FieldModel"]

log = logging.getLogger("ompl_field")


def _frozen(a: np.ndarray) -> np.ndarray:
    """``a`` marked read-only (``a`` is an array the field owns: nobody else holds it writeable)."""
    a.flags.writeable = False
    return a


def _affine(cell_size: float, rows: int, left: float = 0.0, bottom: float = 0.0) -> Affine:
    from affine import Affine

    return Affine(cell_size, 0.0, left, 0.0, -cell_size, bottom + rows * cell_size)


class _Kept:
    """A field's CRS or transform as an unpickled field keeps it: its own pickle (``blob``)
    until first use, so that reading a field back (the demo cache, a worker's task) imports
    neither rasterio nor affine when nothing asks for them; then the object the pickle
    makes, as unpickling the object itself would have made it. A live field's is the object
    itself. Copies of a field share it (and so the object, once made), as they shared the
    object. ``label()`` is :func:`ompl_field.crs.crs_label` of a CRS, computed once and
    carried by the pickle once known (the summary line's CRS names need no rasterio)."""

    __slots__ = ("_value", "_blob", "_label", "_make")

    def __init__(self, value: Any = None, blob: Optional[bytes] = None, label: Optional[str] = None,
                 make: Optional[Callable[[], Any]] = None) -> None:
        self._value = value
        self._blob = blob
        self._label = label
        self._make = make

    def get(self) -> Any:
        blob = self._blob
        if blob is not None:
            self._value = pickle.loads(blob)
            self._blob = None
        make = self._make
        if make is not None:
            self._value = make()
            self._make = None
        return self._value

    def label(self) -> Optional[str]:
        if self._label is None:
            from .crs import crs_label

            self._label = crs_label(self.get())
        return self._label

    def __reduce__(self) -> tuple:
        blob = self._blob if self._blob is not None else pickle.dumps(self.get(), protocol=pickle.HIGHEST_PROTOCOL)
        return (_Kept, (None, blob, self._label))


def _kept(value: Any) -> Optional[_Kept]:
    return None if value is None else _Kept(value)


def deferred_value(make: Callable[[], Any], label: Optional[str] = None) -> Any:
    """A field's CRS or transform (an entry of its ``__getstate__``) that ``make()`` makes
    on first use, with its :func:`ompl_field.crs.crs_label` already known: how a field read
    back from data (the demo cache) keeps rasterio and affine unimported until asked."""
    return _Kept(None, None, label, make)


def _origin(transform: Any) -> Optional[tuple]:
    """``(c, f)`` of an affine transform (its top-left corner, what :attr:`FieldModel.bounds`
    reads), or None for an object without them."""
    try:
        return (transform.c, transform.f)
    except AttributeError:
        return None


#: Landcover code ranges up to this many values are indexed through a table over the range
#: (one pass, no sort); wider ones through the sorted distinct codes.
_CODE_TABLE_MAX = 1 << 20
#: Most classes (pairs of landcover code and DEM data) a field holds: a uint16 index, with
#: one value to spare (resampling marks uncovered cells with it).
MAX_CLASSES = (1 << 16) - 1


def _class_pairs(z: np.ndarray, lc: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(class_index, codes, has_data)``: the index per cell (uint8, or uint16 past 256
    classes) of the pairs (landcover code, the DEM has data) present, sorted by code then
    data, and each index's code (int64) and DEM data flag (bool). No whole-grid
    temporaries (a sorted copy of the landcover for code ranges over ``_CODE_TABLE_MAX``)."""
    from ._terrain_kernel import class_pairs

    lo, hi = int(lc.min()), int(lc.max())
    # codes by their offset from the smallest (a table over the code range), or by binary
    # search in the sorted distinct codes (wide code ranges)
    distinct = None if hi - lo < _CODE_TABLE_MAX else np.unique(lc)
    seen = np.zeros((hi - lo + 1 if distinct is None else distinct.shape[0], 2), dtype=np.bool_)
    class_pairs(lc, z, np.int64(lo), distinct, seen, None)
    pos, has = np.nonzero(seen)
    codes = pos.astype(np.int64) + lo if distinct is None else distinct[pos].astype(np.int64)
    k = codes.shape[0]
    if k > MAX_CLASSES:
        raise RasterError(f"{name}: {k} distinct pairs of landcover code and DEM data, at most {MAX_CLASSES} "
                          "are supported")
    dtype = np.uint8 if k <= 256 else np.uint16
    slot = np.zeros(seen.shape, dtype=dtype)
    slot[pos, has] = np.arange(k, dtype=dtype)
    out = np.empty(z.shape, dtype=dtype)
    class_pairs(lc, z, np.int64(lo), distinct, slot, out)
    return out, codes, has.astype(np.bool_)


def _nearest_fill(z: np.ndarray) -> np.ndarray:
    """``z`` with its non-finite cells replaced by the nearest finite cell's value (scipy's
    exact Euclidean feature transform, its tie-breaking), computed on the bounding box of
    the nodata cells grown by one cell (the nearest valid cells of a nodata cell are
    4-neighbours of nodata cells, so they lie in it): int32 indices of that box only."""
    from scipy import ndimage

    bad = ~np.isfinite(z)
    rows_bad = np.flatnonzero(bad.any(axis=1))
    cols_bad = np.flatnonzero(bad.any(axis=0))
    r0, r1 = max(int(rows_bad[0]) - 1, 0), min(int(rows_bad[-1]) + 2, z.shape[0])
    c0, c1 = max(int(cols_bad[0]) - 1, 0), min(int(cols_bad[-1]) + 2, z.shape[1])
    sub = np.ascontiguousarray(bad[r0:r1, c0:c1])
    del bad
    ft = np.zeros((2,) + sub.shape, dtype=np.int32)
    try:  # the transform itself, without the public wrapper's int64 copy of the mask
        ndimage._nd_image.euclidean_feature_transform(sub.view(np.int8), None, ft)
    except (AttributeError, TypeError):  # pragma: no cover - another scipy
        ndimage.distance_transform_edt(sub, return_distances=False, return_indices=True, indices=ft)
    out = z.copy()
    zs = z[r0:r1, c0:c1]
    out[r0:r1, c0:c1][sub] = zs[ft[0][sub], ft[1][sub]]
    return out


def _metric_crs(crs: Any, name: str) -> Any:
    """``crs`` as a rasterio CRS whose units are metres, as the cell size is: RasterError
    for a geographic CRS (degrees) or one in feet."""
    from .crs import as_crs, crs_label

    out = as_crs(crs, "crs")
    if out.is_geographic:
        raise RasterError(f"{name}: crs {crs_label(out)} is geographic (degrees), but the cells are cell_size "
                          "metres on a side: give the grid's projected CRS (e.g. its UTM zone, "
                          "ompl_field.crs.utm_crs_for(lon, lat)), or read a lon/lat DEM with "
                          "FieldModel.from_files, which reprojects it")
    factor = out.linear_units_factor[1] if out.is_projected and out.linear_units_factor else 1.0
    if abs(factor - 1.0) > 1e-9:
        raise RasterError(f"{name}: crs {crs_label(out)} is in {out.linear_units}, but the cells are cell_size "
                          "metres on a side: give a CRS in metres")
    return out


def _check_numeric(a: Any, what: str, name: str, need: str = "numbers") -> None:
    """RasterError unless ``a`` is an array (or array-like) of real numbers, integers or
    floats: not bools, strings, objects or complex numbers."""
    dtype = (a if isinstance(a, np.ndarray) else np.asarray(a)).dtype
    if dtype.kind not in "iuf":
        raise RasterError(f"{name}: {what} must be an array of {need}, got dtype {dtype}")


class FieldModel:
    """Elevation, landcover and friction on one north-up grid of square metric cells.

    Use :meth:`from_arrays` or :meth:`from_files` rather than the constructor.

    What a field stores (5 bytes a cell; all read-only, C-contiguous):

    - ``elevation``: float32, NaN where the DEM has nodata; ``z_filled`` the same with
      nodata filled by the nearest valid value (the same object when there is no nodata);
    - ``class_index``: uint8 (uint16 past 256 classes), an index per cell into the tables
      ``class_codes`` (int64 landcover code), ``mu_lut`` (float64 friction, NaN where
      impassable: impassable class, landcover nodata or DEM nodata) and ``pass_lut``
      (bool). Each index stands for a pair (landcover code, the DEM has data there), so
      ``passable == pass_lut[class_index]`` and ``friction == mu_lut[class_index]``.

    ``landcover`` (int64 codes), ``friction`` (float64), ``passable`` (bool) and
    ``gradient`` (Horn's, two float64 arrays) are whole-grid views computed on first use
    and kept (shared by copies of the field); the planning code looks cells up instead
    (:meth:`passable_at`, :meth:`friction_at`, :meth:`gradient_at`).

    A field is read-only after construction: every array it exposes is its own, with
    ``flags.writeable = False``, so an assignment into one raises ValueError, and the
    arrays cannot be rebound. Make a new field for new content; :attr:`fingerprint`
    identifies the content (lattices are shared by it).

    ``landcover_name`` (default ``name``) names the landcover's source in errors.
    ``crs`` is the metric working CRS the grid is in; ``source_crs`` (default ``crs``) the
    CRS of the DEM file it was read from (e.g. EPSG:4326 for a lon/lat DEM).
    ``copy=False`` lets the field take ``elevation`` (float32, C-contiguous) as its own
    instead of copying it: for arrays nobody else holds (the raster readers').
    """

    def __init__(self, elevation: np.ndarray, landcover: np.ndarray, friction: FrictionTable,
                 cell_size: float, transform: Any = None, crs: Any = None,
                 class_names: Optional[Mapping[int, str]] = None, name: str = "field",
                 landcover_nodata: Optional[int] = None, landcover_name: Optional[str] = None,
                 source_crs: Any = None, copy: bool = True) -> None:
        # float32, rounded once; a copy unless the caller hands the array over
        _check_numeric(elevation, "elevation", name, "numbers (metres)")
        z = (np.array(elevation, dtype=np.float32, order="C") if copy
             else np.ascontiguousarray(elevation, dtype=np.float32))
        lc = np.asarray(landcover)
        _check_numeric(lc, "landcover", name, "integer class codes")
        if z.ndim != 2 or z.shape[0] < 2 or z.shape[1] < 2:
            raise RasterError(f"{name}: elevation must be a 2-D array of at least 2x2 cells, got shape {z.shape}")
        if lc.shape != z.shape:
            raise RasterError(f"{name}: landcover shape {lc.shape} differs from elevation shape {z.shape}")
        s = as_real(cell_size)
        if s is None or not (math.isfinite(s) and s > 0):
            raise RasterError(f"{name}: cell_size must be a positive finite number of metres, got {cell_size!r}")
        if not np.issubdtype(lc.dtype, np.integer):
            if not np.all(np.isfinite(lc) & (lc == np.round(lc))):
                raise RasterError(f"{name}: landcover classes must be integer codes")
            lc = lc.astype(np.int64)
        lc = np.ascontiguousarray(lc)
        self.name = name
        self.cell_size = s
        self.transform = transform if transform is not None else _affine(self.cell_size, z.shape[0])
        self._crs = _kept(crs)
        # the same kept object as crs by default, so that source_crs is crs, also unpickled
        self._source_crs = _kept(source_crs) if source_crs is not None else self._crs
        self.friction_table: FrictionTable = dict(friction)
        index, codes, has = _class_pairs(z, lc, name)
        del lc
        valid_lc = np.ones(codes.shape, dtype=bool) if landcover_nodata is None else codes != landcover_nodata
        missing = sorted({int(c) for c in codes[valid_lc] if int(c) not in self.friction_table})
        if missing:
            raise FrictionError(
                f"{landcover_name or name}: landcover class code(s) {', '.join(map(str, missing[:12]))}"
                f"{f' and {len(missing) - 12} more' if len(missing) > 12 else ''} "
                f"missing from the friction table "
                f"(it has {', '.join(map(str, sorted(self.friction_table)))})")
        mu = np.full(codes.shape, np.nan)
        for i, (code, ok_lc, ok_z) in enumerate(zip(codes.tolist(), valid_lc.tolist(), has.tolist())):
            val = self.friction_table.get(code) if ok_lc and ok_z else None
            if val is not None and math.isfinite(val):
                mu[i] = val
        self._elevation = _frozen(z)
        self._class_index = _frozen(index)
        self._class_codes = _frozen(codes)
        self._mu_lut = _frozen(mu)
        self._pass_lut = _frozen(np.isfinite(mu))
        self._has_nodata = not bool(has.all())
        if not self._pass_lut.any():
            raise RasterError(f"{name}: no passable cell (all nodata or impassable landcover)")
        if class_names is None:  # the table's own names (a preset's, a table file's), else a preset's by its codes
            table_codes = set(self.friction_table)
            class_names = dict(getattr(friction, "names", None) or {})
            if not class_names:
                class_names = next((names for _, names in PRESETS.values() if table_codes <= set(names)), {})
        self.class_names = {int(c): class_names.get(int(c), f"class{int(c)}") for c in self.friction_table}
        self.landcover_nodata = landcover_nodata
        #: (left, bottom, right, top) of the DEM file in its own CRS (``source_crs``), for
        #: messages; None for a field made from arrays
        self.source_bounds: Optional[tuple] = None
        #: whole-grid arrays computed on first use (z_filled, gradient, friction, passable,
        #: landcover) and the fingerprint; one dict shared by the copies of a field
        #: (``copy.copy``), as their content is the same
        self._lazy: dict = {}

    def __copy__(self) -> "FieldModel":
        # a copy shares the content and what was computed from it (the ``_lazy`` dict)
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        return new

    def __getstate__(self) -> dict:
        # a pickle carries the content, not the whole-grid views computed from it; the CRS
        # and transform go as their own pickles (_Kept), made into objects on first use
        state = dict(self.__dict__)
        state["_lazy"] = {k: v for k, v in self._lazy.items() if k == "fingerprint"}
        return state

    def __setstate__(self, state: dict) -> None:
        state = dict(state)
        if "transform" in state:  # a pickle of the layout that kept the objects themselves
            crs = state.pop("crs", None)
            source_crs = state.pop("source_crs", None)
            state["_crs"] = _kept(crs)
            state["_source_crs"] = state["_crs"] if source_crs is crs else _kept(source_crs)
            transform = state.pop("transform")
            state["_transform"], state["_origin"] = _kept(transform), _origin(transform)
        # unpickled arrays (process pools, Dask workers) come back writeable
        self.__dict__.update(state)
        for v in list(state.values()) + list(state.get("_lazy", {}).values()):
            for a in (v if isinstance(v, tuple) else (v,)):
                if isinstance(a, np.ndarray):
                    a.flags.writeable = False

    def _cached(self, key: str, make: Callable[[], Any]) -> Any:
        got = self._lazy.get(key)
        if got is None:
            got = self._lazy[key] = make()
        return got

    # ------------------------------------------------------------------ georeferencing
    @property
    def transform(self) -> Any:
        """The affine transform of the grid (an ``affine.Affine``, as rasterio's), north up."""
        kept = self._transform
        return None if kept is None else kept.get()

    @transform.setter
    def transform(self, value: Any) -> None:
        self._transform = _kept(value)
        self._origin = _origin(value)

    @property
    def crs(self) -> Any:
        """The metric working CRS the grid is in (a rasterio CRS), or None."""
        kept = self._crs
        return None if kept is None else kept.get()

    @crs.setter
    def crs(self, value: Any) -> None:
        self._crs = _kept(value)

    @property
    def source_crs(self) -> Any:
        """The CRS of the DEM file the field was read from (a geographic DEM is planned on in
        its UTM zone, :attr:`crs`); points on the command line are in this CRS by default."""
        kept = self._source_crs
        return None if kept is None else kept.get()

    @source_crs.setter
    def source_crs(self, value: Any) -> None:
        self._source_crs = _kept(value)

    def _crs_label(self, which: str = "crs") -> Optional[str]:
        """:func:`ompl_field.crs.crs_label` of :attr:`crs` (``which="source_crs"``: of
        :attr:`source_crs`), computed once per CRS; a field read back from a pickle that
        carried it (the demo cache) answers without making the CRS (no rasterio import)."""
        kept = {"crs": self._crs, "source_crs": self._source_crs}[which]
        return None if kept is None else kept.label()

    # ------------------------------------------------------------------ content (read-only)
    @property
    def elevation(self) -> np.ndarray:
        """Elevation, metres, float32, NaN where the DEM has nodata (read-only)."""
        return self._elevation

    @property
    def class_index(self) -> np.ndarray:
        """Class index per cell, uint8 (uint16 past 256 classes), into :attr:`class_codes`,
        :attr:`mu_lut` and :attr:`pass_lut` (read-only)."""
        return self._class_index

    @property
    def class_codes(self) -> np.ndarray:
        """Landcover code of each class index, int64 (read-only)."""
        return self._class_codes

    @property
    def mu_lut(self) -> np.ndarray:
        """Friction of each class index, float64, NaN where impassable (read-only)."""
        return self._mu_lut

    @property
    def pass_lut(self) -> np.ndarray:
        """Passability of each class index, bool (read-only)."""
        return self._pass_lut

    @property
    def landcover(self) -> np.ndarray:
        """Landcover class codes, int64 (read-only; computed on first use and kept)."""
        return self._cached("landcover", lambda: _frozen(self._class_codes[self._class_index]))

    @property
    def friction(self) -> np.ndarray:
        """Friction coefficient per cell, float64, NaN where impassable (read-only; computed
        on first use and kept)."""
        return self._cached("friction", lambda: _frozen(self._mu_lut[self._class_index]))

    @property
    def passable(self) -> np.ndarray:
        """True where a vehicle may stand: DEM data and a passable landcover class (read-only;
        computed on first use and kept)."""
        return self._cached("passable", lambda: _frozen(self._pass_lut[self._class_index]))

    def passable_at(self, row: Any, col: Any) -> Any:
        """:attr:`passable` at cells (scalars or arrays of indices), by lookup."""
        return self._pass_lut[self._class_index[row, col]]

    def friction_at(self, row: Any, col: Any) -> Any:
        """:attr:`friction` at cells (scalars or arrays of indices), by lookup."""
        return self._mu_lut[self._class_index[row, col]]

    def landcover_at(self, row: Any, col: Any) -> Any:
        """:attr:`landcover` at cells (scalars, arrays of indices or slices), by lookup."""
        return self._class_codes[self._class_index[row, col]]

    @property
    def fingerprint(self) -> str:
        """A digest of everything a lattice depends on: elevation, the class index and its
        tables (codes, friction, passability), the grid shape, the cell size and the
        friction table. Fields of the same content share it (and so their lattices);
        computed once, as the content cannot change."""
        def make() -> str:
            h = hashlib.blake2b(digest_size=16)
            for a in (self._elevation, self._class_index, self._class_codes, self._mu_lut, self._pass_lut):
                h.update(repr((a.dtype.str, a.shape)).encode())
                h.update(a.data)  # C-contiguous: the bytes themselves, no copy
            h.update(repr((self.shape, self.cell_size, sorted(self.friction_table.items(), key=lambda kv: kv[0])))
                     .encode())
            return h.hexdigest()

        return self._cached("fingerprint", make)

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
        takes (None: no CRS, so no lon/lat outputs), in metres as ``cell_size`` is: a
        geographic CRS (degrees) or one in feet is a RasterError. ``cell_size`` may be any
        real number type (NumPy scalars too), not a bool; both arrays must hold numbers.

        The field keeps copies: later changes to the caller's arrays do not reach it.
        Elevation is kept in float32, as GeoTIFF DEMs are: float64 input is rounded once
        here, and every component (validators, objectives, Route, lattice) sees the same
        rounded values.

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
        _check_numeric(elevation, "elevation", name, "numbers (metres)")
        z = np.array(elevation, dtype=np.float32, order="C")  # rounded once; the caller's stays as it was
        if nodata is not None:
            z[np.asarray(elevation) == nodata] = np.nan
        if crs is not None:
            crs = _metric_crs(crs, name)
        return cls(z, landcover, load_friction(friction), cell_size, transform, crs, name=name, copy=False)

    @classmethod
    def from_files(cls, dem: Union[str, Path], landcover: Union[str, Path],
                   friction: Union[str, Path, Mapping, None] = "paper",
                   cell_size: Optional[float] = None) -> "FieldModel":
        """Read a DEM and a landcover GeoTIFF (any GDAL raster) through rasterio.

        The DEM defines the grid; a geographic DEM is reprojected to its local UTM zone
        (bilinear; :func:`ompl_field.crs.utm_crs_for`, the DEM's own CRS is kept as
        ``source_crs``), non-square cells are resampled to square ones, and the landcover is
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
        origin = self._origin  # the transform's c, f, read without making it (an unpickled field's)
        if origin is None:
            t = self.transform
            origin = (t.c, t.f)
        c, f = origin
        rows, cols = self.shape
        return (c, f - rows * self.cell_size, c + cols * self.cell_size, f)

    def contains(self, x: float, y: float) -> bool:
        left, bottom, right, top = self.bounds
        return left <= x < right and bottom < y <= top

    def world_to_cell(self, x: float, y: float, what: str = "point") -> tuple[int, int]:
        """(row, col) of the cell containing ``(x, y)``; raises OutOfBoundsError outside."""
        if not (math.isfinite(x) and math.isfinite(y)) or not self.contains(x, y):
            left, bottom, right, top = self.bounds
            raise OutOfBoundsError(f"{what} ({format_xy(x, y)}) is outside the raster bounds "
                                   f"{format_bounds((left, bottom, right, top))}")
        left, _, _, top = self.bounds
        col = min(int((x - left) // self.cell_size), self.shape[1] - 1)
        row = min(int((top - y) // self.cell_size), self.shape[0] - 1)
        return row, col

    @overload
    def cell_to_world(self, row: Union[int, np.integer], col: Union[int, np.integer]) -> tuple[float, float]: ...

    @overload
    def cell_to_world(self, row: ArrayLike, col: ArrayLike) -> tuple[Any, Any]: ...

    def cell_to_world(self, row: ArrayLike, col: ArrayLike) -> tuple[Any, Any]:
        """Map coordinates of cell centres: floats for a cell's row and column, arrays for
        arrays of them."""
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
        """Elevation with nodata replaced by the nearest valid value (for interpolation and
        gradients), float32, read-only; the :attr:`elevation` array itself when the DEM has
        no nodata."""
        def make() -> np.ndarray:
            if not self._has_nodata:
                return self._elevation
            return _frozen(_nearest_fill(self._elevation))

        return self._cached("z_filled", make)

    def elevation_at(self, x: ArrayLike, y: ArrayLike) -> np.ndarray:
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
        # the float32 values in float64: the arithmetic is that of float64 elevations
        z00 = zf[r0, c0].astype(np.float64)
        z01 = zf[r0, c0 + 1].astype(np.float64)
        z10 = zf[r0 + 1, c0].astype(np.float64)
        z11 = zf[r0 + 1, c0 + 1].astype(np.float64)
        top_row = z00 + (z01 - z00) * tc
        bot_row = z10 + (z11 - z10) * tc
        return top_row + (bot_row - top_row) * tr

    @property
    def gradient(self) -> tuple[np.ndarray, np.ndarray]:
        """Horn's gradient ``(dz/dx east, dz/dy north)`` per cell (edges replicate), float64
        (read-only; computed on first use and kept): :func:`ompl_field._physics_kernel.horn`
        at every cell of :attr:`z_filled`, the values :meth:`gradient_at` gives."""
        def make() -> tuple[np.ndarray, np.ndarray]:
            from ._physics_kernel import horn_grid

            gx, gy = np.empty(self.shape), np.empty(self.shape)
            horn_grid(self.z_filled, self.cell_size, gx, gy)
            return _frozen(gx), _frozen(gy)

        return self._cached("gradient", make)

    def gradient_at(self, row: Any, col: Any) -> tuple[np.ndarray, np.ndarray]:
        """:attr:`gradient` at cells (integer arrays of one shape, or broadcastable),
        computed there only; arrays of the broadcast shape."""
        from ._physics_kernel import horn_cells

        r, c = np.broadcast_arrays(np.asarray(row, dtype=np.int64), np.asarray(col, dtype=np.int64))
        shape = r.shape
        r, c = np.ascontiguousarray(r).reshape(-1), np.ascontiguousarray(c).reshape(-1)
        gx, gy = np.empty(r.shape[0]), np.empty(r.shape[0])
        horn_cells(self.z_filled, r, c, self.cell_size, gx, gy)
        return gx.reshape(shape), gy.reshape(shape)

    @property
    def mu_min(self) -> float:
        """Smallest friction of a passable class present in the raster."""
        return float(np.min(self._mu_lut[self._pass_lut]))

    def class_name_at(self, row: int, col: int) -> str:
        code = int(self.landcover_at(row, col))
        return self.class_names.get(code, f"class{code}")

    def describe_cell(self, row: int, col: int) -> str:
        if not np.isfinite(self.elevation[row, col]):
            return "a nodata DEM cell"
        code = int(self.landcover_at(row, col))
        if self.landcover_nodata is not None and code == self.landcover_nodata:
            return "a nodata landcover cell"
        name = self.class_name_at(row, col)
        return f"{'an' if name[:1].lower() in 'aeiou' else 'a'} {name} cell (class {code})"

    def resampled(self, cell_size: float) -> "FieldModel":
        """The same field on a coarser or finer square grid (bilinear DEM, nearest landcover)."""
        from ._rasterio_io import resample_field

        return resample_field(self, cell_size)

    def to_geotiffs(self, dem_path: Union[str, Path], landcover_path: Union[str, Path]) -> None:
        """Write the DEM (float32, nodata -9999) and landcover (int16, nodata -1, or another code
        when the friction table names -1) as GeoTIFFs."""
        from ._rasterio_io import write_field

        write_field(self, Path(dem_path), Path(landcover_path))

    def __repr__(self) -> str:
        rows, cols = self.shape
        return (f"FieldModel({self.name!r}, {rows}x{cols} cells of {self.cell_size:g} m, "
                f"crs={self.crs.to_string() if self.crs is not None else None}"
                + (f", source_crs={self.source_crs.to_string()}" if self.source_crs != self.crs else "") + ")")
