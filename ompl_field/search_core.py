"""One kernel search to its end (:func:`run_search`), and the cost-to-go table of a
backward search over cells (:func:`cost_to_go`).

:func:`run_search` sets up the goals, the store (dense or sparse, with parents or read
back from the costs, the cover mask and calendar queue of the full heading search) and
runs the kernel until done; a one-goal search runs from both ends where it can
(:mod:`ompl_field.search_bidir`).
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from . import _astar_kernel as K
from . import search_bidir as B
from .search_driver import StopFn, drive, runner, stopped
from .search_result import Cell, Outcome
from .search_routes import headings_of, route_headings, route_to
from .search_sources import Source
from .search_store import Store, calendar_width

__all__ = ["run_search", "cost_to_go"]


def run_search(source: Source, start: Cell, hmode: int, h_a: float, h_b: float, start_allowed: np.ndarray,
               should_stop: StopFn, chunk: int, allowed: Optional[np.ndarray], goals: Sequence[Cell],
               htab: Optional[np.ndarray] = None) -> Outcome:
    """One kernel search over cells (``allowed`` None) or (cell, heading) states;
    ``htab`` (rows, cols): a per-cell heuristic (replaces ``hmode``; the states are then
    kept in a sparse table, as such a search reaches few). Returns ``(status, costs,
    paths, expansions)``."""
    rows, cols = source.rows, source.cols
    n_cells = rows * cols
    heading = allowed is not None
    nd = source.moves
    sr, sc = start
    start_cell = sr * cols + sc
    uniq: dict[Cell, int] = {}
    for g in goals:
        uniq.setdefault(g, len(uniq))
    costs = np.full(len(goals), np.inf)
    paths: list = [None] * len(goals)
    trivial = [i for g, i in uniq.items() if g == (sr, sc)]
    n_goals = len(uniq) - len(trivial)
    settled = np.full(len(uniq), -1, dtype=np.int64)
    single = goals[0][0] * cols + goals[0][1] if n_goals == 1 and not trivial else -1
    goal_id: Optional[np.ndarray] = None
    if single < 0:
        goal_id = np.full(n_cells, -1, dtype=np.int32)
        for g, i in uniq.items():
            if g != (sr, sc):
                goal_id[g[0] * cols + g[1]] = i

    one_goal = single >= 0 and htab is None and hmode in B.BIDIR_HMODES and source.kind in B.BIDIRECTIONAL_SOURCES
    if one_goal and not heading and bool(start_allowed.all()):
        status, c1, p1, expansions = B.bidirectional(source, start, goals[0], hmode, h_a, h_b, should_stop, chunk)
        return status, np.full(len(goals), c1[0]), [p1[0]] * len(goals), expansions
    if one_goal and heading and source.lean and B.BIDIRECTIONAL_HEADINGS and B.two_heading_stores_fit(n_cells, nd):
        assert allowed is not None
        res = B.bidirectional_headings(source, start, goals[0], allowed, hmode, h_a, h_b, start_allowed,
                                       should_stop, chunk)
        if res is not None:
            status, c1, p1, expansions = res
            return status, np.full(len(goals), c1[0]), [p1[0]] * len(goals), expansions
    n_states = n_cells * nd + 1 if heading else n_cells + 1
    ht = None
    if htab is not None:
        hmode, ht = K.H_TABLE, np.ascontiguousarray(htab, dtype=np.float64)
    status = "done"
    expansions = 0
    if n_goals > 0 and stopped(should_stop):
        status = "timeout"  # before the arrays are set up
    elif n_goals > 0:
        start_state = n_cells * nd if heading else n_cells
        # a search on the field or a weight grid keeps no parents: the route is read back
        # from the costs (not from a sparse table's), 4 B per state less
        lean = source.lean and (not heading or htab is None)
        # the full heading search's mask of moves taken (the paper's heuristic depends on the move)
        full = heading and htab is None and hmode != K.H_PAPER
        calendar = calendar_width(h_a, source.cell_size) if full else 0.0  # its queue: a calendar queue
        st = Store(n_states, [start_state], sparse=heading and htab is not None, track=not lean,
                   cover_cells=n_cells if full else 0, calendar=calendar)
        step = runner(source, st, allowed=allowed, goal_id=goal_id, n_goals=n_goals, hmode=hmode, h_a=h_a, h_b=h_b,
                      goal=goals[0], ht=ht, stop_key=np.inf, settled=settled, chunk=chunk, start_cell=start_cell,
                      start_allowed=start_allowed, single=single, reverse=False)
        code = drive(step, should_stop)
        status = "done" if code == K.DONE else "exhausted" if code == K.EXHAUSTED else "timeout"
        expansions = int(st.counters[2])
        for gg, i in uniq.items():
            s_ = int(settled[i])
            if s_ < 0:
                continue
            states: Optional[np.ndarray] = None
            if heading:
                assert allowed is not None
                states = route_headings(source, st, allowed, start_cell, start_allowed, s_)
                cells = None if states is None else np.concatenate([[start_cell], states // nd])
            else:
                cells = route_to(source, st, start_cell, start_allowed, s_)
            if cells is None:  # (zero-cost ground can defeat reading it back) search again, keeping parents
                return run_search(source._replace(parents=True), start, hmode, h_a, h_b, start_allowed, should_stop,
                                  chunk, allowed, goals, htab)
            if heading:
                assert states is not None
                heads = (states % nd).astype(np.int64)
                heads = np.concatenate([[heads[0] if len(heads) else 0], heads])
            else:
                heads = headings_of(cells, cols, nd, source.runs)
            for j, gj in enumerate(goals):
                if gj == gg:
                    costs[j] = st.value(s_)
                    paths[j] = (cells // cols, cells % cols, heads)
    for i in trivial:
        for j, gj in enumerate(goals):
            if uniq[gj] == i:
                costs[j] = 0.0
                paths[j] = (np.array([sr]), np.array([sc]), np.array([0]))
    if status == "exhausted" and np.all(np.isfinite(costs)):
        status = "done"
    return status, costs, paths, expansions


def cost_to_go(source: Source, goals: Sequence[Cell], should_stop: StopFn, chunk: int,
               stop_key: float) -> tuple[Optional[np.ndarray], int]:
    """Least cost from every cell to the nearest of ``goals`` (one backward search over
    cells): ``(table, expansions)``, ``(None, expansions)`` when stopped. With a finite
    ``stop_key`` the search stops there and the table holds ``min(cost-to-go, stop_key)``
    (consistent: every cell not settled costs more than ``stop_key``)."""
    if stopped(should_stop):
        return None, 0
    rows, cols = source.rows, source.cols
    n_cells = rows * cols
    st = Store(n_cells + 1, sorted({r * cols + c for r, c in goals}), track=False)
    no_settled = np.full(1, -1, dtype=np.int64)
    # no goal to settle: runs until every reachable cell is closed (or the stop key)
    step = runner(source, st, allowed=None, goal_id=None, n_goals=1, hmode=K.H_NONE, h_a=0.0, h_b=0.0,
                  goal=(0, 0), ht=None, stop_key=float(stop_key), settled=no_settled, chunk=chunk, start_cell=-1,
                  start_allowed=np.ones(source.moves, dtype=np.bool_), single=n_cells + 1, reverse=True)
    if drive(step, should_stop) is None:
        return None, int(st.counters[2])
    expansions = int(st.counters[2])
    table = st.costs(n_cells).reshape(rows, cols)
    del st
    if np.isfinite(stop_key):
        np.minimum(table, stop_key, out=table)
    return table, expansions
