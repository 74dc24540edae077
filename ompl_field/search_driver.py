"""Running the compiled kernel in bounded chunks (:func:`runner`, :func:`drive`).

A runner's ``step()`` is one call of :func:`ompl_field._astar_kernel.search_chunk` (the
field's arrays, the move set and the query's scalars as three records, the store's
arrays and each optional input as arguments of their own), which stops after at
most ``chunk`` expansions or to ask for a larger array; between steps the
caller checks its termination condition (``should_stop``) and the progress display is
fed (:func:`ompl_field.progress.report`).
"""

from __future__ import annotations

from typing import Callable, Optional

import numpy as np

from . import _astar_kernel as K
from ._kernel_records import SRC_CUBE, SRC_WEIGHTS, Query, read_only
from .progress import report
from .search_sources import Source
from .search_store import Store

__all__ = ["StopFn", "Step", "stopped", "drive", "runner"]

StopFn = Optional[Callable[[], bool]]
Step = Callable[[], int]

def stopped(should_stop: StopFn) -> bool:
    """Whether the termination condition (if any) says stop."""
    return should_stop is not None and bool(should_stop())


def drive(step: Step, should_stop: StopFn) -> Optional[int]:
    """Run kernel chunks (``step()`` returns the kernel's code) until the search is DONE
    or EXHAUSTED, or ``should_stop()`` says stop between chunks (then None)."""
    while True:
        code = step()
        if code != K.RUNNING:
            return code
        if stopped(should_stop):
            return None


def runner(source: Source, st: Store, *, allowed: Optional[np.ndarray], goal_id: Optional[np.ndarray],
           n_goals: int, hmode: int, h_a: float, h_b: float, goal: tuple[int, int], ht: Optional[np.ndarray],
           stop_key: float, settled: np.ndarray, chunk: int, start_cell: int, start_allowed: np.ndarray,
           single: int, reverse: bool, other: Optional[Store] = None, meet: Optional[np.ndarray] = None,
           seen: Optional[np.ndarray] = None, done: Optional[Callable[[], int]] = None) -> Step:
    """A ``step()`` for :func:`drive`: one kernel chunk, growing the heap, the calendar's
    pool and the sparse table as the kernel asks. ``allowed`` None: a search over cells;
    ``other``, ``meet``, ``seen``: one side of a bidirectional search (``other`` the
    opposite side's store); ``done()``: the expansions to report, default this search's."""
    mv = source.move_set
    nd = 1 << mv.shift
    heading = allowed is not None
    # progress: expansions out of the states there are (ompl_field.progress; free unless shown)
    label = "cost-to-go" if reverse and other is None else ("heading search" if heading else "search")
    total = source.rows * source.cols * (nd if heading else 1)
    count = done if done is not None else (lambda: int(st.counters[2]))
    c = source.cost
    # what a search does not use is None: numba compiles a variant per pattern of Nones,
    # each with the other modes' branches pruned
    cube = c.cube if c.kind == SRC_CUBE else None
    w = c.w if c.kind == SRC_WEIGHTS else None
    allowed_ro = None if allowed is None else read_only(np.ascontiguousarray(allowed, dtype=np.bool_))
    abits = K.turn_bits(allowed, nd)
    start_ok = np.ascontiguousarray(start_allowed, dtype=np.bool_)
    g_other = None if other is None else other.g
    q = Query(int(c.rows), int(c.cols), int(n_goals), int(hmode), float(h_a), float(h_b), int(goal[0]), int(goal[1]),
              float(stop_key), int(chunk), int(start_cell), int(single), bool(reverse))

    def step() -> int:
        code = chunk_step()
        report(label, min(count(), total - 1) if code == K.RUNNING else total, total)
        return code

    def chunk_step() -> int:
        while True:
            if st.counters[0] + nd > st.heap.shape[0] // st.entry_floats:
                st.grow_heap()
            code = int(K.search_chunk(cube, w, c.arrays, mv, q, allowed_ro, goal_id, ht, st.keys, st.g, st.parent, st.heap,
                                      st.counters, settled, start_ok, st.cover, g_other, meet, seen, abits, st.cal,
                                      st.slab, st.pool))
            if code == K.GROW:
                st.grow_heap()
            elif code == K.GROW_POOL:
                st.grow_pool()
            elif code == K.GROW_STORE:
                st.grow_table()
            else:
                return code

    return step
