"""Lattice search over (cell, arrival heading): the public wrapper of the compiled kernel.

:func:`lattice_search` works on arrays: it checks inputs, builds the kernel's arrays, runs
it in bounded chunks (so a termination condition is honoured before each search and
between chunks) and turns parent links
back into cell paths. :func:`field_search` is the entry for one vehicle on one field (the
planner and the tours use it): it assembles the lattice, the turn table and the start
headings from a :class:`ompl_field.Physics` and runs :func:`lattice_search`.

Headings and move offsets are those of :mod:`ompl_field.lattice`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Optional, Sequence

import numpy as np

from . import _astar_kernel as K
from .lattice import DC, DR, heading_of_offset

if TYPE_CHECKING:
    from .physics import Physics

__all__ = ["SearchResult", "lattice_search", "field_search", "relaxed_cost_to_go", "HEURISTICS"]

Cell = tuple[int, int]
StopFn = Optional[Callable[[], bool]]

HEURISTICS = ("admissible", "paper", "none")


@dataclass
class SearchResult:
    """Outcome of one search. ``costs[i]`` is ``inf`` where goal i was not reached."""

    status: str                       # "done" | "exhausted" | "timeout"
    costs: np.ndarray
    paths: list                       # per goal: (rows, cols, headings) arrays or None
    expansions: int
    seconds: float
    extra: dict[str, Any] = field(default_factory=dict)


def field_search(physics: Physics, start: Cell, goals: Sequence[Cell], *, objective: str = "energy",
                 constraints: bool = True, turning: bool = True, table: Optional[np.ndarray] = None,
                 path_width: float = 6.0, heuristic: str = "admissible", should_stop: StopFn = None,
                 chunk: int = 200_000, relax: bool = True, reuse_lattice: bool = True) -> SearchResult:
    """Least-cost lattice routes of ``physics.vehicle`` on ``physics.field`` from the cell
    ``start`` to every cell of ``goals`` (``(row, col)`` each).

    Parameters
    ----------
    objective : the move costs, :meth:`Physics.lattice` under this objective.
    constraints : apply the slope limits (to the moves and to the first move's stance at
        the start, :meth:`Physics.start_headings`); False avoids only impassable cells.
    turning : search over (cell, arrival heading) with the turn ``table`` (default: the
        vehicle's, :meth:`Vehicle.allowed_turns` at the field's cell size and
        ``path_width``); False searches cells only.
    reuse_lattice : take the lattice from the caches of :meth:`Physics.lattice` (False:
        build it afresh and keep nothing).
    heuristic, should_stop, chunk, relax : as for :func:`lattice_search`; ``should_stop``
        is also called between the blocks of a lattice build.

    Returns the :class:`SearchResult` of :func:`lattice_search`, with
    ``extra["lattice_built"]`` and ``extra["lattice_s"]`` (whether this call built the
    lattice, and the seconds it took to get it); when ``should_stop`` stopped the build,
    status ``"timeout"`` and ``extra["stopped_in"] == "lattice"``.
    """
    f = physics.field
    built: list[bool] = []
    t0 = time.perf_counter()

    def build_stop() -> bool:  # called only while a lattice is being built
        built.append(True)
        return _stopped(should_stop)

    lat = physics.lattice(objective, constraints, should_stop=build_stop, cache=reuse_lattice)
    info: dict[str, Any] = dict(lattice_built=bool(built), lattice_s=time.perf_counter() - t0)
    if lat is None:
        return SearchResult("timeout", np.full(len(goals), np.inf), [None] * len(goals), 0, info["lattice_s"],
                            dict(info, stopped_in="lattice"))
    allowed = None
    if turning:
        allowed = table if table is not None else physics.vehicle.allowed_turns(f.cell_size, path_width)
    res = lattice_search(lat.cost, start, goals, cell_size=f.cell_size, z=f.z_filled, allowed=allowed,
                         heuristic=heuristic, h_a=lat.h_a, h_b=lat.h_b,
                         start_allowed=physics.start_headings(start) if constraints else None,
                         should_stop=should_stop, chunk=chunk, relax=relax)
    res.extra.update(info)
    return res


def lattice_search(cost: np.ndarray, start: Cell, goals: Sequence[Cell], *,
                   cell_size: float, z: Optional[np.ndarray] = None, allowed: Optional[np.ndarray] = None,
                   heuristic: str = "admissible", h_a: float = 0.0, h_b: float = 0.0,
                   start_allowed: Optional[np.ndarray] = None,
                   should_stop: StopFn = None, chunk: int = 200_000,
                   relax: bool = True) -> SearchResult:
    """Least-cost lattice paths from ``start`` to every cell of ``goals``.

    Parameters
    ----------
    cost : (8, rows, cols) float64 array of move costs, ``inf`` = not allowed (cheapest
        when it is a view of a cell-major (rows, cols, 8) array, as Physics.lattice builds).
    start, goals : (row, col) cells.
    allowed : (8, 8) bool turn table ``[arrival, next]``; None searches cells without
        headings (no turning rule).
    heuristic : ``"admissible"`` (``max(0, h_a * octile + h_b * (z_goal - z))``, one goal
        only), ``"paper"`` (eq. 5: the arrival move's cost per metre times the straight
        distance; not admissible) or ``"none"`` (Dijkstra). Several goals force ``"none"``.
    start_allowed : (8,) bool, headings the first move may take (default all).
    should_stop : called before each search's arrays are set up, between kernel chunks and
        before the backward search of the cost-to-go stage; True stops
        the search with status ``"timeout"`` (no cost, no path).
    relax : with a turn table and an optimal heuristic (``admissible`` or ``none``), first
        solve the relaxation without headings (same moves and costs, no turning rule). Its
        cost is a lower bound of the heading lattice's, so a goal it cannot reach is
        unreachable, and a goal whose relaxed path obeys the turn table is solved
        optimally; only the other goals are searched over (cell, heading). The costs are
        those of the full search; among equal-cost routes another may be returned.
    """
    t0 = time.perf_counter()
    cost = np.asarray(cost)
    if cost.ndim != 3 or cost.shape[0] != 8:
        raise ValueError(f"cost must have shape (8, rows, cols), got {cost.shape}")
    _, rows, cols = cost.shape
    # the kernel reads cell-major (rows, cols, 8); free when cost is a view of such an
    # array (as Physics.lattice builds it), one copy otherwise
    cost = np.ascontiguousarray(cost.transpose(1, 2, 0), dtype=np.float64)
    if heuristic not in HEURISTICS:
        raise ValueError(f"heuristic must be one of {', '.join(HEURISTICS)}, got {heuristic!r}")
    goals = [_cell(g) for g in goals]
    for what, (r, c) in [("start", start)] + [("goal", g) for g in goals]:
        if not (0 <= r < rows and 0 <= c < cols):
            raise ValueError(f"{what} cell ({r}, {c}) is outside the {rows}x{cols} grid")
    if not goals:
        raise ValueError("at least one goal cell is needed")
    heading = allowed is not None
    if heading:
        allowed = np.ascontiguousarray(allowed, dtype=np.bool_)
        if allowed.shape != (8, 8):
            raise ValueError(f"allowed must be an 8x8 table, got {allowed.shape}")
    if z is None:
        z = np.zeros((rows, cols))
    z = np.ascontiguousarray(z, dtype=np.float64)
    start_allowed = (np.ones(8, dtype=np.bool_) if start_allowed is None
                     else np.ascontiguousarray(start_allowed, dtype=np.bool_))
    hmode = {"admissible": K.H_LINEAR, "paper": K.H_PAPER, "none": K.H_NONE}[heuristic]
    if len(set(goals)) > 1:
        hmode = K.H_NONE
    args = (cost, tuple(map(int, start)), z, hmode, float(h_a), float(h_b), float(cell_size), start_allowed,
            should_stop, int(chunk))
    extra: dict = {}
    if not (heading and relax and hmode != K.H_PAPER):
        status, costs, paths, expansions = _search(*args, allowed, goals)
        return SearchResult(status, costs, paths, expansions, time.perf_counter() - t0, extra)
    # relaxation first: no headings, same moves and costs
    status, costs, paths, expansions = _search(*args, None, goals)
    extra["relaxed_expansions"] = expansions
    if status == "timeout":
        return SearchResult(status, np.full(len(goals), np.inf), [None] * len(goals), expansions,
                            time.perf_counter() - t0, extra)
    todo = []
    assert allowed is not None
    for j, p in enumerate(paths):
        if p is not None and len(p[2]) > 2 and not allowed[p[2][1:-1], p[2][2:]].all():
            todo.append(j)
    extra["heading_goals"] = len(todo)
    if todo:
        # the relaxation's exact cost-to-go (one backward search over cells) is a
        # consistent heuristic for the heading lattice: its edges are a subset
        sub = [goals[j] for j in todo]
        ht, eb = _cost_to_go(cost, sub, should_stop, int(chunk))
        expansions += eb
        if ht is None:
            return SearchResult("timeout", np.full(len(goals), np.inf), [None] * len(goals), expansions,
                                time.perf_counter() - t0, extra)
        status, c2, p2, e2 = _search(*args, allowed, sub, ht)
        expansions += e2
        for j, cj, pj in zip(todo, c2, p2):
            costs[j], paths[j] = cj, pj
    else:
        status = "done" if np.all(np.isfinite(costs)) else "exhausted"
    return SearchResult(status, costs, paths, expansions, time.perf_counter() - t0, extra)


def relaxed_cost_to_go(cost: np.ndarray, goals: Sequence[Cell], *, should_stop: StopFn = None,
                       chunk: int = 200_000) -> tuple[Optional[np.ndarray], int]:
    """Least cost from every cell to the nearest of ``goals`` on the lattice without
    headings (one backward Dijkstra): the consistent heuristic :func:`lattice_search` gives
    the heading search when the relaxation's route breaks the turn table.

    ``cost`` as for :func:`lattice_search`, ``(8, rows, cols)``. Returns ``(table,
    expansions)``, ``table`` a (rows, cols) array (``inf``: no goal reachable), or
    ``(None, expansions)`` when ``should_stop()`` said stop.
    """
    cost = np.asarray(cost)
    if cost.ndim != 3 or cost.shape[0] != 8:
        raise ValueError(f"cost must have shape (8, rows, cols), got {cost.shape}")
    cm = np.ascontiguousarray(cost.transpose(1, 2, 0), dtype=np.float64)
    return _cost_to_go(cm, [_cell(g) for g in goals], should_stop, int(chunk))


def _cell(g: Sequence[int]) -> Cell:
    r, c = (int(v) for v in g)  # ValueError unless a pair
    return r, c


def _stopped(should_stop: StopFn) -> bool:
    return should_stop is not None and bool(should_stop())


def _state_arrays(n_states: int, seeds: Sequence[int]):
    """Fresh search state: g (seeds at 0), parent, closed, a heap holding the seeds (all
    keys 0, so already a heap) and the counters the kernel keeps."""
    g = np.full(n_states, np.inf)
    parent = np.full(n_states, -1, dtype=np.int64 if n_states >= 2**31 - 1 else np.int32)
    closed = np.zeros(n_states, dtype=np.uint8)
    hf = np.zeros(max(1 << 14, 2 * len(seeds)), dtype=np.float64)
    hs = np.empty(hf.shape[0], dtype=np.int64)
    hs[:len(seeds)] = seeds
    g[list(seeds)] = 0.0
    return g, parent, closed, [hf, hs], np.array([len(seeds), 0, 0], dtype=np.int64)


def _grow(heap: list, n: int) -> None:
    """Double the kernel's heap arrays ``heap = [hf, hs]`` keeping their first ``n`` entries."""
    for i in (0, 1):
        a = np.empty(2 * heap[i].shape[0], dtype=heap[i].dtype)
        a[:n] = heap[i][:n]
        heap[i] = a


def _drive(step, should_stop) -> Optional[int]:
    """Run kernel chunks (``step()`` returns the kernel's code) until the search is DONE
    or EXHAUSTED, or ``should_stop()`` says stop between chunks (then None)."""
    while True:
        code = step()
        if code != K.RUNNING:
            return code
        if _stopped(should_stop):
            return None


def _cost_to_go(cost: np.ndarray, goals: Sequence[Cell], should_stop: StopFn,
                chunk: int) -> tuple[Optional[np.ndarray], int]:
    """:func:`relaxed_cost_to_go` on cell-major ``(rows, cols, 8)`` costs."""
    if _stopped(should_stop):
        return None, 0
    rows, cols, _ = cost.shape
    n_cells = rows * cols
    g, parent, closed, heap, counters = _state_arrays(n_cells + 1, sorted({r * cols + c for r, c in goals}))
    none_goal = np.full(n_cells, -1, dtype=np.int32)
    all_moves = np.ones((8, 8), dtype=np.bool_)
    z0 = np.zeros((1, 1))
    no_settled = np.full(1, -1, dtype=np.int64)

    def step():  # no goal to settle: runs until every reachable cell is closed
        code = K.GROW
        while code == K.GROW:
            if counters[0] + 8 > heap[0].shape[0]:
                _grow(heap, int(counters[0]))
            code, heap[0], heap[1] = K.search_chunk(
                cost, all_moves, False, none_goal, 1, K.H_NONE, 0.0, 0.0, z0, 0, 0, 1.0, g, parent, closed,
                heap[0], heap[1], counters, no_settled, chunk, -1, all_moves[0], z0, -1, True)
        return code

    if _drive(step, should_stop) is None:
        return None, int(counters[2])
    return g[:n_cells].reshape(rows, cols), int(counters[2])


def _search(cost, start, z, hmode, h_a, h_b, cell_size, start_allowed, should_stop, chunk, allowed, goals,
            htab=None):
    """One kernel search over cells (``allowed`` None) or (cell, heading) states;
    ``htab`` (rows, cols): a per-cell heuristic (replaces ``hmode``)."""
    rows, cols, _ = cost.shape
    n_cells = rows * cols
    heading = allowed is not None
    if not heading:
        allowed = np.ones((8, 8), dtype=np.bool_)
    sr, sc = start
    start_cell = sr * cols + sc
    goal_id = np.full(n_cells, -1, dtype=np.int32)
    uniq: dict = {}
    for g in goals:
        uniq.setdefault(g, len(uniq))
    costs = np.full(len(goals), np.inf)
    paths: list = [None] * len(goals)
    trivial = []
    for g, i in uniq.items():
        if g == (sr, sc):
            trivial.append(i)
        else:
            goal_id[g[0] * cols + g[1]] = i
    n_goals = len(uniq) - len(trivial)
    settled = np.full(len(uniq), -1, dtype=np.int64)

    n_states = n_cells * 8 + 1 if heading else n_cells + 1
    if htab is not None:
        hmode, ht = K.H_TABLE, np.ascontiguousarray(htab, dtype=np.float64)
    else:
        ht = np.zeros((1, 1))
    status = "done"
    expansions = 0
    if n_goals > 0 and _stopped(should_stop):
        status = "timeout"  # before the arrays are set up
    elif n_goals > 0:
        start_state = n_cells * 8 if heading else n_cells
        g, parent, closed, heap, counters = _state_arrays(n_states, [start_state])
        parent[start_state] = -(start_cell + 2)
        gr, gc = goals[0]
        # one goal with index 0: the kernel compares cells instead of looking up goal_id
        single = goals[0][0] * cols + goals[0][1] if n_goals == 1 and not trivial else -1

        def step():
            code = K.GROW
            while code == K.GROW:
                if counters[0] + 8 > heap[0].shape[0]:
                    _grow(heap, int(counters[0]))
                code, heap[0], heap[1] = K.search_chunk(
                    cost, allowed, heading, goal_id, n_goals, hmode, h_a, h_b, z, gr, gc, cell_size, g, parent,
                    closed, heap[0], heap[1], counters, settled, chunk, start_cell, start_allowed, ht, single,
                    False)
            return code

        code = _drive(step, should_stop)
        status = "done" if code == K.DONE else "exhausted" if code == K.EXHAUSTED else "timeout"
        expansions = int(counters[2])
        for gg, i in uniq.items():
            st = settled[i]
            if st < 0:
                continue
            states = K.trace(parent, st, heading, n_cells)[1:]  # drop the start slot
            if heading:
                cells = np.concatenate([[start_cell], states >> 3])
                heads = (states & 7).astype(np.int64)
                heads = np.concatenate([[heads[0] if len(heads) else 0], heads])
            else:
                cells = np.concatenate([[start_cell], states])
                heads = _headings_of(cells, cols)
            for j, gj in enumerate(goals):
                if gj == gg:
                    costs[j] = g[st]
                    paths[j] = (cells // cols, cells % cols, heads)
    for i in trivial:
        for j, gj in enumerate(goals):
            if uniq[gj] == i:
                costs[j] = 0.0
                paths[j] = (np.array([sr]), np.array([sc]), np.array([0]))
    if status == "exhausted" and np.all(np.isfinite(costs)):
        status = "done"
    return status, costs, paths, expansions


def _headings_of(cells: np.ndarray, cols: int) -> np.ndarray:
    """Arrival heading of each cell of a path (the first takes the first move's heading)."""
    if len(cells) < 2:
        return np.zeros(len(cells), dtype=np.int64)
    r, c = cells // cols, cells % cols
    dr, dc = np.diff(r), np.diff(c)
    h = np.array([heading_of_offset(a, b) for a, b in zip(dr, dc)], dtype=np.int64)
    return np.concatenate([[h[0]], h])
