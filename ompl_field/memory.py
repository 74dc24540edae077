"""How much memory a query on a grid needs, checked before anything big is allocated.

A query (one EnergyAStar run, as the command line plans) keeps, per cell of the grid
(measured with tracemalloc as tests/test_bad_input.py::test_memory_estimate_is_honest
does, on 500 x 500 cells: 23.4 bytes per cell with the default relaxation, 74.2 for the
full heading search, ``relax=False``):

- the field (:class:`ompl_field.terrain.FieldModel`): float32 elevation, a uint8 class
  index (friction and passability by lookup) and, where the DEM has nodata, a float32
  ``z_filled``: 9 B (5 B without nodata);
- nothing per move: the kernel prices each move when it relaxes it (a stored lattice of
  64 B per cell is built only on request, ``costs="lattice"``, and for tours on grids
  whose lattice fits the cache);
- the relaxation's search over cells, from both ends: a float64 g for each side, 16 B at
  most (no parents: the route is read back from the costs; the arrays take memory only
  for the pages a side writes: 64 MB of the 208 on a 3601 x 3601 corner-to-corner query);
  after it, when the turn table binds, the cost-to-go table (8 B)
  and the heading search's sparse table (a few states per route cell);
- the heap, about 2 B per cell at its largest;
- the full heading search (``relax=False``) instead: 8 states per cell, each a float64 g
  (no parents: the route is read back from the costs), and per cell the int32 mask of the
  moves its expanded states have taken: 68 B.

Reading rasters adds the source arrays while they are reprojected (measured: 8 B per
source cell, the DEM band read in float32 and its mask; the landcover is read in its own
integer type, int16 or narrower for the usual rasters, and nothing is copied to float64 or
int64). The landcover is read straight into the DEM's grid (GDAL's warper reads the source
window by window, never the whole raster): per grid cell its codes in a type wide enough
for a no-data sentinel, 8 B at most, and their narrowed copy, 8 B at most. The estimate is
the larger of the reading and the planning stage.

The memory a query may use is the least of the memory available (MemAvailable, a cgroup's
limit) and, under an address-space limit (``RLIMIT_AS``, ``ulimit -v``), that limit less
the process's current virtual size (``VmSize``: numba, LLVM, OMPL and GDAL reserve several
hundred MiB of address space when they load) and less :data:`ADDRESS_SPACE_RESERVE`, what
the process maps beside the grids' arrays while it reads and plans. Under such a limit an
array's whole size counts, whether or not its pages are ever written.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import Optional

from .errors import GridTooLargeError

__all__ = ["FIELD_BYTES_PER_CELL", "LATTICE_BYTES_PER_CELL", "query_memory_bytes", "available_memory_bytes",
           "full_heading_store_bytes", "fitting_cell_size", "check_grid_memory", "format_bytes",
           "address_space_limit", "address_space_headroom", "virtual_size_bytes", "memory_limit_text",
           "ADDRESS_SPACE_RESERVE", "START_ADDRESS_SPACE", "memory_available_for", "tour_memory_bytes",
           "tour_searches_that_fit", "check_campaign_memory"]

#: Bytes per cell of a FieldModel: float32 elevation, uint8 class index, float32 z_filled
#: (a copy only where the DEM has nodata; the elevation itself otherwise).
FIELD_BYTES_PER_CELL = 4 + 1 + 4
#: Bytes per cell of the relaxation's search over cells: a float64 g for each of its two
#: sides (no parents: the route is read back from the costs).
RELAXED_BYTES_PER_CELL = 8 + 8
#: Bytes per cell of the cost-to-go table and the sparse heading search after it.
HEADING_AFTER_RELAXATION_BYTES_PER_CELL = 8 + 2
#: Bytes per state of the full heading search (a float64 g; no parents: the route is read
#: back from the costs).
FULL_HEADING_BYTES_PER_STATE = 8
#: Bytes per cell of the full heading search's mask of the moves taken (``cover``).
FULL_HEADING_BYTES_PER_CELL = 4
#: Bytes per cell of the heap at its largest.
HEAP_BYTES_PER_CELL = 2
#: Bytes of the full heading search's calendar queue beside its heap, whatever the grid
#: (:func:`ompl_field._queue_kernel.new_calendar`: the buckets' slabs, 16384 x 16 float64,
#: and their counts, chain heads and scalars, 32784 int64; its pool grows with the queue as
#: the heap does).
FULL_HEADING_QUEUE_BYTES = 16384 * 16 * 8 + 32784 * 8
#: Bytes per cell of a stored lattice of move costs (``costs="lattice"``, tours).
LATTICE_BYTES_PER_CELL = 8 * 8
#: Bytes per source cell while a raster is read and reprojected (the DEM band in float32
#: and its mask).
READ_BYTES_PER_SOURCE_CELL = 8
#: Bytes per grid cell while the landcover is read into the DEM's grid: its codes in a type
#: with room for a no-data sentinel (int32 for 8- and 16-bit rasters, int64 or float64
#: otherwise) and their copy in the narrowest type holding them.
LANDCOVER_READ_BYTES_PER_CELL = 8 + 8
#: Address space the process maps, beside the grids' arrays, from the memory check on:
#: the command's worker thread's malloc arena and stack, GDAL's block cache and warp
#: buffers, the OpenBLAS and numba threads' buffers, the compiled kernels numba loads from
#: its cache.
ADDRESS_SPACE_RESERVE = 288 << 20
#: Address space the command line's modules (numba and LLVM, OMPL, NumPy's OpenBLAS,
#: rasterio's GDAL) map when they load, at least: under a smaller limit the command does
#: not start.
START_ADDRESS_SPACE = 256 << 20


def full_heading_store_bytes(cells: int, moves: int = 8) -> int:
    """Bytes of one side's store in the full heading search on a grid of ``cells`` cells
    (a cost per state, the mask of the moves taken per cell, the calendar queue)."""
    return ((moves * int(cells) + 1) * FULL_HEADING_BYTES_PER_STATE + int(cells) * FULL_HEADING_BYTES_PER_CELL
            + FULL_HEADING_QUEUE_BYTES)


def query_memory_bytes(rows: int, cols: int, source_cells: int = 0, full_heading: bool = False) -> int:
    """Estimated peak bytes of one query on a ``rows`` x ``cols`` grid; ``source_cells``:
    cells of the source rasters read and reprojected onto it (0 when already in memory);
    ``full_heading``: the heading search without the relaxation (``relax=False``), from
    both ends: two stores, each as large as a one-way search's (:func:`full_heading_store_bytes`;
    each side writes to a part of it only)."""
    cells = int(rows) * int(cols)
    if full_heading:
        search = 2 * full_heading_store_bytes(cells)
    else:
        search = cells * max(RELAXED_BYTES_PER_CELL, HEADING_AFTER_RELAXATION_BYTES_PER_CELL)
    plan = cells * (FIELD_BYTES_PER_CELL + HEAP_BYTES_PER_CELL) + search
    read = int(source_cells) * READ_BYTES_PER_SOURCE_CELL + cells * (FIELD_BYTES_PER_CELL
                                                                     + LANDCOVER_READ_BYTES_PER_CELL)
    return int(max(plan, read))


def _read_int(path: Path) -> Optional[int]:
    try:
        text = path.read_text().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def _cgroup_headroom() -> Optional[int]:
    """Bytes left under this process's cgroup memory limit (v2 or v1), None without one."""
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
    except OSError:
        return None
    best = None
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        _, ctrl, rel = parts
        rel = rel.lstrip("/")
        if ctrl == "":  # v2
            dirs = [Path("/sys/fs/cgroup") / rel, Path("/sys/fs/cgroup")]
            files = ("memory.max", "memory.current")
        elif "memory" in ctrl.split(","):  # v1
            dirs = [Path("/sys/fs/cgroup/memory") / rel, Path("/sys/fs/cgroup/memory")]
            files = ("memory.limit_in_bytes", "memory.usage_in_bytes")
        else:
            continue
        for d in dirs:
            limit, used = _read_int(d / files[0]), _read_int(d / files[1])
            if limit is not None and limit < 2**60:
                room = max(0, limit - (used or 0))
                best = room if best is None else min(best, room)
                break
    return best


def address_space_limit() -> Optional[int]:
    """This process's address-space limit in bytes (the soft ``RLIMIT_AS``, ``ulimit -v``),
    None without one."""
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return None
    soft = resource.getrlimit(resource.RLIMIT_AS)[0]
    return None if soft == resource.RLIM_INFINITY or soft < 0 else int(soft)


def virtual_size_bytes() -> int:
    """This process's virtual size (``VmSize`` of /proc/self/status), 0 where unknown."""
    try:
        m = re.search(r"^VmSize:\s*(\d+)\s*kB", Path("/proc/self/status").read_text(), re.MULTILINE)
    except OSError:
        return 0
    return int(m.group(1)) * 1024 if m else 0


def address_space_headroom(reserve: int = ADDRESS_SPACE_RESERVE) -> Optional[int]:
    """Bytes of address space the grids' arrays may still take under ``RLIMIT_AS``: the
    limit less the current virtual size and ``reserve`` (0 at least); None without a
    limit."""
    limit = address_space_limit()
    if limit is None:
        return None
    return max(0, limit - virtual_size_bytes() - int(reserve))


def memory_limit_text(reserve: int = ADDRESS_SPACE_RESERVE) -> str:
    """What bounds the memory a query may use, for messages: ``"the address-space limit
    (ulimit -v) of 781 MiB, ..."`` when it binds, else ``"the memory available"``."""
    room = address_space_headroom(reserve)
    limit = address_space_limit()
    if room is not None and limit is not None and room <= _available_physical():
        return (f"the address-space limit (ulimit -v) of {format_bytes(limit)}, of which the process maps "
                f"{format_bytes(virtual_size_bytes())} already")
    return "the memory available"


def available_memory_bytes() -> int:
    """Memory this process can still use: the least of :func:`_available_physical` and,
    under an address-space limit, :func:`address_space_headroom`."""
    return memory_available_for(ADDRESS_SPACE_RESERVE)


def memory_available_for(reserve: int) -> int:
    """:func:`available_memory_bytes` with ``reserve`` bytes of address space set aside
    (instead of :data:`ADDRESS_SPACE_RESERVE`) for what the work maps beside its arrays."""
    avail = _available_physical()
    room = address_space_headroom(reserve)
    return int(min(avail, room) if room is not None else avail)


def _available_physical() -> int:
    """Memory MemAvailable (Linux) says is left, else the free physical pages, else all
    physical memory; capped by a cgroup (container) limit."""
    avail = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                avail = int(line.split()[1]) * 1024
                break
    except (OSError, ValueError, IndexError):
        pass
    if avail is None:
        for name in ("SC_AVPHYS_PAGES", "SC_PHYS_PAGES"):
            try:
                avail = os.sysconf(name) * os.sysconf("SC_PAGE_SIZE")
                break
            except (ValueError, OSError, AttributeError):
                continue
    if avail is None:  # no way to tell (not Linux nor POSIX): do not refuse anything
        avail = 2**62
    room = _cgroup_headroom()
    return int(min(avail, room) if room is not None else avail)


def format_bytes(n: float) -> str:
    """``1536`` -> ``'1.5 KiB'``, ``1010 * 2**30`` -> ``'1010 GiB'`` (three significant
    digits, never an exponent)."""
    n = float(n)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" or n >= 1000 else f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.0f} EiB"  # pragma: no cover


def fitting_cell_size(rows: int, cols: int, cell_size: float, available: int, source_cells: int = 0) -> float:
    """The smallest round cell size (2 significant digits) whose grid, over the same
    extent, fits in ``available`` bytes; inf when none does (the source alone, or a grid
    of 2 x 2 cells, does not fit)."""
    if source_cells * READ_BYTES_PER_SOURCE_CELL >= available or query_memory_bytes(2, 2, source_cells) > available:
        return math.inf  # the source alone does not fit, whatever the cell size
    need = query_memory_bytes(rows, cols, source_cells)
    s = cell_size * math.sqrt(need / max(available, 1))
    for _ in range(60):
        e = 10 ** math.floor(math.log10(s))
        s = math.ceil(s / e * 10) / 10 * e  # round up to 2 significant digits
        r = max(2, math.ceil(rows * cell_size / s))
        c = max(2, math.ceil(cols * cell_size / s))
        if query_memory_bytes(r, c, source_cells) <= available:
            return float(f"{s:.2g}")
        s *= 1.05
    return float(f"{s:.2g}")


def fitting_ulimit_kib(need: int, reserve: int = ADDRESS_SPACE_RESERVE) -> int:
    """The address-space limit (``ulimit -v``, KiB, rounded up to 100 MiB's worth of KiB)
    under which ``need`` bytes would fit: the current virtual size, the reserve and
    ``need``; 0 without a limit."""
    if address_space_limit() is None:
        return 0
    kib = (virtual_size_bytes() + int(reserve) + int(need)) / 1024
    return int(math.ceil(kib / 102400) * 102400)


def too_large_hint(fit: float, source_cells: int, ulimit_kib: int, cell_flag: str = "a cell size of",
                   alone: str = "") -> str:
    """What would fit, for a refusal: a coarser cell size (``alone``, default "the N source
    cells alone do not fit (crop the raster)", where none does because of the source), and
    under an address-space limit the ``ulimit -v`` that would fit the grid as asked."""
    if math.isfinite(fit):
        hint = f"{cell_flag} {fit:g}{'' if cell_flag.startswith('--') else ' m'} or more would fit"
    elif source_cells:
        hint = alone or f"the {source_cells} source cells alone do not fit (crop the raster)"
    else:
        hint = "no grid of 2x2 cells or more fits"
    if ulimit_kib:
        hint += f"; {'so would' if math.isfinite(fit) else 'it would fit under'} ulimit -v {ulimit_kib}"
    return hint


def check_grid_memory(rows: int, cols: int, cell_size: float, name: str, source_cells: int = 0,
                      available: Optional[int] = None) -> int:
    """Raise GridTooLargeError when a query on the grid would not fit in memory; return the
    estimated bytes otherwise. Call it before allocating the grid."""
    need = query_memory_bytes(rows, cols, source_cells)
    avail = available_memory_bytes() if available is None else int(available)
    if need <= avail:
        return need
    fit = fitting_cell_size(rows, cols, cell_size, avail, source_cells)
    limit = memory_limit_text() if available is None else "the memory available"
    kib = fitting_ulimit_kib(need) if limit != "the memory available" else 0
    under = f" under {limit}" if kib else ""
    raise GridTooLargeError(
        f"{name}: a {rows}x{cols} grid of {cell_size:g} m cells needs about {format_bytes(need)} of memory to "
        f"plan on, but only {format_bytes(avail)} is available{under}; {too_large_hint(fit, source_cells, kib)}",
        name=name, rows=rows, cols=cols, cell_size=cell_size, needed=need, available=avail, fitting_cell_size=fit,
        limit=limit, ulimit_kib=kib, source_cells=source_cells)


#: Bytes per cell of one tour leg search (the multi-goal relaxation over cells: a float64
#: cost, an int32 parent with stored move costs, the heap). When a leg's relaxed route
#: breaks the turn table, a heading search follows whose sparse table grows with the
#: states it reaches (up to some 280 B per cell with a table of 45-degree turns only,
#: over the whole grid); the vehicle presets' tables seldom need it, and it is not counted.
TOUR_SEARCH_BYTES_PER_CELL = 24
#: Address space a tour maps beside its arrays once its field is read: per search thread
#: its malloc arena and stack (64 + 8 MiB), and the kernels loaded.
TOUR_RESERVE_BYTES, TOUR_RESERVE_PER_THREAD_BYTES = 80 << 20, 72 << 20


def tour_memory_bytes(rows: int, cols: int, searches: int, lattice: bool) -> int:
    """Estimated bytes a tour's leg searches add to its field on a ``rows`` x ``cols``
    grid: the stored move costs when ``lattice`` (64 B per cell, built once and shared)
    and ``searches`` leg searches at once."""
    cells = int(rows) * int(cols)
    return cells * ((LATTICE_BYTES_PER_CELL if lattice else 0) + int(searches) * TOUR_SEARCH_BYTES_PER_CELL)


def tour_searches_that_fit(rows: int, cols: int, cell_size: float, name: str, wanted: int, lattice: bool,
                           cell_flag: str = "a cell size of") -> int:
    """How many of ``wanted`` leg searches may run at once in the memory left (one at
    least); GridTooLargeError, naming what would fit, when not even one does."""
    for n in range(max(1, int(wanted)), 0, -1):
        reserve = TOUR_RESERVE_BYTES + n * TOUR_RESERVE_PER_THREAD_BYTES
        if tour_memory_bytes(rows, cols, n, lattice) <= memory_available_for(reserve):
            return n
    reserve = TOUR_RESERVE_BYTES + TOUR_RESERVE_PER_THREAD_BYTES
    need, avail = tour_memory_bytes(rows, cols, 1, lattice), memory_available_for(reserve)
    per_cell = need / max(1, int(rows) * int(cols))
    fit = math.inf
    if avail >= 4 * per_cell:  # a grid of 2 x 2 cells fits: the cell size whose cells do (need ~ 1 / size²)
        s = cell_size * math.sqrt(need / max(avail, 1))
        e = 10 ** math.floor(math.log10(s))
        fit = float(f"{math.ceil(s / e * 10) / 10 * e:.2g}")
    limit = memory_limit_text(reserve)
    kib = fitting_ulimit_kib(need, reserve) if limit != "the memory available" else 0
    under = f" under {limit}" if kib else ""
    what = "the stored move costs (64 B per cell) and one leg search" if lattice else "one leg search"
    raise GridTooLargeError(
        f"{name}: a tour on the {rows}x{cols} grid of {cell_size:g} m cells needs about {format_bytes(need)} of "
        f"memory beside the field ({what}), but only {format_bytes(avail)} is available{under}; "
        f"{too_large_hint(fit, 0, kib, cell_flag)}",
        name=name, rows=rows, cols=cols, cell_size=cell_size, needed=need, available=avail, fitting_cell_size=fit,
        limit=limit, ulimit_kib=kib)


#: Memory of one campaign worker slot beside its query: the Dask worker process (measured
#: 62 MiB resident once started) and the task's own process with its modules (211-241 MiB
#: resident at its peak planning on a 100 x 100 grid).
CAMPAIGN_SLOT_BYTES = 320 << 20


def check_campaign_memory(shapes: list, workers: int) -> int:
    """Refuse (GridTooLargeError) a campaign whose ``workers`` task processes at once, each
    reading its field and planning on it (:func:`query_memory_bytes` of the largest of
    ``shapes``, the problems' grids as ``(name, rows, cols)``, plus
    :data:`CAMPAIGN_SLOT_BYTES`), would not fit in the memory available; return the
    estimate otherwise. Each task process checks its own query against its own
    address-space limit when it reads its field."""
    if not shapes:
        return 0
    name, rows, cols = max(shapes, key=lambda v: int(v[1]) * int(v[2]))
    per = query_memory_bytes(rows, cols) + CAMPAIGN_SLOT_BYTES
    n = max(1, int(workers))
    need, avail = n * per, _available_physical()
    if need <= avail:
        return need
    fit = avail // per
    hint = (f"{fit} worker{'s' if fit > 1 else ''} at once would fit (--workers {fit})" if fit >= 1 else
            "not even one worker fits: a coarser cell size for that field would")
    raise GridTooLargeError(
        f"field {name}: {n} campaign workers at once, each planning on its {rows}x{cols} grid, need about "
        f"{format_bytes(need)} of memory ({format_bytes(per)} each with its processes), but only "
        f"{format_bytes(avail)} is available; {hint}",
        name=name, rows=rows, cols=cols, needed=need, available=avail, fitting_cell_size=math.inf)
