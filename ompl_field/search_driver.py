"""Running the compiled kernel in bounded chunks (:func:`runner`, :func:`drive`).

A runner's ``step()`` is one call of :func:`ompl_field._astar_kernel.search_chunk`, which
stops after at most ``chunk`` expansions or to ask for a larger array; between steps the
caller checks its termination condition (``should_stop``) and the progress display is
fed (:func:`ompl_field.progress.report`).
"""

from __future__ import annotations

from typing import Callable, Optional

import numpy as np

from . import _astar_kernel as K
from ._kernel_records import NO_MEETING, Meeting, Query, empty, read_only
from .progress import report
from .search_sources import Source
from .search_store import Store

__all__ = ["StopFn", "Step", "stopped", "drive", "runner"]

StopFn = Optional[Callable[[], bool]]
Step = Callable[[], int]

_NO_ALLOWED = empty(np.bool_, 2)
_NO_GOAL_ID = empty(np.int32)
_NO_HT = empty(np.float64, 2)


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
    q = Query(heading, _NO_ALLOWED if allowed is None else read_only(np.ascontiguousarray(allowed, dtype=np.bool_)),
              read_only(K.turn_bits(allowed, nd)), int(start_cell),
              read_only(np.ascontiguousarray(start_allowed, dtype=np.bool_)), int(single),
              _NO_GOAL_ID if goal_id is None else read_only(goal_id), int(n_goals), int(goal[0]), int(goal[1]),
              int(hmode), float(h_a), float(h_b), _NO_HT if ht is None else read_only(ht), float(stop_key),
              bool(reverse))
    cost = source.cost

    def meeting() -> Meeting:
        if other is None:
            return NO_MEETING
        assert meet is not None and seen is not None
        return Meeting(read_only(other.g), meet, seen)

    def step() -> int:
        code = chunk_step()
        report(label, min(count(), total - 1) if code == K.RUNNING else total, total)
        return code

    def chunk_step() -> int:
        while True:
            if st.counters[0] + nd > st.heap.shape[0] // st.entry_floats:
                st.grow_heap()
            code = int(K.search_chunk(cost, mv, q, st.arrays(), meeting(), settled, int(chunk)))
            if code == K.GROW:
                st.grow_heap()
            elif code == K.GROW_POOL:
                st.grow_pool()
            elif code == K.GROW_STORE:
                st.grow_table()
            else:
                return code

    return step
