"""Raster IO through rasterio: read, reproject, align, resample and write fields."""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Optional, Protocol, TypeVar, cast

import numpy as np

from .crs import horizontal_crs, utm_crs_for, vertical_units  # a geographic DEM's working CRS; its heights
from .errors import FrictionError, RasterError
from .inputs import as_real, check_regular_file
from .outputs import atomic_write, output_set

if TYPE_CHECKING:
    from rasterio.crs import CRS
    from rasterio.io import DatasetReader

    from .friction import FrictionTable

log = logging.getLogger("ompl_field")


class Grid(Protocol):
    """What this module reads of a field (a :class:`ompl_field.terrain.FieldModel`): the IO
    layer sits below the terrain model and never imports it."""

    name: str
    crs: Any
    source_crs: Any
    transform: Any
    class_names: dict
    friction_table: dict
    landcover_nodata: Optional[int]
    source_bounds: Optional[tuple]

    @property
    def elevation(self) -> np.ndarray: ...

    @property
    def class_index(self) -> np.ndarray: ...

    @property
    def class_codes(self) -> np.ndarray: ...

    @property
    def bounds(self) -> tuple[float, float, float, float]: ...


G = TypeVar("G", bound=Grid)


def _open(path: Path, what: str) -> DatasetReader:
    import rasterio
    from rasterio.errors import RasterioIOError

    if not path.exists():
        raise RasterError(f"{path}: {what} file does not exist")
    # GDAL would block on a FIFO and read a device without end: regular files only
    try:
        check_regular_file(path, f"{what} raster", RasterError)
    except OSError as exc:
        raise RasterError(f"{path}: cannot read {what} raster ({exc.strerror})") from None
    try:
        return rasterio.open(path)
    except RasterioIOError as exc:
        raise RasterError(f"{path}: cannot read {what} raster ({str(exc).splitlines()[0]})") from None


def check_cell_size(cell_size: Any, name: str = "cell_size") -> float:
    """A cell size in metres: a finite positive real number, any of Python's or NumPy's
    types, not a bool (RasterError otherwise)."""
    s = as_real(cell_size)
    if s is None:
        raise RasterError(f"{name} must be a positive number of metres, got {cell_size!r}")
    if not (math.isfinite(s) and s > 0):
        raise RasterError(f"{name} must be a positive finite number of metres, got {cell_size!r}")
    return s


def too_few_cells(s: float, rows: int, cols: int, width_m: float, height_m: float) -> str:
    half = min(width_m, height_m) / 2
    e = 10 ** (math.floor(math.log10(half)) - 1) if half > 0 else 1.0
    return (f"a cell size of {s:g} m leaves {rows}x{cols} cells of the {width_m:.6g} x {height_m:.6g} m "
            f"extent; at least 2x2 are needed (a cell size of at most {math.floor(half / e) * e:g} m)")


def check_grid(name: str, rows: int, cols: int, s: float, width_m: float, height_m: float,
               source_cells: int = 0) -> None:
    """Refuse a grid of fewer than 2x2 cells, or one whose query would not fit in memory
    (GridTooLargeError), before anything of its size is allocated."""
    from .memory import check_grid_memory

    if rows < 2 or cols < 2:
        raise RasterError(f"{name}: {too_few_cells(s, rows, cols, width_m, height_m)}")
    check_grid_memory(rows, cols, s, name, source_cells=source_cells)


#: The landcover code of cells without landcover data (the source's nodata, cells it does
#: not cover) in fields read or resampled here.
LANDCOVER_FILL = -32768


def _read_float32(src: DatasetReader) -> np.ndarray:
    """Band 1 in float32 (GDAL converts while reading: no copy in the file's type), NaN
    where it is masked (nodata, a mask band)."""
    m = src.read(1, masked=True, out_dtype=np.float32)
    z = np.ascontiguousarray(m.data)
    mask = np.ma.getmask(m)
    del m
    if mask is not np.ma.nomask:
        z[mask] = np.nan
    return z


def free_code(table: Any, preferred: int, lo: int = -(1 << 63), hi: int = (1 << 63) - 1) -> int:
    """A landcover code in ``lo``..``hi`` that is no class of the friction table ``table``,
    to mark cells without landcover: ``preferred`` when the table has no such class, else
    the nearest free code below the table's classes (or above them)."""
    if preferred not in table:
        return preferred
    below = min(table) - 1
    if below >= lo:
        return below
    above = max(table) + 1
    if above <= hi:
        return above
    return next(c for c in range(lo, hi + 1) if c not in table)  # pragma: no cover - a table of every code


def landcover_fill(friction: Any) -> int:
    """The code of cells without landcover in a field read with the friction table
    ``friction``: :data:`LANDCOVER_FILL`, unless the table names that code as a class."""
    return free_code(friction, LANDCOVER_FILL)


def _code_dtype(lo: int, hi: int, fill: int = LANDCOVER_FILL) -> np.dtype:
    """The smallest of int16, int32 and int64 holding ``lo``..``hi`` and ``fill``."""
    lo, hi = min(lo, fill), max(hi, fill)
    for t in (np.int16, np.int32):
        info = np.iinfo(t)
        if info.min <= lo and hi <= info.max:
            return np.dtype(t)
    return np.dtype(np.int64)


def _codes_with_fill(lc_src: np.ndarray, no: Optional[np.ndarray], fill: int = LANDCOVER_FILL) -> np.ndarray:
    """The landcover codes in the smallest signed integer type that holds them and
    ``fill`` (int16 for uint8/int8/int16 rasters and the usual fill), with ``fill`` where
    ``no`` (nodata) is set; the raster's own array when its type already is that."""
    if no is not None and no.all():
        return np.full(lc_src.shape, fill, dtype=_code_dtype(fill, fill, fill))
    if no is None:
        lo, hi = int(lc_src.min()), int(lc_src.max())
    else:
        big = np.inf if np.issubdtype(lc_src.dtype, np.floating) else np.iinfo(lc_src.dtype).max
        small = -np.inf if np.issubdtype(lc_src.dtype, np.floating) else np.iinfo(lc_src.dtype).min
        ok = ~no
        lo, hi = int(np.min(lc_src, where=ok, initial=big)), int(np.max(lc_src, where=ok, initial=small))
        del ok
    dtype = _code_dtype(lo, hi, fill)
    if np.issubdtype(lc_src.dtype, np.floating):
        out = np.zeros(lc_src.shape, dtype=dtype)
        np.copyto(out, lc_src, casting="unsafe", where=~no if no is not None else True)
    else:
        out = lc_src.astype(dtype, copy=False)
    if no is not None:
        out[no] = fill
    return out


def _refuse_fill_codes(lc_src: np.ndarray, no: Optional[np.ndarray], nodata: Any, fill: int, landcover: Path,
                      friction: Any) -> None:
    """FrictionError when a landcover cell with data holds the code ``fill`` (which marks
    cells without landcover, and so is no class of the friction table): that code is
    missing from the table, and would otherwise be read as nodata. No whole-grid
    temporary unless the raster's codes span ``fill`` and its nodata value is another."""
    kind = lc_src.dtype
    info = np.finfo(kind) if np.issubdtype(kind, np.floating) else np.iinfo(kind)
    if not info.min <= fill <= info.max or nodata == fill:  # (every cell holding the nodata value is nodata)
        return
    if np.issubdtype(kind, np.integer) and not lc_src.min() <= fill <= lc_src.max():
        return
    hit = lc_src == fill
    if no is not None:
        hit &= ~no
    if hit.any():
        raise FrictionError(f"{landcover}: landcover class code(s) {fill} missing from the friction table "
                            f"(it has {', '.join(map(str, sorted(friction)))})")


#: GDAL's block cache while a field is read, in MB: each band is read whole, once, so a
#: cache would only keep a copy of the file's blocks (by default up to 5 % of the RAM).
READ_CACHE_MB = 16


def read_field(cls: Callable[..., G], dem: Path, landcover: Path, friction: FrictionTable,
               cell_size: Optional[float]) -> G:
    import rasterio

    with rasterio.Env(GDAL_CACHEMAX=READ_CACHE_MB):
        return _read_field(cls, dem, landcover, friction, cell_size)


def _read_field(cls: Callable[..., G], dem: Path, landcover: Path, friction: FrictionTable,
                cell_size: Optional[float]) -> G:
    from rasterio.enums import Resampling
    from rasterio.warp import calculate_default_transform, reproject, transform_bounds

    if cell_size is not None:
        cell_size = check_cell_size(cell_size)
    with _open(dem, "DEM") as src:
        if src.crs is None:
            raise RasterError(f"{dem}: DEM has no CRS (georeference it, e.g. gdal_edit.py -a_srs)")
        # the elevations' unit (the vertical CRS, else the band's units), the grid's CRS its horizontal part
        z_factor, z_unit = vertical_units(src.crs, (src.units or (None,))[0], f"{dem}: DEM")
        src_crs, src_tf = horizontal_crs(src.crs), src.transform
        src_h, src_w = src.height, src.width
        if src_h < 2 or src_w < 2:
            raise RasterError(f"{dem}: DEM must have at least 2x2 cells, has {src_h}x{src_w}")
        if abs(src_tf.b) > 1e-12 or abs(src_tf.d) > 1e-12:
            raise RasterError(f"{dem}: rotated rasters are not supported")
        src_bounds = src.bounds

    dst_crs = src_crs
    if src_crs.is_geographic:
        cx, cy = (src_bounds.left + src_bounds.right) / 2, (src_bounds.bottom + src_bounds.top) / 2
        lon, lat = cx, cy
        if not src_crs.to_epsg() == 4326:
            from rasterio.warp import transform as wtransform

            xs, ys = wtransform(src_crs, "EPSG:4326", [cx], [cy])
            lon, lat = xs[0], ys[0]
        dst_crs = utm_crs_for(lon, lat)
        log.info("%s: geographic CRS %s, reprojecting to %s", dem, src_crs, dst_crs)
    else:
        unit_factor = src_crs.linear_units_factor[1] if src_crs.linear_units_factor else 1.0
        if abs(unit_factor - 1.0) > 1e-9:
            raise RasterError(f"{dem}: DEM CRS units are not metres ({src_crs.linear_units})")
    square = abs(abs(src_tf.a) - abs(src_tf.e)) <= 1e-6 * abs(src_tf.a) and src_tf.e < 0
    resample = not (dst_crs == src_crs and square and cell_size is None)
    if not resample:
        s = abs(src_tf.a)
        check_grid(str(dem), src_h, src_w, s, src_w * s, src_h * s)
    else:
        t0, w0, h0 = calculate_default_transform(src_crs, dst_crs, src_w, src_h, *src_bounds)
        if cell_size is None:
            cell_size = float(min(abs(t0.a), abs(t0.e)))
        s = float(cell_size)
        tf, w, h = calculate_default_transform(src_crs, dst_crs, src_w, src_h, *src_bounds, resolution=s)
        # before reading anything: the extent in the working CRS is that of the default grid
        check_grid(str(dem), h, w, s, w0 * abs(t0.a), h0 * abs(t0.e), source_cells=src_h * src_w)
    with _open(dem, "DEM") as src:
        try:
            z = _read_float32(src)
        except Exception as exc:  # rasterio raises several types for corrupt blocks
            raise RasterError(f"{dem}: cannot read DEM band 1 ({exc})") from None
        if z_factor != 1.0:
            z *= np.float32(z_factor)
            log.info("%s: elevations in %s, converted to metres", dem, z_unit)
    if not resample:
        tf, dst = src_tf, z
    else:
        dst = np.full((h, w), np.nan, dtype=np.float32)
        reproject(z, dst, src_transform=src_tf, src_crs=src_crs, dst_transform=tf, dst_crs=dst_crs,
                  resampling=Resampling.bilinear, src_nodata=np.nan, dst_nodata=np.nan)
        del z
    rows, cols = dst.shape

    with _open(landcover, "landcover") as lsrc:
        if lsrc.crs is None:
            raise RasterError(f"{landcover}: landcover has no CRS")
        lb = transform_bounds(lsrc.crs, dst_crs, *lsrc.bounds)
        left, top = tf.c, tf.f
        right, bottom = left + cols * s, top - rows * s
        if lb[0] >= right or lb[2] <= left or lb[1] >= top or lb[3] <= bottom:
            raise RasterError(f"{landcover}: landcover does not overlap the DEM {dem}")
        lc, fill = _landcover_on_grid(lsrc, landcover, (rows, cols), tf, dst_crs, friction)
    from affine import Affine

    tf = Affine(s, 0.0, tf.c, 0.0, -s, tf.f)
    field = cls(dst, lc, friction, s, tf, dst_crs, name=str(dem), landcover_nodata=fill,
                landcover_name=str(landcover), source_crs=src_crs, copy=False)
    field.source_bounds = tuple(map(float, src_bounds))  # the file's own extent, in its CRS (messages)
    if z_factor != 1.0:
        setattr(field, "vertical_units", z_unit)  # (the command line's field summary names the conversion)
    return field


def _landcover_on_grid(lsrc: DatasetReader, landcover: Path, shape: tuple[int, int], tf: Any,
                       dst_crs: Any, friction: Any) -> tuple[np.ndarray, int]:
    """The landcover's codes on the DEM's grid (nearest) and the code that marks cells
    without landcover (:func:`landcover_fill`: :data:`LANDCOVER_FILL` unless the friction
    table names it). GDAL's warper reads the source window by window into the grid: memory
    for the grid's cells only, never the whole raster (a 20000² landcover beside a 100²
    DEM). The one exception: when the friction table names the file's nodata value as a
    class, the table wins and the band is read whole, since GDAL's warper cannot be told to
    ignore a band's nodata value. The codes land in a type with room for a sentinel no code
    takes (int32 for 8- and 16-bit rasters, int64 for 32-bit ones, float64 for
    floating-point ones: NaN), then :func:`_codes_with_fill` narrows them."""
    from rasterio import band
    from rasterio.enums import Resampling
    from rasterio.warp import reproject

    fill = landcover_fill(friction)
    lnodata = lsrc.nodata
    named = lnodata is not None and float(lnodata).is_integer() and int(lnodata) in friction
    if named:
        log.info("%s: the landcover's nodata value %d is a class of the friction table: its cells are "
                 "read as that class, not as nodata", landcover, int(lnodata))
    src_dt = np.dtype(lsrc.dtypes[0])
    dt: np.dtype
    if np.issubdtype(src_dt, np.floating):
        dt, sentinel = np.dtype(np.float64), np.nan
    elif src_dt.itemsize <= 2:
        dt, sentinel = np.dtype(np.int32), float(np.iinfo(np.int32).min)
    else:
        dt, sentinel = np.dtype(np.int64), float(np.iinfo(np.int64).min)
    try:
        if _same_grid(lsrc, shape, tf, dst_crs):  # read as it is: the warper's nearest cells are its own cells
            out = lsrc.read(1, out_dtype=dt)  # (GDAL converts while reading: no copy in the file's type)
            if lnodata is not None and not named and not np.isnan(lnodata):
                out[out == lnodata] = sentinel
        elif named:  # an array source has no nodata value of its own
            out = np.full(shape, sentinel, dtype=dt)
            reproject(lsrc.read(1), out, src_transform=lsrc.transform, src_crs=lsrc.crs, dst_transform=tf,
                      dst_crs=dst_crs, resampling=Resampling.nearest, src_nodata=None, dst_nodata=sentinel)
        else:
            out = np.full(shape, sentinel, dtype=dt)
            reproject(band(lsrc, 1), out, dst_transform=tf, dst_crs=dst_crs, resampling=Resampling.nearest,
                      src_nodata=lnodata, dst_nodata=sentinel, warp_mem_limit=WARP_MEM_MB)
    except Exception as exc:  # rasterio raises several types for corrupt blocks
        raise RasterError(f"{landcover}: cannot read landcover band 1 ({str(exc).splitlines()[0]})") from None
    no = np.isnan(out) if dt.kind == "f" else out == int(sentinel)
    if dt.kind == "f":
        frac = ~no & (out != np.round(out))
        if frac.any():
            raise RasterError(f"{landcover}: landcover values must be integer class codes, found "
                              f"{float(out[frac][0]):g} (is this an elevation raster?)")
        del frac
    _refuse_fill_codes(out, no, None, fill, landcover, friction)
    return _codes_with_fill(out, no if no.any() else None, fill), fill


def _same_grid(lsrc: DatasetReader, shape: tuple[int, int], tf: Any, dst_crs: Any) -> bool:
    """Whether the landcover's band is on the DEM's grid already (its CRS, transform and
    shape), with no mask but its nodata value: read as it is, it is what the warper
    would make of it (measured on the 3601² tile of examples/benchmark_grass.py: 0.1 s
    instead of the warper's 0.44 s)."""
    from rasterio.enums import MaskFlags

    flags = lsrc.mask_flag_enums[0]
    return ((lsrc.height, lsrc.width) == tuple(shape) and lsrc.crs == dst_crs and lsrc.transform.almost_equals(tf)
            and all(f in (MaskFlags.all_valid, MaskFlags.nodata) for f in flags))


#: GDAL's warper's working memory, in MB, while the landcover is read into the DEM's grid
#: (its source windows and their grid cells; within :data:`ompl_field.memory.ADDRESS_SPACE_RESERVE`).
WARP_MEM_MB = 32


def grid_shape(dem: Path, cell_size: Optional[float]) -> tuple[int, int]:
    """The (rows, cols) of the grid :func:`read_field` makes of ``dem`` at ``cell_size``
    (None: the DEM's own), from the raster's header only."""
    from rasterio.warp import calculate_default_transform

    with _open(dem, "DEM") as src:
        crs, tf, h, w, bounds = horizontal_crs(src.crs), src.transform, src.height, src.width, src.bounds
    if crs is None:
        raise RasterError(f"{dem}: DEM has no CRS (georeference it, e.g. gdal_edit.py -a_srs)")
    dst = crs
    if crs.is_geographic:
        from rasterio.warp import transform as wtransform

        xs, ys = wtransform(crs, "EPSG:4326", [(bounds.left + bounds.right) / 2], [(bounds.bottom + bounds.top) / 2])
        dst = utm_crs_for(xs[0], ys[0])
    elif cell_size is None:
        return int(h), int(w)
    kw = {} if cell_size is None else {"resolution": check_cell_size(cell_size)}
    _, w1, h1 = calculate_default_transform(crs, dst, w, h, *bounds, **kw)
    return int(h1), int(w1)


def resample_field(field: G, cell_size: float) -> G:
    from affine import Affine
    from rasterio.enums import Resampling
    from rasterio.warp import reproject

    cell_size = check_cell_size(cell_size)
    left, bottom, right, top = field.bounds
    cols = max(2, int(round((right - left) / cell_size)))
    rows = max(2, int(round((top - bottom) / cell_size)))
    check_grid(field.name, rows, cols, cell_size, right - left, top - bottom)
    tf = Affine(cell_size, 0.0, left, 0.0, -cell_size, top)
    crs = field.crs if field.crs is not None else "EPSG:3857"  # any metric CRS works for a pure resample
    z = np.full((rows, cols), np.nan, dtype=np.float32)
    reproject(field.elevation, z, src_transform=field.transform, src_crs=crs, dst_transform=tf,
              dst_crs=crs, resampling=Resampling.bilinear, src_nodata=np.nan, dst_nodata=np.nan)
    # the class index resampled (nearest), then each index's code: no copy of the codes of the
    # whole source grid; ``fill_index`` (a value no class uses) marks cells the source does not cover
    index, codes = field.class_index, field.class_codes.copy()
    fill = landcover_fill(field.friction_table)
    if field.landcover_nodata is not None:
        codes[codes == field.landcover_nodata] = fill
    fill_index = codes.shape[0]
    wide = np.dtype(np.uint16) if fill_index > np.iinfo(index.dtype).max else index.dtype
    idx = np.full((rows, cols), fill_index, dtype=wide)
    reproject(index if index.dtype == wide else index.astype(wide), idx, src_transform=field.transform,
              src_crs=crs, dst_transform=tf, dst_crs=crs, resampling=Resampling.nearest, src_nodata=fill_index,
              dst_nodata=fill_index)
    lut = np.append(codes, fill)
    lc = lut.astype(_code_dtype(int(lut.min()), int(lut.max()), fill))[idx]
    del idx
    make = cast(Callable[..., G], type(field))  # the field's own class (FieldModel)
    out = make(z, lc, field.friction_table, float(cell_size), tf, field.crs,
               class_names=field.class_names, name=f"{field.name}@{cell_size:g}m", landcover_nodata=fill,
               source_crs=field.source_crs)
    out.source_bounds = getattr(field, "source_bounds", None)
    return out


def write_field(field: Grid, dem_path: Path, lc_path: Path) -> None:
    import rasterio

    z = np.where(np.isfinite(field.elevation), field.elevation, np.float32(-9999.0)).astype(np.float32, copy=False)
    codes = field.class_codes.copy()
    lc_nodata = free_code(field.friction_table, -1, -32768, 32767)  # -1 unless the table names it
    if field.landcover_nodata is not None:
        codes[codes == field.landcover_nodata] = lc_nodata
    lc = codes.astype(np.int16)[field.class_index]  # int16 as written (codes out of its range wrap, as before)
    crs = field.crs
    if crs is None:
        raise RasterError(f"{field.name}: cannot write GeoTIFFs of a field without a CRS")
    with output_set():  # the DEM and the landcover: both replaced or neither
        for path, arr, dtype, nodata in ((dem_path, z, "float32", -9999.0),
                                         (lc_path, lc, "int16", lc_nodata)):
            with atomic_write(path) as tmp, rasterio.open(
                    tmp, "w", driver="GTiff", width=arr.shape[1], height=arr.shape[0], count=1, dtype=dtype,
                    crs=crs, transform=field.transform, nodata=nodata, compress="deflate") as dst:
                dst.write(arr, 1)
