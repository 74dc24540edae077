"""Raster IO through rasterio: read, reproject, align, resample and write fields."""

from __future__ import annotations

import logging
import math
import contextlib
import os
import tempfile
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterable, Iterator, Optional, Union

import numpy as np

from .errors import FieldError, RasterError

if TYPE_CHECKING:
    import subprocess

    from rasterio.crs import CRS
    from rasterio.io import DatasetReader

    from .friction import FrictionTable
    from .terrain import FieldModel

#: A destination file: a path or its string.
Dest = Union[str, "os.PathLike[str]"]

log = logging.getLogger("ompl_field")


def utm_crs_for(lon: float, lat: float) -> CRS:
    from rasterio.crs import CRS

    zone = int(math.floor((lon + 180.0) / 6.0)) % 60 + 1
    return CRS.from_epsg((32600 if lat >= 0 else 32700) + zone)


def _open(path: Path, what: str) -> DatasetReader:
    import rasterio
    from rasterio.errors import RasterioIOError

    if not path.exists():
        raise RasterError(f"{path}: {what} file does not exist")
    try:
        return rasterio.open(path)
    except RasterioIOError as exc:
        raise RasterError(f"{path}: cannot read {what} raster ({str(exc).splitlines()[0]})") from None


def check_cell_size(cell_size: Any, name: str = "cell_size") -> float:
    """A cell size in metres: a finite positive number (RasterError otherwise)."""
    try:
        s = float(cell_size)
    except (TypeError, ValueError):
        raise RasterError(f"{name} must be a positive number of metres, got {cell_size!r}") from None
    if isinstance(cell_size, bool) or not (math.isfinite(s) and s > 0):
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


def read_field(cls: type[FieldModel], dem: Path, landcover: Path, friction: FrictionTable,
               cell_size: Optional[float]) -> FieldModel:
    from rasterio.enums import Resampling
    from rasterio.warp import calculate_default_transform, reproject, transform_bounds

    if cell_size is not None:
        cell_size = check_cell_size(cell_size)
    with _open(dem, "DEM") as src:
        if src.crs is None:
            raise RasterError(f"{dem}: DEM has no CRS (georeference it, e.g. gdal_edit.py -a_srs)")
        src_crs, src_tf = src.crs, src.transform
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
        log.info("%s: geographic CRS, reprojecting to %s", dem, dst_crs)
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
            z = src.read(1, masked=True).astype(np.float64).filled(np.nan)
        except Exception as exc:  # rasterio raises several types for corrupt blocks
            raise RasterError(f"{dem}: cannot read DEM band 1 ({exc})") from None
    if not resample:
        tf, dst = src_tf, z
    else:
        dst = np.full((h, w), np.nan)
        reproject(z, dst, src_transform=src_tf, src_crs=src_crs, dst_transform=tf, dst_crs=dst_crs,
                  resampling=Resampling.bilinear, src_nodata=np.nan, dst_nodata=np.nan)
    rows, cols = dst.shape

    with _open(landcover, "landcover") as lsrc:
        if lsrc.crs is None:
            raise RasterError(f"{landcover}: landcover has no CRS")
        lb = transform_bounds(lsrc.crs, dst_crs, *lsrc.bounds)
        left, top = tf.c, tf.f
        right, bottom = left + cols * s, top - rows * s
        if lb[0] >= right or lb[2] <= left or lb[1] >= top or lb[3] <= bottom:
            raise RasterError(f"{landcover}: landcover does not overlap the DEM {dem}")
        try:
            lc_src = lsrc.read(1)
        except Exception as exc:
            raise RasterError(f"{landcover}: cannot read landcover band 1 ({exc})") from None
        lnodata = lsrc.nodata
        fill = -32768
        lc = np.full((rows, cols), fill, dtype=np.int64)
        no = lc_src == lnodata if lnodata is not None else np.zeros(lc_src.shape, dtype=bool)
        if np.issubdtype(lc_src.dtype, np.floating):
            no |= ~np.isfinite(lc_src)
            frac = ~no & (lc_src != np.round(lc_src))
            if frac.any():
                raise RasterError(f"{landcover}: landcover values must be integer class codes, found "
                                  f"{float(lc_src[frac][0]):g} (is this an elevation raster?)")
        src_arr = np.where(no, 0, lc_src).astype(np.int64)
        src_arr[no] = fill
        reproject(src_arr, lc, src_transform=lsrc.transform, src_crs=lsrc.crs, dst_transform=tf,
                  dst_crs=dst_crs, resampling=Resampling.nearest, src_nodata=fill, dst_nodata=fill)
    from affine import Affine

    tf = Affine(s, 0.0, tf.c, 0.0, -s, tf.f)
    return cls(dst, lc, friction, s, tf, dst_crs, name=str(dem), landcover_nodata=fill,
               landcover_name=str(landcover))


def resample_field(field: FieldModel, cell_size: float) -> FieldModel:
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
    z = np.full((rows, cols), np.nan)
    reproject(field.elevation, z, src_transform=field.transform, src_crs=crs, dst_transform=tf,
              dst_crs=crs, resampling=Resampling.bilinear, src_nodata=np.nan, dst_nodata=np.nan)
    fill = -32768
    src_lc = field.landcover.copy()
    if field.landcover_nodata is not None:
        src_lc[src_lc == field.landcover_nodata] = fill
    lc = np.full((rows, cols), fill, dtype=np.int64)
    reproject(src_lc, lc, src_transform=field.transform, src_crs=crs, dst_transform=tf, dst_crs=crs,
              resampling=Resampling.nearest, src_nodata=fill, dst_nodata=fill)
    out = type(field)(z, lc, field.friction_table, float(cell_size), tf, field.crs,
                      class_names=field.class_names, name=f"{field.name}@{cell_size:g}m", landcover_nodata=fill)
    return out


# -- outputs: temporaries, output sets, what an interrupt must clean up -----------------
#
# Every output is written to a temporary file beside its destination and renamed into
# place. The temporaries (and child processes writing them) are registered here, so that
# an interrupted command line (ompl_field.cli) can remove them before it leaves; while a
# temporary is being created or an output set is being renamed into place, an interrupt
# waits (see when_settled) so it never leaves an unregistered temporary or half a set.


class _Inflight:
    lock = threading.RLock()
    temps: set = set()           # temporary paths not yet renamed or removed
    children: set = set()        # subprocess.Popen objects writing temporaries
    hold = 0                     # > 0: creating a temporary or renaming a set into place
    pending: Optional[Callable[[], None]] = None   # run as soon as hold drops to 0


_sets = threading.local()        # .current: the active OutputSet of this thread


@contextlib.contextmanager
def _settling() -> Iterator[None]:
    """A section an interrupt must not cut (see :func:`when_settled`)."""
    with _Inflight.lock:
        _Inflight.hold += 1
    try:
        yield
    finally:
        with _Inflight.lock:
            _Inflight.hold -= 1
            if _Inflight.hold == 0 and _Inflight.pending is not None:
                _Inflight.pending()


def when_settled(fn: Callable[[], None]) -> bool:
    """Run ``fn`` now (True), or, while a temporary is being created or an output set is
    being renamed into place, as soon as that is done (False). For the CLI's interrupt."""
    with _Inflight.lock:
        if _Inflight.hold:
            _Inflight.pending = _Inflight.pending or fn
            return False
        fn()  # under the lock: no other thread starts renaming a set meanwhile
    return True


def kill_children() -> None:
    """Kill (and reap) the registered child processes that write temporaries."""
    with _Inflight.lock:
        for proc in list(_Inflight.children):
            with contextlib.suppress(Exception):
                proc.kill()
                proc.wait(5)


def inflight_paths() -> list:
    """Every registered temporary, and the sqlite rollback journal that may sit beside it."""
    with _Inflight.lock:
        return [q for t in sorted(_Inflight.temps) for q in (t, f"{t}-journal")]


def discard_inflight() -> None:
    """Kill the registered child processes and remove every registered temporary."""
    with _Inflight.lock:
        kill_children()
        for p in inflight_paths():
            with contextlib.suppress(OSError):
                os.unlink(p)
        _Inflight.temps.clear()


@contextlib.contextmanager
def registered_child(*popen_args: Any, **popen_kw: Any) -> Iterator[subprocess.Popen[Any]]:
    """Start a ``subprocess.Popen(*popen_args, **popen_kw)`` that writes a temporary output
    and register it while it runs. An interrupt that arrives while the child is being
    started waits until it is registered, so it is always killed, never left running."""
    import subprocess

    with _settling():
        proc = subprocess.Popen(*popen_args, **popen_kw)
        with _Inflight.lock:
            _Inflight.children.add(proc)
    try:
        yield proc
    finally:
        with _Inflight.lock:
            _Inflight.children.discard(proc)


def _forget(tmp: Path) -> None:
    with _Inflight.lock:
        _Inflight.temps.discard(str(tmp))


def _remove(tmp: Path) -> None:
    for p in (Path(tmp), Path(f"{tmp}-journal")):
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
    _forget(tmp)


def _umask() -> int:
    try:  # Linux: read it without changing it (os.umask would, for every thread)
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _Inflight.lock:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def atomic_path(dest: Path) -> Path:
    """A new, registered temporary path beside ``dest`` (its folders are created); the
    caller writes it and renames it into place (prefer :func:`atomic_write`)."""
    dest = Path(dest)
    with _settling():
        dest.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=dest.suffix, dir=dest.parent)
        with _Inflight.lock:
            _Inflight.temps.add(tmp)
        os.close(fd)
    return Path(tmp)


def _unwritable(dest: Path) -> Optional[str]:
    """Why ``dest`` cannot be written (None when it can): it is a folder, or the nearest
    existing folder above it is not a folder or refuses a new file."""
    if dest.is_dir():
        return "it is a directory"
    up = dest.parent
    while not up.exists() and up != up.parent:
        up = up.parent
    if not up.is_dir():
        return f"{up} is not a directory"
    try:  # a real probe: permissions, ACLs, read-only file systems, root
        tmp = atomic_path(up / f"{dest.name}.probe")
    except OSError as exc:
        return f"cannot create a file in {up} ({exc.strerror or exc})"
    _remove(tmp)
    return None


def check_writable(paths: Iterable[Optional[Dest]], what: str = "output") -> None:
    """Raise FieldError naming the first of ``paths`` that cannot be written; writes nothing
    but a probe file (removed at once), so it can run before any planning."""
    for p in paths:
        if p is None:
            continue
        reason = _unwritable(Path(p))
        if reason:
            raise FieldError(f"cannot write {p} ({what}): {reason}")


class OutputSet:
    """Outputs that are replaced together or not at all (see :func:`output_set`)."""

    def __init__(self) -> None:
        self.staged: dict[Path, Path] = {}   # destination -> temporary, in the order staged

    def stage(self, dest: Dest) -> Path:
        """A temporary for ``dest``, renamed into place when the set is committed."""
        dest = Path(dest)
        old = self.staged.pop(dest, None)
        if old is not None:
            _remove(old)
        self.staged[dest] = tmp = atomic_path(dest)
        return tmp

    def unstage(self, dest: Dest) -> None:
        tmp = self.staged.pop(Path(dest), None)
        if tmp is not None:
            _remove(tmp)

    def path_of(self, dest: Dest) -> Path:
        """Where ``dest``'s new content is now: its temporary if staged, else ``dest``."""
        return self.staged.get(Path(dest), Path(dest))

    def discard(self) -> None:
        for tmp in self.staged.values():
            _remove(tmp)
        self.staged.clear()

    def commit(self) -> None:
        for dest in self.staged:
            if dest.is_dir():
                raise FieldError(f"cannot write {dest}: it is a directory")
        mode = 0o666 & ~_umask()  # mkstemp makes 0600; outputs follow the umask
        with _settling():  # an interrupt waits until every file is in place
            for dest, tmp in list(self.staged.items()):
                os.chmod(tmp, mode)
                os.replace(tmp, dest)
                _forget(tmp)
                del self.staged[dest]


def current_output_set() -> Optional[OutputSet]:
    return getattr(_sets, "current", None)


@contextlib.contextmanager
def output_set() -> Iterator[OutputSet]:
    """``with output_set():`` every :func:`atomic_write` inside (in this thread) is staged
    and renamed into place only when the block ends without an error; on any error (or
    interrupt) every staged temporary is removed and no destination is replaced. Nested
    blocks join the outermost set."""
    outer = current_output_set()
    if outer is not None:
        yield outer
        return
    _sets.current = s = OutputSet()
    try:
        try:
            yield s
        except BaseException:
            s.discard()
            raise
        try:
            s.commit()
        finally:
            s.discard()  # whatever a failed commit left
    finally:
        _sets.current = None


@contextlib.contextmanager
def atomic_write(dest: Dest) -> Iterator[Path]:
    """``with atomic_write(dest) as tmp:`` write ``tmp``; on success it replaces ``dest``
    (inside an :func:`output_set`: when the set ends), on any error it is removed and
    ``dest`` is left as it was. The file follows the umask."""
    with output_set() as s:
        tmp = s.stage(dest)
        try:
            yield tmp
        except BaseException:
            s.unstage(dest)
            raise


def staged_path(dest: Dest) -> Path:
    """The file holding ``dest``'s new content in the current output set (its
    temporary until the set is committed), else ``dest``."""
    s = current_output_set()
    return s.path_of(dest) if s is not None else Path(dest)


def write_field(field: FieldModel, dem_path: Path, lc_path: Path) -> None:
    import rasterio

    z = np.where(np.isfinite(field.elevation), field.elevation, -9999.0).astype(np.float32)
    lc = field.landcover.copy()
    if field.landcover_nodata is not None:
        lc[lc == field.landcover_nodata] = -1
    crs = field.crs
    if crs is None:
        raise RasterError(f"{field.name}: cannot write GeoTIFFs of a field without a CRS")
    for path, arr, dtype, nodata in ((dem_path, z, "float32", -9999.0), (lc_path, lc.astype(np.int16), "int16", -1)):
        with atomic_write(path) as tmp, rasterio.open(
                tmp, "w", driver="GTiff", width=arr.shape[1], height=arr.shape[0], count=1, dtype=dtype,
                crs=crs, transform=field.transform, nodata=nodata, compress="deflate") as dst:
            dst.write(arr, 1)
