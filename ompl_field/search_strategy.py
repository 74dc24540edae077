"""Which searches answer a query over (cell, heading), in which order (:func:`plan_search`).

With a turn table and an optimal heuristic, the relaxation without headings (same moves
and costs, no turning rule) comes first: its cost is a lower bound of the heading
lattice's, so a goal it cannot reach is unreachable, and a goal whose relaxed route obeys
the turn table is solved. Only the other goals are searched over (cell, heading), guided
by the relaxation's exact cost-to-go (a backward search over cells, stopped at
:data:`COST_TO_GO_SLACK` times the relaxed cost). For one goal and a turn table that
binds, the backward search comes first and gives both the relaxed route and the table
(:func:`backward_first`).
"""

from __future__ import annotations

import time
from typing import Any, Callable, Optional, Sequence

import numpy as np

from . import _astar_kernel as K
from .search_core import cost_to_go, run_search
from .search_driver import StopFn, drive, runner, stopped
from .search_result import Cell, SearchResult, timed_out, unreached
from .search_routes import headings_of, route_from
from .search_sources import Source
from .search_store import Store

__all__ = ["plan_search", "as_cell", "backward_first", "gentle_turns_allowed", "HEURISTICS", "COST_TO_GO_SLACK", "Relaxed"]

#: The relaxation's own source and what makes one of its routes a route of the heading
#: lattice (None when it is none).
Relaxed = tuple[Source, Callable[[tuple], Optional[tuple]]]

HEURISTICS = ("admissible", "paper", "none")
#: The cost-to-go search of the relaxation stops at this multiple of the relaxed route's
#: cost: beyond it the table holds that bound, which keeps the heuristic consistent.
COST_TO_GO_SLACK = 1.25


def as_cell(g: Sequence[int]) -> Cell:
    """``g`` as a (row, col) pair of ints."""
    r, c = (int(v) for v in g)  # ValueError unless a pair
    return r, c


def plan_search(source: Source, start: Sequence[int], goals: Sequence[Sequence[int]], *,
                allowed: Optional[np.ndarray], heuristic: str, h_a: float, h_b: float,
                start_allowed: Optional[np.ndarray], should_stop: StopFn, chunk: int, relax: bool, t0: float,
                relaxed: Optional[Relaxed] = None) -> SearchResult:
    """:func:`ompl_field.search.lattice_search` on a source: checks the query, then runs
    the searches it needs. ``relaxed``: the relaxation's own source (8 moves whose routes
    cost no more than the heading lattice's: the bend primitives' single steps) and what
    makes one of its routes a route of the heading lattice; default the source itself and
    the turn table's check."""
    rows, cols = source.rows, source.cols
    nd = source.moves
    if heuristic not in HEURISTICS:
        raise ValueError(f"heuristic must be one of {', '.join(HEURISTICS)}, got {heuristic!r}")
    goals = [as_cell(g) for g in goals]
    start = as_cell(start)
    for what, (r, c) in [("start", start)] + [("goal", g) for g in goals]:
        if not (0 <= r < rows and 0 <= c < cols):
            raise ValueError(f"{what} cell ({r}, {c}) is outside the {rows}x{cols} grid")
    if not goals:
        raise ValueError("at least one goal cell is needed")
    heading = allowed is not None
    if heading:
        allowed = np.ascontiguousarray(allowed, dtype=np.bool_)
        if allowed.shape != (nd, nd):
            raise ValueError(f"allowed must be an {nd}x{nd} table for {nd} moves, got {allowed.shape}")
    start_allowed = (np.ones(nd, dtype=np.bool_) if start_allowed is None
                     else np.ascontiguousarray(start_allowed, dtype=np.bool_))
    if start_allowed.shape != (nd,):
        raise ValueError(f"start_allowed must have {nd} entries, got {start_allowed.shape}")
    octile = source.move_set.octile  # the octile distance bounds 8-move routes; longer moves: the straight line
    hmode = {"admissible": K.H_LINEAR if octile else K.H_EUCLID, "paper": K.H_PAPER, "none": K.H_NONE}[heuristic]
    if len(set(goals)) > 1:
        hmode = K.H_NONE
    args = (source, start, hmode, float(h_a), float(h_b), start_allowed, should_stop, int(chunk))
    extra: dict[str, Any] = {}
    if not (heading and relax and hmode != K.H_PAPER):
        status, costs, paths, expansions = run_search(*args, allowed, goals)
        return SearchResult(status, costs, paths, expansions, time.perf_counter() - t0, extra)
    assert allowed is not None
    if len(set(goals)) == 1 and goals[0] != start and (relaxed is not None or (octile and
                                                                                not gentle_turns_allowed(allowed))):
        return backward_first(source, start, goals, allowed, args, should_stop, int(chunk), t0, relaxed)
    # relaxation first: no headings, same moves and costs
    rsource = source if relaxed is None else relaxed[0]
    if relaxed is None:
        rargs = args
    else:  # its own moves: their start headings, the octile bound where it holds
        rhmode = K.H_LINEAR if (hmode == K.H_EUCLID and rsource.move_set.octile) else hmode
        rargs = (rsource, start, rhmode, float(h_a), float(h_b), start_allowed[::nd // rsource.moves].copy(),
                 should_stop, int(chunk))
    status, costs, paths, expansions = run_search(*rargs, None, goals)
    extra["relaxed_expansions"] = expansions
    if status == "timeout":
        return timed_out(len(goals), time.perf_counter() - t0, expansions, extra)
    todo = []
    for j, p in enumerate(paths):
        if relaxed is not None:
            if p is not None:
                paths[j] = relaxed[1](p)
                if paths[j] is None:
                    todo.append(j)
        elif p is not None and len(p[2]) > 2 and not allowed[p[2][1:-1], p[2][2:]].all():
            todo.append(j)
    extra["heading_goals"] = len(todo)
    if todo:
        # the relaxation's exact cost-to-go (one backward search over cells) is a
        # consistent heuristic for the heading lattice: its edges are a subset
        sub = [goals[j] for j in todo]
        stop_key = COST_TO_GO_SLACK * float(max(costs[j] for j in todo))
        ht, eb = cost_to_go(rsource, sub, should_stop, int(chunk), stop_key)
        expansions += eb
        extra["cost_to_go_expansions"] = eb
        if ht is None:
            return timed_out(len(goals), time.perf_counter() - t0, expansions, extra)
        status, c2, p2, e2 = run_search(*args, allowed, sub, ht)
        del ht
        expansions += e2
        for j, cj, pj in zip(todo, c2, p2):
            costs[j], paths[j] = cj, pj
    else:
        status = "done" if np.all(np.isfinite(costs)) else "exhausted"
    return SearchResult(status, costs, paths, expansions, time.perf_counter() - t0, extra)


def gentle_turns_allowed(allowed: np.ndarray) -> bool:
    """Whether the turn table allows every turn of 45 and 90 degrees. When it does, a
    relaxed route usually obeys it, and the forward relaxation (guided by the linear
    heuristic) is the cheaper first step; when it does not, the relaxed route seldom obeys
    it and :func:`backward_first` saves a pass."""
    n = allowed.shape[0]
    return all(allowed[k, (k + d) % n] for k in range(n) for d in (-2, -1, 1, 2))


def backward_first(source: Source, start: Cell, goals: list[Cell], allowed: np.ndarray, args: tuple[Any, ...],
                   should_stop: StopFn, chunk: int, t0: float, relaxed: Optional[Relaxed] = None) -> SearchResult:
    """The relaxation of one goal for a turn table that binds: one backward search over
    cells from the goal, until the start is settled and then on to
    :data:`COST_TO_GO_SLACK` times its cost. It gives the relaxed route (its parents lead
    from the start to the goal) and, clipped there, the consistent cost-to-go table of
    the heading search, which runs only when the relaxed route breaks the turn table
    (or the start's headings): one pass over the grid fewer than a forward relaxation
    followed by a backward one. ``relaxed``: as for :func:`plan_search`."""
    full_source, source = source, (source if relaxed is None else relaxed[0])
    rows, cols = source.rows, source.cols
    n_cells = rows * cols
    extra: dict[str, Any] = {"relaxation": "backward"}
    (gr, gc), (sr, sc) = goals[0], start
    start_cell = sr * cols + sc
    if stopped(should_stop):
        return timed_out(len(goals), time.perf_counter() - t0, 0, extra)
    lean = source.lean  # the route is read back from the costs
    st = Store(n_cells + 1, [gr * cols + gc], track=not lean)
    settled = np.full(1, -1, dtype=np.int64)
    common: dict[str, Any] = dict(allowed=None, goal_id=None, n_goals=1, hmode=K.H_NONE, h_a=0.0, h_b=0.0,
                                  goal=(0, 0), ht=None, settled=settled, chunk=chunk, start_cell=-1,
                                  start_allowed=np.ones(source.moves, dtype=np.bool_), reverse=True)
    code = drive(runner(source, st, stop_key=np.inf, single=start_cell, **common), should_stop)
    if code is None:
        return timed_out(len(goals), time.perf_counter() - t0, int(st.counters[2]), extra)
    c_rel = st.value(start_cell)
    if not np.isfinite(c_rel):  # the relaxation cannot reach it: neither can the heading lattice
        extra["relaxed_expansions"] = int(st.counters[2])
        return SearchResult("exhausted", *unreached(len(goals)), int(st.counters[2]), time.perf_counter() - t0, extra)
    start_allowed = args[5]
    if relaxed is not None:  # the relaxation's own moves at the start
        start_allowed = start_allowed[::full_source.moves // source.moves].copy()
    cells = route_from(source, st, start_cell, gr * cols + gc, start_allowed)
    if cells is None:  # (flat zero-cost ground can defeat reading it back) keep parents instead
        if relaxed is not None:
            return backward_first(full_source, start, goals, allowed, args, should_stop, chunk, t0,
                                  (source._replace(parents=True), relaxed[1]))
        return backward_first(source._replace(parents=True), start, goals, allowed, args, should_stop, chunk, t0)
    heads = headings_of(cells, cols, source.moves, source.runs)
    if relaxed is not None:
        route = relaxed[1]((cells // cols, cells % cols, heads))
        if route is not None and (len(heads) < 2 or start_allowed[heads[1]]):
            extra.update(relaxed_expansions=int(st.counters[2]), heading_goals=0)
            return SearchResult("done", np.full(len(goals), c_rel), [route] * len(goals), int(st.counters[2]),
                                time.perf_counter() - t0, extra)
    elif (len(heads) < 2 or start_allowed[heads[1]]) and (len(heads) <= 2 or
                                                          allowed[heads[1:-1], heads[2:]].all()):
        extra.update(relaxed_expansions=int(st.counters[2]), heading_goals=0)
        return SearchResult("done", np.full(len(goals), c_rel), [(cells // cols, cells % cols, heads)] * len(goals),
                            int(st.counters[2]), time.perf_counter() - t0, extra)
    st.parent = None  # the table needs no parents
    stop_key = COST_TO_GO_SLACK * c_rel
    if stopped(should_stop) or drive(runner(source, st, stop_key=stop_key, single=-1, **common),
                                     should_stop) is None:
        return timed_out(len(goals), time.perf_counter() - t0, int(st.counters[2]), extra)
    eb = int(st.counters[2])
    table = st.costs(n_cells).reshape(rows, cols)
    del st
    np.minimum(table, stop_key, out=table)
    extra.update(relaxed_expansions=eb, cost_to_go_expansions=eb, heading_goals=1)
    src_, start_, hmode, h_a, h_b, start_ok, stop_fn, chunk_ = args
    status, costs, paths, e2 = run_search(src_, start_, hmode, h_a, h_b, start_ok, stop_fn, chunk_, allowed, goals,
                                          table)
    return SearchResult(status, costs, paths, eb + e2, time.perf_counter() - t0, extra)
