"""One goal searched from both ends at once: over cells (:func:`bidirectional`) and over
(cell, heading) states with no heuristic table (:func:`bidirectional_headings`).

A forward search from the start and one on the reversed lattice from the goal run in
turns of at most :data:`BIDIR_CHUNK` (:data:`HEADING_BIDIR_CHUNK`) expansions on one
potential, until the route through the best meeting state is proved least or one side
settles the other's end (the kernel's ``H_BIDIR``, :func:`ompl_field._astar_kernel.search_chunk`).
Both return ``(status, costs, paths, expansions)`` as :func:`ompl_field.search_core.run_search`.
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

from . import _astar_kernel as K
from . import memory as M
from .search_driver import StopFn, runner, stopped
from .search_result import Cell, Outcome
from .search_routes import headings_of, route_from, route_headings, route_to
from .search_sources import Source
from .search_store import Store, calendar_width

__all__ = ["bidirectional", "bidirectional_headings", "two_heading_stores_fit", "BIDIRECTIONAL_SOURCES",
           "BIDIRECTIONAL_HEADINGS", "BIDIR_HMODES", "BIDIR_CHUNK", "HEADING_BIDIR_CHUNK"]

#: The cost sources whose one-goal searches over cells run from both ends.
BIDIRECTIONAL_SOURCES = frozenset({K.SRC_WEIGHTS, K.SRC_CUBE, K.SRC_FIELD})
#: The heuristics a search from both ends can run on.
BIDIR_HMODES = (K.H_LINEAR, K.H_EUCLID, K.H_NONE)
#: Whether a one-goal full heading search (no heuristic table) runs from both ends.
BIDIRECTIONAL_HEADINGS = True
#: A side runs this many expansions (at most) before the other side's turn.
BIDIR_CHUNK = 1 << 15
#: The same for the heading search, whose turns cost more: each side's frontier is evicted
#: from the cache in the other's turn.
HEADING_BIDIR_CHUNK = 1 << 18


def _meet() -> np.ndarray:
    return np.array([np.inf, 0.0, -1.0, -1.0, 0.0, 0.0, -1.0, 0.0])


def bidirectional(source: Source, start: Cell, goal: Cell, hmode: int, h_a: float, h_b: float,
                  should_stop: StopFn, chunk: int) -> Outcome:
    """One goal over cells, searched from both ends at once."""
    rows, cols = source.rows, source.cols
    n_cells = rows * cols
    (sr, sc), (gr, gc) = start, goal
    start_cell, goal_cell = sr * cols + sc, gr * cols + gc
    if hmode == K.H_NONE:
        h_a = h_b = 0.0  # (the potential is then 0: bidirectional Dijkstra)
    lean = source.lean  # routes read back from the costs, no parents
    # (each side reaches a part of the grid, and reads the other's costs only on the pages
    # the other has written: small pages)
    fwd = Store(n_cells + 1, [n_cells], track=not lean, small_pages=True)
    bwd = Store(n_cells + 1, [goal_cell], track=not lean, small_pages=True)
    meet = _meet()
    seen = np.zeros((2, ((n_cells + 1) >> K.SEEN_SHIFT) + 1), dtype=np.uint8)  # the pages each side wrote
    seen[0, n_cells >> K.SEEN_SHIFT] = seen[1, goal_cell >> K.SEEN_SHIFT] = 1  # (the seeds)
    settled_f = np.full(1, -1, dtype=np.int64)
    settled_b = np.full(1, -1, dtype=np.int64)
    ones = np.ones(source.moves, dtype=np.bool_)
    # (turns of at most a 16th of the grid: on a small one a single turn would do it all)
    bchunk = max(1, min(int(chunk), BIDIR_CHUNK, max(64, n_cells // 16)))
    both = (lambda: int(fwd.counters[2] + bwd.counters[2]))
    common: dict[str, Any] = dict(allowed=None, goal_id=None, n_goals=1, hmode=K.H_BIDIR, h_a=h_a, h_b=h_b, ht=None,
                                  stop_key=np.inf, chunk=bchunk, start_allowed=ones, meet=meet, seen=seen,
                                  done=both)
    step_f = runner(source, fwd, goal=goal, settled=settled_f, start_cell=start_cell, single=goal_cell,
                    reverse=False, other=bwd, **common)
    step_b = runner(source, bwd, goal=start, settled=settled_b, start_cell=-1, single=start_cell, reverse=True,
                    other=fwd, **common)
    sides = ((step_f, bwd, (sr, sc)), (step_b, fwd, (gr, gc)))
    code = K.RUNNING
    while code == K.RUNNING:
        for step, other, own_start in sides:
            if stopped(should_stop):
                return "timeout", np.full(1, np.inf), [None], both()
            meet[K.M_TOP] = other.heap[0] if other.counters[0] > 0 else np.inf
            meet[K.M_OR], meet[K.M_OC] = own_start
            code = step()
            if code != K.RUNNING:
                break

    if settled_f[0] >= 0:
        cost, cells = fwd.value(goal_cell), route_to(source, fwd, start_cell, ones, goal_cell)
    elif settled_b[0] >= 0:
        cost, cells = bwd.value(start_cell), route_from(source, bwd, start_cell, goal_cell, ones)
    elif not np.isfinite(meet[K.M_MU]):  # one side ran out of states: the goal cannot be reached
        return "exhausted", np.full(1, np.inf), [None], both()
    else:
        f_state, b_cell = int(meet[K.M_FWD]), int(meet[K.M_BWD])
        cost = fwd.value(f_state) + bwd.value(b_cell)
        head = route_to(source, fwd, start_cell, ones, f_state)
        tail = route_from(source, bwd, b_cell, goal_cell, ones)
        cells = None if head is None or tail is None else np.concatenate([head, tail[1:]])
    if cells is None:  # (flat zero-cost ground can defeat reading it back) search again, keeping parents
        return bidirectional(source._replace(parents=True), start, goal, hmode, h_a, h_b, should_stop, chunk)
    heads = headings_of(cells, cols, source.moves, source.runs)
    return "done", np.array([cost]), [(cells // cols, cells % cols, heads)], both()


def two_heading_stores_fit(n_cells: int, nd: int) -> bool:
    """Whether the two stores of :func:`bidirectional_headings` fit in the memory available
    (each as large as the one-way search's, :func:`ompl_field.memory.full_heading_store_bytes`,
    though each side writes to a part of it only); else the search runs one way."""
    return 2 * M.full_heading_store_bytes(n_cells, nd) <= M.available_memory_bytes()


def bidirectional_headings(source: Source, start: Cell, goal: Cell, allowed: np.ndarray, hmode: int, h_a: float,
                           h_b: float, start_allowed: np.ndarray, should_stop: StopFn,
                           chunk: int) -> Optional[Outcome]:
    """One goal over (cell, heading) states with no heuristic table (the full heading
    search), searched from both ends at once: a forward search from the start, and one on
    the reversed lattice from the goal (its state (q, k) reached by the reversed move k:
    the route leaves q in heading ``k + nd / 2``; its turn table ``allowed[b + nd/2, a +
    nd/2]`` for ``[a, b]``), each with the ``cover`` mask and the calendar queue of the
    one-way search. A forward state (q, k) and a backward one (q, a) join into a route when
    ``allowed[k, a + nd / 2]``; every pair is checked when the later of the two is reached
    (the kernel's ``M_XC``, ``M_XB``: the other side's start cell and the moves its start
    allows, a route's end). None when the route could not be read back from the costs
    (the caller then runs the one-way search)."""
    rows, cols, nd = source.rows, source.cols, source.moves
    n_cells = rows * cols
    half = nd // 2
    (sr, sc), (gr, gc) = start, goal
    start_cell, goal_cell = sr * cols + sc, gr * cols + gc
    if hmode == K.H_NONE:
        h_a = h_b = 0.0
    turn = (np.arange(nd) + half) % nd
    allowed_rev = np.ascontiguousarray(allowed[np.ix_(turn, turn)].T)  # [a, b] = allowed[b + nd/2, a + nd/2]
    n_states = n_cells * nd + 1
    x_state = n_cells * nd  # each store's start slot
    width = calendar_width(h_a, source.cell_size)
    # (small pages: the kernel need not compact memory to find huge pages for a part of the grid)
    fwd = Store(n_states, [x_state], track=False, cover_cells=n_cells, calendar=width, small_pages=True)
    bwd = Store(n_states, [x_state], track=False, cover_cells=n_cells, calendar=width, small_pages=True)
    meet = _meet()
    seen = np.zeros((2, (n_states >> K.SEEN_SHIFT) + 1), dtype=np.uint8)
    seen[:, x_state >> K.SEEN_SHIFT] = 1
    settled_f = np.full(1, -1, dtype=np.int64)
    settled_b = np.full(1, -1, dtype=np.int64)
    ones = np.ones(nd, dtype=np.bool_)
    bits_f = sum(1 << int(k) for k in np.flatnonzero(start_allowed))
    bchunk = max(1, min(int(chunk), HEADING_BIDIR_CHUNK, max(64, n_states // 16)))
    both = (lambda: int(fwd.counters[2] + bwd.counters[2]))
    common: dict[str, Any] = dict(goal_id=None, n_goals=1, hmode=K.H_BIDIR, h_a=h_a, h_b=h_b, ht=None,
                                  stop_key=np.inf, chunk=bchunk, meet=meet, seen=seen, done=both)
    step_f = runner(source, fwd, allowed=allowed, goal=goal, settled=settled_f, start_cell=start_cell,
                    start_allowed=start_allowed, single=goal_cell, reverse=False, other=bwd, **common)
    step_b = runner(source, bwd, allowed=allowed_rev, goal=start, settled=settled_b, start_cell=goal_cell,
                    start_allowed=ones, single=-1, reverse=True, other=fwd, **common)
    # (own start cell; the other side's start cell and the moves its start allows, in the
    # own side's headings: the backward side's start allows every move; the forward side's,
    # reversed, are start_allowed)
    sides = ((step_f, bwd, (sr, sc), goal_cell, (1 << nd) - 1), (step_b, fwd, (gr, gc), start_cell, bits_f))
    code = K.RUNNING
    while code == K.RUNNING:
        for step, other, own_start, x_cell, x_bits in sides:
            if stopped(should_stop):
                return "timeout", np.full(1, np.inf), [None], both()
            meet[K.M_TOP] = other.least_key()
            meet[K.M_OR], meet[K.M_OC] = own_start
            meet[K.M_XC], meet[K.M_XB] = x_cell, x_bits
            code = step()
            if code != K.RUNNING:
                break
    if settled_f[0] >= 0:
        f_state, b_state = int(settled_f[0]), x_state
    elif not np.isfinite(meet[K.M_MU]):  # one side ran out of states: the goal cannot be reached
        return "exhausted", np.full(1, np.inf), [None], both()
    else:
        f_state, b_state = int(meet[K.M_FWD]), int(meet[K.M_BWD])
    cost = fwd.value(f_state) + bwd.value(b_state)
    head = route_headings(source, fwd, allowed, start_cell, start_allowed, f_state)
    tail = route_headings(source, bwd, allowed_rev, goal_cell, ones, b_state, backward=True)
    if head is None or tail is None:
        return None
    # the route: the start, the forward states, then the backward states' cells from the
    # meeting cell's on towards the goal, each entered in the reverse of its reversed move
    sh = source.move_set.shift
    cells = [start_cell] + [int(v) >> sh for v in head]
    heads = [int(v) % nd for v in head]
    tk = [int(v) % nd for v in tail]
    tc = [int(v) >> sh for v in tail]
    for i in range(len(tail) - 1, -1, -1):
        cells.append(tc[i - 1] if i > 0 else goal_cell)
        heads.append((tk[i] + half) % nd)
    heads = [heads[0] if heads else 0] + heads
    c_arr = np.array(cells, dtype=np.int64)
    return "done", np.array([cost]), [(c_arr // cols, c_arr % cols, np.array(heads, dtype=np.int64))], both()
