"""A search's state store and queue in memory (:class:`Store`), and the pages it lives in.

A store's arrays are zeros at first, which take memory only for the pages a search
touches (:func:`lazy_zeros`); before a large allocation the memory available is checked,
so that a search too large for the machine is refused in one line (a MemoryError naming
what it needs) rather than ended by the operating system.
"""

from __future__ import annotations

import mmap
from typing import Any, Optional, Sequence

import numpy as np

from . import _queue_kernel as Q
from . import memory as M
from ._astar_kernel import INF_BITS, ZERO_BITS, rehash, slot_of

__all__ = ["Store", "calendar_width", "lazy_zeros", "aligned_zeros", "check_alloc", "stored_cost", "CACHE_LINE",
           "LAZY_ZEROS_MIN_BYTES", "STORE_CHECK_MIN_BYTES"]

#: Bytes per cache line (x86-64, arm64).
CACHE_LINE = 64
#: From this size on, the arrays of a store that asks for small pages are mappings.
LAZY_ZEROS_MIN_BYTES = 1 << 20
#: Stores smaller than this are not checked against the memory available (the check reads
#: /proc/meminfo; small stores always fit once the grid itself was admitted).
STORE_CHECK_MIN_BYTES = 64 << 20


def lazy_zeros(n: int, dtype: Any, small_pages: bool = True) -> np.ndarray:
    """``n`` zeros that take memory only for the pages written. ``small_pages``: an
    anonymous mapping in the system's small pages, for a search that reaches part of the
    grid (``np.zeros`` asks for 2 MiB huge pages on large arrays, and a search that
    touches one cell of such a page is given all of it); else ``np.zeros``, whose huge
    pages are faster for a search that reaches all of it. Small arrays are plain
    ``np.zeros``."""
    dt = np.dtype(dtype)
    if not small_pages or n * dt.itemsize < LAZY_ZEROS_MIN_BYTES:
        return aligned_zeros(n, dt)
    # (shared, as mmap makes it by default: its page faults map 64 KiB around the page)
    return np.frombuffer(mmap.mmap(-1, n * dt.itemsize), dtype=dt, count=n)  # (page-aligned)


def aligned_zeros(n: int, dtype: Any) -> np.ndarray:
    """``np.zeros(n, dtype)`` starting on a 64-byte cache line. A large ``np.zeros`` comes
    from the C library 16 bytes past a page's start, so the 8 int64 costs of one cell in a
    heading search (64 bytes) would straddle two cache lines, each sibling check then
    reading both."""
    dt = np.dtype(dtype)
    pad = CACHE_LINE // dt.itemsize
    buf = np.zeros(n + pad, dtype=dt)
    off = (-buf.ctypes.data % CACHE_LINE) // dt.itemsize
    return buf[off:off + n]


def check_alloc(need: int, what: str) -> None:
    """MemoryError when ``need`` more bytes for a search's store (``what``) exceed the memory
    available: a search over (cell, heading) on a large fine grid would otherwise grow
    until the kernel's OOM killer ends the process, instead of a one-line refusal."""
    if need < STORE_CHECK_MIN_BYTES:
        return
    avail = M.available_memory_bytes()
    if need > avail:
        raise MemoryError(f"the search's store of {what} needs {M.format_bytes(need)} more, "
                          f"{M.format_bytes(avail)} is available")


def stored_cost(bits: Any) -> float:
    """A cost from its stored form (:data:`~ompl_field._astar_kernel.INF_BITS`), the
    closed mark dropped."""
    return abs(float((np.int64(bits) ^ INF_BITS).view(np.float64)))


class Store:
    """The kernel's per-state arrays: dense (indexed by state) or a sparse open-addressing
    table (memory for the states reached only), ``g`` (float64 costs in the kernel's
    stored form, the sign bit set once closed) and ``parent`` (the parent state + 1;
    int32, int64 from 2**31 states; with ``arrivals`` > 0, a search over cells with that
    many moves, the arrival move + 1 instead, int8, int16 from 127 moves; None when
    ``track`` is False), both zeros at first
    (:func:`lazy_zeros`: 2 MiB pages, or small ones with ``small_pages``); with the heap
    of (key, state) pairs, the kernel's counters and, for ``cover_cells`` > 0, its per-cell
    ``cover`` mask (uint32, zeros; else None). With ``calendar`` > 0 (the full heading
    search), its queue is a calendar queue of buckets that wide at first (``cal``,
    ``slab``, ``pool``: :mod:`ompl_field._queue_kernel`), the heap holding its current
    bucket as (key, state, cost) triples."""

    def __init__(self, n_states: int, seeds: Sequence[int], *, sparse: bool = False, track: bool = True,
                 cover_cells: int = 0, small_pages: bool = False, calendar: float = 0.0, arrivals: int = 0) -> None:
        if sparse:
            cap = 1 << max(12, (4 * len(seeds)).bit_length())
            self.keys: Optional[np.ndarray] = np.full(cap, -1, dtype=np.int64)
            n_slots = cap
        else:
            self.keys = None
            n_slots = n_states
        ptype: Any = np.int64 if n_states >= 2**31 - 1 else np.int32
        if arrivals:  # a dense search over cells keeping each cell's arrival move + 1 (of ``arrivals`` moves)
            ptype = np.int8 if arrivals < 127 else np.int16
        if not sparse:
            check_alloc(int(n_slots) * (8 + (np.dtype(ptype).itemsize if track else 0)) + int(cover_cells) * 4,
                        f"{n_slots} (cell, heading) states")
        # costs in the kernel's stored form (INF_BITS): zeros = not reached
        self.g = lazy_zeros(n_slots, np.int64, small_pages)
        # parents + 1 (0: none)
        self.parent: Optional[np.ndarray] = lazy_zeros(n_slots, ptype, small_pages) if track else None
        self.cal: Optional[np.ndarray] = None
        self.slab: Optional[np.ndarray] = None
        self.pool: Optional[np.ndarray] = None
        if calendar > 0.0:  # the full heading search's calendar queue, buckets ``calendar`` wide at first
            self.cal, self.slab, self.pool, self.heap = Q.new_calendar(calendar, seeds)
        else:
            self.heap = np.zeros(2 * max(1 << 14, 2 * len(seeds)))
            self.heap[1:2 * len(seeds):2] = seeds  # all keys 0: already a heap
        self.counters = np.array([len(seeds), 0, 0, 0], dtype=np.int64)
        self.cover = lazy_zeros(cover_cells, np.uint32, small_pages) if cover_cells > 0 else None
        for s in seeds:
            self.g[self.slot(s)] = ZERO_BITS

    def slot(self, s: int) -> int:
        """The slot of state ``s`` (inserted when new, in the sparse table)."""
        if self.keys is None:
            return int(s)
        i = int(slot_of(self.keys, int(s)))
        if self.keys[i] < 0:
            self.keys[i] = s
            self.counters[3] += 1
        return i

    def value(self, s: int) -> float:
        """The cost of state ``s`` (``inf``: not reached)."""
        if self.keys is None:
            return stored_cost(self.g[s])
        i = int(slot_of(self.keys, int(s)))
        return stored_cost(self.g[i]) if self.keys[i] == s else np.inf

    def state_costs(self, lo: int, hi: int) -> np.ndarray:
        """The costs of the states ``lo`` to ``hi - 1`` of a dense store as float64 (``inf``:
        not reached), decoded into a new array (the store keeps its own)."""
        out = (self.g[lo:hi] ^ INF_BITS).view(np.float64)
        np.abs(out, out=out)  # closed states have the sign bit set
        return out

    def costs(self, n: int) -> np.ndarray:
        """The first ``n`` costs as float64 (``inf``: not reached), decoded in place: the
        store's costs are used up."""
        bits = self.g[:n]
        bits ^= INF_BITS
        out = bits.view(np.float64)
        np.abs(out, out=out)  # closed states have the sign bit set
        self.g = np.empty(0, dtype=np.int64)
        return out

    @property
    def entry_floats(self) -> int:
        """float64 per heap entry: (key, state), or the calendar's (key, state, cost)."""
        return 3 if self.cal is not None else 2

    def least_key(self) -> float:
        """A lower bound of the keys queued (``inf``: none): the heap's least key, or with
        the heap empty and a calendar queue the start of its current bucket (every key
        queued lies in a later bucket)."""
        if self.counters[0] > 0:
            return float(self.heap[0])
        if self.cal is None or self.cal[Q.C_CNT] == 0:
            return np.inf
        inv = float(self.cal[Q.C_INV:Q.C_INV + 1].view(np.float64)[0])
        return max(0.0, float(self.cal[Q.C_CUR]) / inv)

    def grow_heap(self) -> None:
        """Double the heap keeping its first ``counters[0]`` entries."""
        check_alloc(2 * self.heap.nbytes, f"a heap of {2 * self.heap.shape[0] // self.entry_floats} entries")
        a = np.empty(2 * self.heap.shape[0])
        m = self.entry_floats * int(self.counters[0])
        a[:m] = self.heap[:m]
        self.heap = a

    def grow_pool(self) -> None:
        """Double the calendar queue's pool."""
        assert self.pool is not None
        check_alloc(2 * self.pool.nbytes, "the calendar queue's pool")
        a = np.zeros(2 * self.pool.shape[0])
        a[:self.pool.shape[0]] = self.pool
        self.pool = a

    def grow_table(self) -> None:
        """Double the sparse table."""
        assert self.keys is not None
        cap = 2 * self.keys.shape[0]
        pbytes = 0 if self.parent is None else self.parent.dtype.itemsize
        check_alloc(cap * (16 + pbytes), f"{cap} (cell, heading) states")
        keys, g = np.full(cap, -1, dtype=np.int64), np.zeros(cap, dtype=np.int64)
        parent = None if self.parent is None else np.zeros(cap, dtype=self.parent.dtype)
        rehash(self.keys, self.g, self.parent, keys, g, parent)
        self.keys, self.g, self.parent = keys, g, parent


def calendar_width(h_a: float, cell_size: float) -> float:
    """The full heading search's first calendar bucket width: about 1/256 of the cheapest
    move (it adapts)."""
    width = h_a * cell_size / 256.0
    return width if width > 0.0 else 1.0
