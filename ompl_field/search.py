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

import functools
import mmap
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, NamedTuple, Optional, Sequence

import numpy as np

from . import _astar_kernel as K
from . import _queue_kernel as Q
from . import memory as M
from .progress import report
from .lattice import DC, DR, STEP, UX, UY, move_set, move_table
from .turning import (PRIMITIVE_MOVES, bend_runs, expand_primitive_path, primitive_route, primitive_set,
                      primitive_start_allowed, primitive_turn_table, uses_primitives)

if TYPE_CHECKING:
    from .physics import Physics

__all__ = ["SearchResult", "lattice_search", "field_search", "grid_search", "relaxed_cost_to_go", "Sweep", "field_sweep",
           "grid_sweep",
           "HEURISTICS", "COST_TO_GO_SLACK"]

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


class _Source(NamedTuple):
    """Where the kernel takes its move costs from (the arrays of :func:`K.search_chunk`;
    unused ones are 1-element dummies)."""

    src: int
    cube: np.ndarray
    z: np.ndarray
    ci: np.ndarray
    mu_lut: np.ndarray
    pass_lut: np.ndarray
    w: np.ndarray
    prm: np.ndarray
    flg: np.ndarray
    rows: int
    cols: int
    moves: int = 8
    geo: np.ndarray = np.zeros(2)  # the raster's left and top edges (long moves' midpoints)
    parents: bool = False  # keep parents even where routes are read back from the costs
    runs: tuple = ()  # the bend primitives' runs (n_s, n_d) when the moves are theirs (ompl_field.turning)

    @property
    def lean(self) -> bool:
        """Whether a search over cells keeps no parents and reads its route back from the
        costs (:func:`K.descend`): the field and weight grids, unless ``parents``."""
        return self.src in (K.SRC_FIELD, K.SRC_WEIGHTS) and not self.parents

    @property
    def cell_size(self) -> float:
        return float(self.prm[K.P_CELL])


_D2F = np.zeros((1, 1))
_D2U = np.zeros((1, 1), dtype=np.uint8)
_D3F = np.zeros((1, 1, 1))
_D1F = np.zeros(1)
_D1B = np.zeros(1, dtype=np.bool_)
_D1I = np.zeros(4, dtype=np.int64)
#: The move sets the search runs on (:func:`ompl_field.lattice.move_set`).
MOVE_SETS = (8, 16, 32)


@functools.lru_cache(maxsize=None)
def _moves(n: int) -> tuple:
    """``(dr, dc, ux, uy, step, shift, pieces, cross, n_cross)`` of the n-move set (n =
    1 << shift; for 8 the lattice's own ``DR, DC, UX, UY, STEP``) with its
    :func:`ompl_field.lattice.move_table` (pieces per move, crossed cells)."""
    if n == 8:
        arrs = (DR, DC, UX, UY, STEP)
    else:
        arrs = move_set(n)
    tab = move_table(n)
    return tuple(np.ascontiguousarray(a) for a in arrs) + (n.bit_length() - 1,) + (
        np.ascontiguousarray(tab.pieces), np.ascontiguousarray(tab.cross), np.ascontiguousarray(tab.n_cross))


def _source_moves(source: _Source) -> tuple:
    """:func:`_moves` of the source's move set: its n-move set, or the bend primitives'."""
    if not source.runs:
        return _moves(source.moves)
    return _primitive_moves(*source.runs)


@functools.lru_cache(maxsize=None)
def _primitive_moves(n_s: int, n_d: int) -> tuple:
    """:func:`_moves`'s tuple for the bend primitives of :func:`ompl_field.turning.primitive_set`."""
    p = primitive_set(n_s, n_d)
    arrs = tuple(np.ascontiguousarray(a) for a in (p.dr, p.dc, p.ux, p.uy, p.step))
    return arrs + (PRIMITIVE_MOVES.bit_length() - 1,) + tuple(
        np.ascontiguousarray(a) for a in (p.pieces, p.cross, p.n_cross))


#: The cost-to-go search of the relaxation stops at this multiple of the relaxed route's
#: cost: beyond it the table holds that bound, which keeps the heuristic consistent.
COST_TO_GO_SLACK = 1.25


def _prm(cell_size: float) -> np.ndarray:
    prm = np.zeros(7)
    prm[K.P_CELL] = cell_size
    return prm


def _read_only(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a``. numba compiles a read-only array and a writable one as
    two types, so the kernel is handed its input arrays always read-only (a field's are;
    a stored lattice may come either way): one compiled variant instead of two."""
    v = a.view()
    v.flags.writeable = False
    return v


#: The elevation a stored lattice's search is given when it has none (read-only float32,
#: as a field's elevation: the same compiled variant).
_NO_Z = _read_only(np.zeros((1, 1), dtype=np.float32))


def _cube_source(cost_cm: np.ndarray, z: Optional[np.ndarray], cell_size: float) -> _Source:
    rows, cols, n = cost_cm.shape
    zz = _NO_Z if z is None else _read_only(z)
    return _Source(K.SRC_CUBE, _read_only(cost_cm), zz, _D2U, _D1F, _D1B, _D2F, _prm(cell_size), _D1I, rows, cols,
                   n)


def _field_source(physics: Physics, kind: str, constraints: bool, moves: int = 8) -> _Source:
    """The field's own planning arrays (elevation with nodata filled, class index, friction
    and passability lookup tables; no copies) and the vehicle's parameters: the kernel
    computes each move's physics itself."""
    f = physics.field
    z, ci, mu_lut, pass_lut = f.z_filled, f.class_index, f.mu_lut, f.pass_lut
    prm, flg = physics.kernel_params(kind, constraints)
    rows, cols = z.shape
    left, _, _, top = physics.field.bounds
    return _Source(K.SRC_FIELD, _D3F, z, ci, mu_lut, pass_lut, _D2F, prm, flg, rows, cols, moves,
                   np.array([left, top], dtype=np.float64))


def field_search(physics: Physics, start: Cell, goals: Sequence[Cell], *, objective: str = "energy",
                 constraints: bool = True, turning: bool = True, table: Optional[np.ndarray] = None,
                 path_width: float = 6.0, heuristic: str = "admissible", should_stop: StopFn = None,
                 chunk: int = 200_000, relax: bool = True, reuse_lattice: bool = True,
                 costs: str = "field", moves: int = 8, first_moves: Optional[np.ndarray] = None) -> SearchResult:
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
    costs : ``"field"`` (default): the kernel computes each move's cost when it relaxes
        it, from the field's arrays, with the compiled physics every other component
        calls (nothing stored per move); ``"lattice"``: from the stored move costs of
        :meth:`Physics.lattice` (built once, 64 B per cell; pays when many searches run
        on one field).
    reuse_lattice : with ``costs="lattice"``, take the lattice from the caches of
        :meth:`Physics.lattice` (False: build it afresh and keep nothing).
    moves : the move set, 8 (the paper's), 16 (with the knight moves of the 5x5
        neighbourhood) or 32 (the 7x7 neighbourhood's), :func:`ompl_field.lattice.move_set`;
        a long move costs the continuous segment physics of its motion
        (:mod:`ompl_field._segment_kernel`, computed in the kernel like the 8 moves; with
        ``costs="lattice"`` stored, :meth:`Physics.move_lattice`) and needs every cell it
        crosses passable; the turn table is :meth:`Vehicle.allowed_turns` for that set.
    heuristic, should_stop, chunk, relax : as for :func:`lattice_search`; ``should_stop``
        is also called between the blocks of a lattice build.
    first_moves : (moves,) bool, the headings the first move may take besides the start's
        stance (a route continued from an arrival heading: the turn table's row); on the
        bend primitives (8,) the headings of the single first step.

    Returns the :class:`SearchResult` of :func:`lattice_search`, with
    ``extra["lattice_built"]`` and ``extra["lattice_s"]`` (whether this call built the
    lattice, and the seconds it took to get it; False and the time to gather the field's
    arrays with ``costs="field"``); when ``should_stop`` stopped the build,
    status ``"timeout"`` and ``extra["stopped_in"] == "lattice"``.
    """
    if costs not in ("field", "lattice"):
        raise ValueError(f"costs must be 'field' or 'lattice', got {costs!r}")
    if moves not in MOVE_SETS:
        raise ValueError(f"moves must be one of {', '.join(map(str, MOVE_SETS))}, got {moves!r}")
    f = physics.field
    built: list[bool] = []
    t0 = time.perf_counter()
    if moves != 8 and costs == "lattice":
        if _stopped(should_stop):
            return SearchResult("timeout", np.full(len(goals), np.inf), [None] * len(goals), 0,
                                time.perf_counter() - t0, dict(stopped_in="lattice", costs="lattice"))
        cm = physics.move_lattice(moves, objective, constraints)
        built.append(True)
        source = _cube_source(cm, f.z_filled, f.cell_size)
        h_a, h_b = physics.heuristic_params(objective)
    elif costs == "lattice":
        def build_stop() -> bool:  # called only while a lattice is being built
            built.append(True)
            return _stopped(should_stop)

        lat = physics.lattice(objective, constraints, should_stop=build_stop, cache=reuse_lattice)
        if lat is None:
            info0: dict[str, Any] = dict(lattice_built=True, lattice_s=time.perf_counter() - t0, costs=costs)
            return SearchResult("timeout", np.full(len(goals), np.inf), [None] * len(goals), 0,
                                info0["lattice_s"], dict(info0, stopped_in="lattice"))
        source = _cube_source(np.ascontiguousarray(lat.cost.transpose(1, 2, 0)), f.z_filled, f.cell_size)
        h_a, h_b = lat.h_a, lat.h_b
    else:
        source = _field_source(physics, objective, constraints, moves)
        h_a, h_b = physics.heuristic_params(objective)
    info: dict[str, Any] = dict(lattice_built=bool(built), lattice_s=time.perf_counter() - t0, costs=costs)
    allowed = None
    r_min = physics.vehicle.min_turning_radius_m
    if turning and table is None and uses_primitives(r_min, f.cell_size, moves):
        sh8 = physics.start_headings(start, 8) if constraints else None
        if first_moves is not None:
            sh8 = np.asarray(first_moves, dtype=np.bool_) & (True if sh8 is None else sh8)
        return _primitive_search(source, start, goals, bend_runs(r_min, f.cell_size), heuristic=heuristic, h_a=h_a,
                                 h_b=h_b, start_headings=sh8,
                                 should_stop=should_stop, chunk=chunk, relax=relax, info=info)
    if turning:
        allowed = table if table is not None else physics.vehicle.allowed_turns(f.cell_size, path_width,
                                                                                moves=moves)
    first = physics.start_headings(start, moves) if constraints else None
    if first_moves is not None:
        first = np.asarray(first_moves, dtype=np.bool_) & (True if first is None else first)
    res = _lattice_search(source, start, goals, allowed=allowed, heuristic=heuristic, h_a=h_a, h_b=h_b,
                          start_allowed=first,
                          should_stop=should_stop, chunk=chunk, relax=relax, t0=time.perf_counter())
    res.extra.update(info)
    return res


def _primitive_search(source: _Source, start: Cell, goals: Sequence[Cell], runs: tuple[int, int], *, heuristic: str,
                      h_a: float, h_b: float, start_headings: Optional[np.ndarray], should_stop: StopFn, chunk: int,
                      relax: bool, info: dict) -> SearchResult:
    """:func:`field_search` on the bend primitives (:mod:`ompl_field.turning`) of an 8-move
    source: the search over (cell, arrival primitive) with their turn table, the routes
    given back cell by cell with 8-move headings (``extra["primitives"]`` the runs)."""
    single = source
    if source.src == K.SRC_CUBE:  # a run costs its single moves' stored costs, summed
        source = _cube_source(_primitive_cube(source.cube, runs), None if source.z is _NO_Z else source.z,
                              source.cell_size)
    source = source._replace(moves=PRIMITIVE_MOVES, runs=tuple(runs))
    ones = np.ones(8, dtype=np.bool_)
    # the relaxation runs on the single steps alone (a run costs its steps), its route kept
    # where its bends have their runs (primitive_route)
    res = _lattice_search(source, start, goals, allowed=primitive_turn_table(), heuristic=heuristic, h_a=h_a,
                          h_b=h_b, start_allowed=primitive_start_allowed(ones if start_headings is None
                                                                         else start_headings),
                          should_stop=should_stop, chunk=chunk, relax=relax, t0=time.perf_counter(),
                          relaxed=(single, lambda p: primitive_route(p, runs)))
    res.paths = [None if p is None else expand_primitive_path(p[0], p[1], p[2], runs) for p in res.paths]
    res.extra.update(info, primitives=tuple(runs))
    return res


def _primitive_cube(cube: np.ndarray, runs: tuple[int, int]) -> np.ndarray:
    """The cell-major (rows, cols, 16) costs of the bend primitives from an 8-move one:
    move ``2 h`` the single step's, ``2 h + 1`` the sum of the run's single steps (``inf``
    where it leaves the raster or a step is not allowed)."""
    rows, cols, _ = cube.shape
    out = np.full((rows, cols, PRIMITIVE_MOVES), np.inf)
    for h in range(8):
        out[:, :, 2 * h] = cube[:, :, h]
        n = runs[h % 2]
        acc = np.zeros((rows, cols))
        for i in range(n):
            shifted = np.full((rows, cols), np.inf)
            dr, dc = i * int(DR[h]), i * int(DC[h])
            r0, r1 = max(0, -dr), min(rows, rows - dr)
            c0, c1 = max(0, -dc), min(cols, cols - dc)
            if r0 < r1 and c0 < c1:
                shifted[r0:r1, c0:c1] = cube[r0 + dr:r1 + dr, c0 + dc:c1 + dc, h]
            acc += shifted
        out[:, :, 2 * h + 1] = acc
    return out


def lattice_search(cost: np.ndarray, start: Cell, goals: Sequence[Cell], *,
                   cell_size: float, z: Optional[np.ndarray] = None, allowed: Optional[np.ndarray] = None,
                   heuristic: str = "admissible", h_a: float = 0.0, h_b: float = 0.0,
                   start_allowed: Optional[np.ndarray] = None,
                   should_stop: StopFn = None, chunk: int = 200_000,
                   relax: bool = True) -> SearchResult:
    """Least-cost lattice paths from ``start`` to every cell of ``goals``.

    Parameters
    ----------
    cost : (n, rows, cols) float64 array of move costs, ``inf`` = not allowed (cheapest
        when it is a view of a cell-major (rows, cols, n) array, as Physics.lattice builds);
        n = 8, 16 or 32 moves of :func:`ompl_field.lattice.move_set` (8: the paper's).
    start, goals : (row, col) cells.
    allowed : (n, n) bool turn table ``[arrival, next]``; None searches cells without
        headings (no turning rule).
    heuristic : ``"admissible"`` (``max(0, h_a * octile + h_b * (z_goal - z))``, one goal
        only), ``"paper"`` (eq. 5: the arrival move's cost per metre times the straight
        distance; not admissible) or ``"none"`` (Dijkstra). Several goals force ``"none"``.
    start_allowed : (n,) bool, headings the first move may take (default all).
    should_stop : called before each search's arrays are set up, between kernel chunks and
        before the backward search of the cost-to-go stage; True stops
        the search with status ``"timeout"`` (no cost, no path).
    relax : with a turn table and an optimal heuristic (``admissible`` or ``none``), first
        solve the relaxation without headings (same moves and costs, no turning rule). Its
        cost is a lower bound of the heading lattice's, so a goal it cannot reach is
        unreachable, and a goal whose relaxed path obeys the turn table is solved
        optimally; only the other goals are searched over (cell, heading), guided by the
        relaxation's exact cost-to-go (a backward search over cells, stopped at
        :data:`COST_TO_GO_SLACK` times the relaxed cost, beyond which the table holds that
        bound). The costs are those of the full search; among equal-cost routes another
        may be returned.
    """
    t0 = time.perf_counter()
    cost = np.asarray(cost)
    if cost.ndim != 3 or cost.shape[0] not in MOVE_SETS:
        raise ValueError(f"cost must have shape (n, rows, cols) with n in {MOVE_SETS}, got {cost.shape}")
    _, rows, cols = cost.shape
    # the kernel reads cell-major (rows, cols, 8); free when cost is a view of such an
    # array (as Physics.lattice builds it), one copy otherwise
    cm = np.ascontiguousarray(cost.transpose(1, 2, 0), dtype=np.float64)
    zz = None if z is None else np.ascontiguousarray(z)
    if z is None:
        h_b = 0.0
    return _lattice_search(_cube_source(cm, zz, float(cell_size)), start, goals, allowed=allowed,
                           heuristic=heuristic, h_a=h_a, h_b=h_b, start_allowed=start_allowed,
                           should_stop=should_stop, chunk=chunk, relax=relax, t0=t0)


def grid_search(weights: np.ndarray, start: Cell, goals: Sequence[Cell], *, cell_size: float = 1.0,
                heuristic: str = "admissible", should_stop: StopFn = None,
                chunk: int = 1 << 20) -> SearchResult:
    """Least-cost 8-connected paths on an isotropic weight grid: a move between
    neighbours p, q costs ``(w_p + w_q) / 2 * length`` (scikit-image ``MCP_Geometric``'s
    model; ``inf`` weights are impassable), computed in the kernel as it relaxes the move
    (in float64; a float32 grid is read as it is).
    ``heuristic="admissible"`` uses ``min(w) * octile distance``."""
    w = np.asarray(weights)
    # float32 weights stay float32 (half the memory traffic; each move's cost is still
    # computed in float64), anything else is read as float64
    w = np.ascontiguousarray(w, dtype=np.float32 if w.dtype == np.float32 else np.float64)
    if w.ndim != 2:
        raise ValueError(f"weights must be a 2-D array, got shape {w.shape}")
    rows, cols = w.shape
    lo = float(np.min(w, initial=np.inf, where=~np.isnan(w)))  # (no copy of the grid)
    if lo < 0:
        raise ValueError("weights must not be negative")
    h_a = lo if np.isfinite(lo) else 0.0
    src = _Source(K.SRC_WEIGHTS, _D3F, _D2F, _D2U, _D1F, _D1B, w, _prm(float(cell_size)), _D1I, rows, cols)
    return _lattice_search(src, start, goals, allowed=None, heuristic=heuristic, h_a=h_a, h_b=0.0,
                           start_allowed=None, should_stop=should_stop, chunk=chunk, relax=False,
                           t0=time.perf_counter())


def _lattice_search(source: _Source, start: Cell, goals: Sequence[Cell], *, allowed: Optional[np.ndarray],
                    heuristic: str, h_a: float, h_b: float, start_allowed: Optional[np.ndarray],
                    should_stop: StopFn, chunk: int, relax: bool, t0: float,
                    relaxed: Optional[tuple[_Source, Callable[[tuple], Optional[tuple]]]] = None) -> SearchResult:
    """:func:`lattice_search` on a source. ``relaxed``: the relaxation's own source (8 moves
    whose routes cost no more than the heading lattice's: the bend primitives' single
    steps) and what makes one of its routes a route of the heading lattice (None when it
    is none); default the source itself and the turn table's check."""
    rows, cols = source.rows, source.cols
    nd = source.moves
    if heuristic not in HEURISTICS:
        raise ValueError(f"heuristic must be one of {', '.join(HEURISTICS)}, got {heuristic!r}")
    goals = [_cell(g) for g in goals]
    start = _cell(start)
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
    # octile distance bounds 8-move routes; longer moves cut corners: the straight line
    hmode = {"admissible": K.H_LINEAR if nd == 8 else K.H_EUCLID, "paper": K.H_PAPER, "none": K.H_NONE}[heuristic]
    if len(set(goals)) > 1:
        hmode = K.H_NONE
    args = (source, start, hmode, float(h_a), float(h_b), start_allowed, should_stop, int(chunk))
    extra: dict = {}
    if not (heading and relax and hmode != K.H_PAPER):
        status, costs, paths, expansions = _search(*args, allowed, goals)
        return SearchResult(status, costs, paths, expansions, time.perf_counter() - t0, extra)
    assert allowed is not None
    if len(set(goals)) == 1 and goals[0] != start and (relaxed is not None or (nd == 8 and
                                                                                not _gentle_turns_allowed(allowed))):
        return _backward_first(source, start, goals, allowed, args, should_stop, int(chunk), t0, relaxed)
    # relaxation first: no headings, same moves and costs
    rsource = source if relaxed is None else relaxed[0]
    if relaxed is None:
        rargs = args
    else:  # its own moves: their start headings, the octile bound for 8
        rhmode = K.H_LINEAR if (hmode == K.H_EUCLID and rsource.moves == 8) else hmode
        rargs = (rsource, start, rhmode, float(h_a), float(h_b), start_allowed[::nd // rsource.moves].copy(),
                 should_stop, int(chunk))
    status, costs, paths, expansions = _search(*rargs, None, goals)
    extra["relaxed_expansions"] = expansions
    if status == "timeout":
        return SearchResult(status, np.full(len(goals), np.inf), [None] * len(goals), expansions,
                            time.perf_counter() - t0, extra)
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
        ht, eb = _cost_to_go(rsource, sub, should_stop, int(chunk), stop_key)
        expansions += eb
        extra["cost_to_go_expansions"] = eb
        if ht is None:
            return SearchResult("timeout", np.full(len(goals), np.inf), [None] * len(goals), expansions,
                                time.perf_counter() - t0, extra)
        status, c2, p2, e2 = _search(*args, allowed, sub, ht)
        del ht
        expansions += e2
        for j, cj, pj in zip(todo, c2, p2):
            costs[j], paths[j] = cj, pj
    else:
        status = "done" if np.all(np.isfinite(costs)) else "exhausted"
    return SearchResult(status, costs, paths, expansions, time.perf_counter() - t0, extra)


def _gentle_turns_allowed(allowed: np.ndarray) -> bool:
    """Whether the turn table allows every turn of 45 and 90 degrees. When it does, a
    relaxed route usually obeys it, and the forward relaxation (guided by the linear
    heuristic: measured 20 % fewer expansions than the backward search on the demo at
    30 m) is the cheaper first step; when it does not, the relaxed route seldom obeys it
    and :func:`_backward_first` saves a pass (measured: 0.44 s instead of 0.67 s there,
    with a table of 0 and 45 degree turns)."""
    n = allowed.shape[0]
    return all(allowed[k, (k + d) % n] for k in range(n) for d in (-2, -1, 1, 2))


def _backward_first(source: _Source, start: Cell, goals: list, allowed: np.ndarray, args: tuple[Any, ...],
                    should_stop: StopFn, chunk: int, t0: float,
                    relaxed: Optional[tuple[_Source, Callable[[tuple], Optional[tuple]]]] = None) -> SearchResult:
    """The relaxation of one goal for a turn table that binds: one backward search over
    cells from the goal, until the start is settled and then on to
    :data:`COST_TO_GO_SLACK` times its cost. It gives the relaxed route (its parents lead
    from the start to the goal) and, clipped there, the consistent cost-to-go table of
    the heading search, which runs only when the relaxed route breaks the turn table
    (or the start's headings): one pass over the grid fewer than a forward relaxation
    followed by a backward one. ``relaxed``: as for :func:`_lattice_search` (the relaxation
    on its own source, its route made the heading lattice's)."""
    full_source, source = source, (source if relaxed is None else relaxed[0])
    rows, cols = source.rows, source.cols
    n_cells = rows * cols
    extra: dict = {"relaxation": "backward"}
    (gr, gc), (sr, sc) = goals[0], start
    start_cell = sr * cols + sc
    if _stopped(should_stop):
        return SearchResult("timeout", np.full(len(goals), np.inf), [None] * len(goals), 0,
                            time.perf_counter() - t0, extra)
    lean = source.lean  # the route is read back from the costs (K.descend)
    st = _Store(n_cells + 1, [gr * cols + gc], track=not lean)
    settled = np.full(1, -1, dtype=np.int64)
    common: dict[str, Any] = dict(allowed=None, goal_id=None, n_goals=1, hmode=K.H_NONE, h_a=0.0, h_b=0.0,
                                  goal=(0, 0), ht=None,
                                  settled=settled, chunk=chunk, start_cell=-1,
                                  start_allowed=np.ones(source.moves, dtype=np.bool_), reverse=True)
    code = _drive(_runner(source, st, stop_key=np.inf, single=start_cell, **common), should_stop)
    if code is None:
        return SearchResult("timeout", np.full(len(goals), np.inf), [None] * len(goals), int(st.counters[2]),
                            time.perf_counter() - t0, extra)
    c_rel = st.value(start_cell)
    if not np.isfinite(c_rel):  # the relaxation cannot reach it: neither can the heading lattice
        extra["relaxed_expansions"] = int(st.counters[2])
        return SearchResult("exhausted", np.full(len(goals), np.inf), [None] * len(goals), int(st.counters[2]),
                            time.perf_counter() - t0, extra)
    start_allowed = args[5]
    if relaxed is not None:  # the relaxation's own moves at the start
        start_allowed = start_allowed[::full_source.moves // source.moves].copy()
    cells = _route_from(source, st, start_cell, gr * cols + gc, start_allowed)
    if cells is None:  # (flat zero-cost ground can defeat reading it back) keep parents instead
        if relaxed is not None:
            return _backward_first(full_source, start, goals, allowed, args, should_stop, chunk, t0,
                                   (source._replace(parents=True), relaxed[1]))
        keep = source._replace(parents=True)
        return _backward_first(keep, start, goals, allowed, args, should_stop, chunk, t0)
    heads = _headings_of(cells, cols, source.moves, source.runs)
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
    if _stopped(should_stop) or _drive(_runner(source, st, stop_key=stop_key, single=-1, **common),
                                       should_stop) is None:
        return SearchResult("timeout", np.full(len(goals), np.inf), [None] * len(goals), int(st.counters[2]),
                            time.perf_counter() - t0, extra)
    eb = int(st.counters[2])
    table = st.costs(n_cells).reshape(rows, cols)
    del st
    np.minimum(table, stop_key, out=table)
    extra.update(relaxed_expansions=eb, cost_to_go_expansions=eb, heading_goals=1)
    src_, start_, hmode, h_a, h_b, start_ok, stop_fn, chunk_ = args
    status, costs, paths, e2 = _search(src_, start_, hmode, h_a, h_b, start_ok, stop_fn, chunk_, allowed, goals, table)
    return SearchResult(status, costs, paths, eb + e2, time.perf_counter() - t0, extra)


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
    return _cost_to_go(_cube_source(cm, None, 1.0), [_cell(g) for g in goals], should_stop,
                       int(chunk), np.inf)


def _cell(g: Sequence[int]) -> Cell:
    r, c = (int(v) for v in g)  # ValueError unless a pair
    return r, c


def _stopped(should_stop: StopFn) -> bool:
    return should_stop is not None and bool(should_stop())


def lazy_zeros(n: int, dtype: Any, small_pages: bool = True) -> np.ndarray:
    """``n`` zeros that take memory only for the pages written. ``small_pages``: an
    anonymous mapping in the system's small pages, for a search that reaches part of the
    grid (``np.zeros`` asks for 2 MiB huge pages on large arrays, and a search that
    touches one cell of such a page is given all of it); else ``np.zeros``, whose huge
    pages are faster for a search that reaches all of it (10000² cost-to-go: 44-46 s
    against 50-54 s in small pages). Small arrays are plain ``np.zeros``."""
    dt = np.dtype(dtype)
    if not small_pages or n * dt.itemsize < LAZY_ZEROS_MIN_BYTES:
        return aligned_zeros(n, dt)
    # (shared, as mmap makes it by default: its page faults map 64 KiB around the page, and
    # measured faster than a private mapping's one page each: demo heading search from both
    # ends 0.50 s against 0.52 s)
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


#: Bytes per cache line (x86-64, arm64).
CACHE_LINE = 64


#: From this size on, the arrays of a store that asks for small pages are mappings.
LAZY_ZEROS_MIN_BYTES = 1 << 20


#: Stores smaller than this are not checked against the memory available (the check reads
#: /proc/meminfo; small stores always fit once the grid itself was admitted).
STORE_CHECK_MIN_BYTES = 64 << 20


def _check_store_fits(n_slots: int, parent_bytes: int, cover_cells: int) -> None:
    """MemoryError, before anything is allocated, when a dense store of ``n_slots`` states
    (a cost and a parent each, and the per-cell cover mask) could not fit in the memory
    available if the search reached every state (its pages are mapped lazily)."""
    _check_alloc(int(n_slots) * (8 + int(parent_bytes)) + int(cover_cells) * 4, f"{n_slots} (cell, heading) states")


def _check_alloc(need: int, what: str) -> None:
    """MemoryError when ``need`` more bytes for a search's store (``what``) exceed the memory
    available: a search over (cell, heading) on a large fine grid (the turning model's 16
    primitives a cell at 1 m) would otherwise grow until the kernel's OOM killer ends the
    process, instead of a one-line refusal."""
    if need < STORE_CHECK_MIN_BYTES:
        return
    avail = M.available_memory_bytes()
    if need > avail:
        raise MemoryError(f"the search's store of {what} needs {M.format_bytes(need)} more, "
                          f"{M.format_bytes(avail)} is available")


class _Store:
    """The kernel's per-state arrays: dense (indexed by state) or a sparse open-addressing
    table (memory for the states reached only), ``g`` (float64 costs in the kernel's stored
    form, int64 :data:`K.INF_BITS`, the sign bit set once closed) and ``parent`` (the
    parent state + 1; int32, int64 from 2**31 states or in the sparse table; None when
    ``track`` is False), both zeros at first, which take memory only for the pages
    touched (:func:`lazy_zeros`: 2 MiB pages, or small ones with ``small_pages``); with
    the heap of (key, state) pairs, the kernel's counters and, for ``cover_cells`` > 0,
    its per-cell ``cover`` mask (uint32, zeros; else None). With ``calendar`` > 0 (the
    full heading search), its queue is a calendar queue of buckets that wide at first
    (``cal``, ``slab``, ``pool``: :mod:`ompl_field._queue_kernel`), the heap holding its
    current bucket as (key, state, cost) triples."""

    def __init__(self, n_states: int, seeds: Sequence[int], *, sparse: bool = False, track: bool = True,
                 cover_cells: int = 0, small_pages: bool = False, calendar: float = 0.0) -> None:
        if sparse:
            cap = 1 << max(12, (4 * len(seeds)).bit_length())
            self.keys: Optional[np.ndarray] = np.full(cap, -1, dtype=np.int64)
            n_slots = cap
        else:
            self.keys = None
            n_slots = n_states
        ptype = np.int64 if (sparse or n_states >= 2**31 - 1) else np.int32
        if not sparse:
            _check_store_fits(n_slots, np.dtype(ptype).itemsize if track else 0, cover_cells)
        # costs in the kernel's stored form (K.INF_BITS): zeros = not reached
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
            self.g[self.slot(s)] = K.ZERO_BITS

    def slot(self, s: int) -> int:
        """The slot of state ``s`` (inserted when new, in the sparse table)."""
        if self.keys is None:
            return int(s)
        assert self.keys is not None
        i = int(K.slot_of(self.keys, int(s)))
        if self.keys[i] < 0:
            self.keys[i] = s
            self.counters[3] += 1
        return i

    def value(self, s: int) -> float:
        """The cost of state ``s`` (``inf``: not reached)."""
        if self.keys is None:
            return _cost(self.g[s])
        assert self.keys is not None
        i = int(K.slot_of(self.keys, int(s)))
        return _cost(self.g[i]) if self.keys[i] == s else np.inf

    def costs(self, n: int) -> np.ndarray:
        """The first ``n`` costs as float64 (``inf``: not reached), decoded in place: the
        store's costs are used up."""
        bits = self.g[:n]
        bits ^= K.INF_BITS
        out = bits.view(np.float64)
        np.abs(out, out=out)  # closed states have the sign bit set
        self.g = np.empty(0, dtype=np.int64)
        return out

    @property
    def entry_floats(self) -> int:
        """float64 per heap entry: (key, state), or the calendar's (key, state, cost)."""
        return 3 if self.cal is not None else 2

    def grow_heap(self) -> None:
        """Double the heap keeping its first ``counters[0]`` entries."""
        _check_alloc(2 * self.heap.nbytes, f"a heap of {2 * self.heap.shape[0] // self.entry_floats} entries")
        a = np.empty(2 * self.heap.shape[0])
        m = self.entry_floats * int(self.counters[0])
        a[:m] = self.heap[:m]
        self.heap = a

    def grow_pool(self) -> None:
        """Double the calendar queue's pool."""
        assert self.pool is not None
        _check_alloc(2 * self.pool.nbytes, "the calendar queue's pool")
        a = np.zeros(2 * self.pool.shape[0])
        a[:self.pool.shape[0]] = self.pool
        self.pool = a

    def grow_table(self) -> None:
        """Double the sparse table."""
        assert self.keys is not None
        cap = 2 * self.keys.shape[0]
        _check_alloc(cap * (24 if self.parent is not None else 16), f"{cap} (cell, heading) states")
        keys, g = np.full(cap, -1, dtype=np.int64), np.zeros(cap, dtype=np.int64)
        parent = np.zeros(cap, dtype=np.int64) if self.parent is not None else None
        K.rehash(self.keys, self.g, self.parent, keys, g, parent)
        self.keys, self.g, self.parent = keys, g, parent


def _cost(bits: Any) -> float:
    """A cost from its stored form (:data:`K.INF_BITS`), the closed mark dropped."""
    return abs(float((np.int64(bits) ^ K.INF_BITS).view(np.float64)))


def _descend(source: _Source, g: np.ndarray, start_cell: int, start_allowed: np.ndarray, end_cell: int,
             backward: bool) -> Optional[np.ndarray]:
    """:func:`K.descend` on a field or weight-grid source: the route's cells, or None when
    the walk failed."""
    mdr, mdc, mux, muy, mstep, _, mpieces, mcross, mncross = _source_moves(source)
    w = source.w if source.src == K.SRC_WEIGHTS else None
    cells = K.descend(None, w, source.z, source.ci, source.mu_lut, source.pass_lut, source.prm, source.flg,
                      source.rows, source.cols, mdr, mdc, mux, muy, mstep, mpieces, mcross, mncross, source.geo, g,
                      start_cell, start_allowed, end_cell, backward)
    return cells if len(cells) else None


def _route_to(source: _Source, st: _Store, start_cell: int, start_allowed: np.ndarray,
              state: int) -> Optional[np.ndarray]:
    """The cells from the start to the cell of ``state`` (a cell, or the start slot) of a
    forward search over cells: read back from the costs on a lean source, else from the
    parents; None when the reading back failed (then search again keeping parents)."""
    n_cells = source.rows * source.cols
    if state == n_cells:
        return np.array([start_cell])
    if source.lean:
        return _descend(source, st.g, start_cell, start_allowed, state, backward=False)
    assert st.parent is not None
    return np.concatenate([[start_cell], K.trace(None, st.parent, state, False, n_cells, 1)[1:]])


def _route_headings(source: _Source, st: _Store, allowed: np.ndarray, start_cell: int, start_allowed: np.ndarray,
                    state: int, backward: bool = False) -> Optional[np.ndarray]:
    """The states of the route to ``state`` (the first move's state first; none for the
    start slot) of a forward search over (cell, heading) states: from the parents where it
    kept them, else read back from its costs (a dense store, :func:`K.descend_headings`);
    None when the reading back failed (then search again keeping parents). ``backward``:
    of the backward side of :func:`_bidirectional_headings` (no parents; ``allowed`` its
    reversed table, ``start_cell`` the goal)."""
    n_cells = source.rows * source.cols
    nd = source.moves
    if state == n_cells * nd:
        return np.zeros(0, dtype=np.int64)
    if st.parent is not None:
        return K.trace(st.keys, st.parent, state, True, n_cells, nd)[1:]  # (the start slot dropped)
    mdr, mdc, mux, muy, mstep, sh, mpieces, mcross, mncross = _source_moves(source)
    w = source.w if source.src == K.SRC_WEIGHTS else None
    states = K.descend_headings(None, w, source.z, source.ci, source.mu_lut, source.pass_lut, source.prm, source.flg,
                                source.rows, source.cols, mdr, mdc, mux, muy, mstep, mpieces, mcross, mncross,
                                source.geo, st.g, sh, np.ascontiguousarray(allowed, dtype=np.bool_), start_cell,
                                start_allowed, state, backward)
    return states if len(states) else None


def _route_from(source: _Source, st: _Store, cell: int, goal_cell: int,
                start_allowed: np.ndarray) -> Optional[np.ndarray]:
    """The cells from ``cell`` to the goal of a backward search over cells seeded at
    ``goal_cell`` (the first move limited by ``start_allowed``), as :func:`_route_to`."""
    if source.lean:
        return _descend(source, st.g, cell, start_allowed, goal_cell, backward=True)
    assert st.parent is not None
    return K.trace(None, st.parent, cell, False, source.rows * source.cols, 1)[::-1].copy()


def _drive(step, should_stop) -> Optional[int]:
    """Run kernel chunks (``step()`` returns the kernel's code) until the search is DONE
    or EXHAUSTED, or ``should_stop()`` says stop between chunks (then None)."""
    while True:
        code = step()
        if code != K.RUNNING:
            return code
        if _stopped(should_stop):
            return None


def _runner(source: _Source, st: _Store, *, allowed: Optional[np.ndarray], goal_id: Optional[np.ndarray],
            n_goals: int, hmode: int, h_a: float, h_b: float, goal: Cell, ht: Optional[np.ndarray],
            stop_key: float, settled: np.ndarray, chunk: int, start_cell: int, start_allowed: np.ndarray,
            single: int, reverse: bool, g_other: Optional[np.ndarray] = None, meet: Optional[np.ndarray] = None,
            seen: Optional[np.ndarray] = None, done: Optional[Callable[[], int]] = None):
    """A ``step()`` for :func:`_drive`: one kernel chunk, growing the heap and the sparse
    table as the kernel asks (``g_other``, ``meet``, ``seen``: one side of a bidirectional
    search, :func:`K.search_chunk`; ``done()``: the expansions to report, default this
    search's)."""
    mdr, mdc, mux, muy, mstep, sh, mpieces, mcross, mncross = _source_moves(source)
    nd = 1 << sh
    cube = source.cube if source.src == K.SRC_CUBE else None
    w = source.w if source.src == K.SRC_WEIGHTS else None
    # progress: expansions out of the states there are (ompl_field.progress; free unless shown)
    label = "cost-to-go" if reverse and g_other is None else ("heading search" if allowed is not None else "search")
    total = source.rows * source.cols * (nd if allowed is not None else 1)
    count = done if done is not None else (lambda: int(st.counters[2]))
    abits = K.turn_bits(allowed, nd)

    def step() -> int:
        code = chunk_step()
        report(label, min(count(), total - 1) if code == K.RUNNING else total, total)
        return code

    def chunk_step() -> int:
        while True:
            if st.counters[0] + nd > st.heap.shape[0] // st.entry_floats:
                st.grow_heap()
            code = K.search_chunk(cube, w, source.z, source.ci, source.mu_lut, source.pass_lut, source.prm,
                                  source.flg, source.rows, source.cols, mdr, mdc, mux, muy, mstep, sh, mpieces,
                                  mcross, mncross, source.geo, allowed,
                                  goal_id, n_goals, hmode, h_a, h_b, goal[0], goal[1], ht, stop_key, st.keys, st.g,
                                  st.parent, st.heap, st.counters, settled, chunk, start_cell, start_allowed,
                                  single, reverse, st.cover, g_other, meet, seen, abits, st.cal, st.slab,
                                  st.pool)
            if code == K.GROW:
                st.grow_heap()
            elif code == K.GROW_POOL:
                st.grow_pool()
            elif code == K.GROW_STORE:
                st.grow_table()
            else:
                return code

    return step


def _cost_to_go(source: _Source, goals: Sequence[Cell], should_stop: StopFn, chunk: int,
                stop_key: float) -> tuple[Optional[np.ndarray], int]:
    """:func:`relaxed_cost_to_go` on a cost source; with a finite ``stop_key`` the search
    stops there and the table holds ``min(cost-to-go, stop_key)`` (consistent: every cell
    not settled costs more than ``stop_key``)."""
    if _stopped(should_stop):
        return None, 0
    rows, cols = source.rows, source.cols
    n_cells = rows * cols
    st = _Store(n_cells + 1, sorted({r * cols + c for r, c in goals}), track=False)
    no_settled = np.full(1, -1, dtype=np.int64)
    # no goal to settle: runs until every reachable cell is closed (or the stop key)
    step = _runner(source, st, allowed=None, goal_id=None, n_goals=1, hmode=K.H_NONE, h_a=0.0, h_b=0.0,
                   goal=(0, 0), ht=None, stop_key=float(stop_key), settled=no_settled, chunk=chunk, start_cell=-1,
                   start_allowed=np.ones(source.moves, dtype=np.bool_), single=n_cells + 1, reverse=True)
    if _drive(step, should_stop) is None:
        return None, int(st.counters[2])
    expansions = int(st.counters[2])
    table = st.costs(n_cells).reshape(rows, cols)
    del st
    if np.isfinite(stop_key):
        np.minimum(table, stop_key, out=table)
    return table, expansions


#: The cost sources whose one-goal searches over cells run from both ends (measured faster).
BIDIRECTIONAL_SOURCES = frozenset({K.SRC_WEIGHTS, K.SRC_CUBE, K.SRC_FIELD})
_BIDIR_HMODES = (K.H_LINEAR, K.H_EUCLID, K.H_NONE)
#: Whether a one-goal full heading search (no heuristic table) runs from both ends.
BIDIRECTIONAL_HEADINGS = True
# a bidirectional side runs this many expansions (at most) before the other side's turn
BIDIR_CHUNK = 1 << 15
# the same for the heading search, whose turns cost more: each side's frontier is evicted
# from the cache in the other's turn
HEADING_BIDIR_CHUNK = 1 << 18


def _bidirectional(source: _Source, start: Cell, goal: Cell, hmode: int, h_a: float, h_b: float,
                   should_stop: StopFn, chunk: int):
    """One goal over cells, searched from both ends at once (:func:`K.search_chunk`'s
    ``H_BIDIR``): a forward A* from the start and a backward one from the goal, in turns
    of at most :data:`BIDIR_CHUNK` expansions, until the route through the best meeting cell is
    proved least (or one side settles the other's end). Returns what :func:`_search` does."""
    rows, cols = source.rows, source.cols
    n_cells = rows * cols
    (sr, sc), (gr, gc) = start, goal
    start_cell, goal_cell = sr * cols + sc, gr * cols + gc
    if hmode == K.H_NONE:
        h_a = h_b = 0.0  # (the potential is then 0: bidirectional Dijkstra)
    lean = source.lean  # routes read back from the costs (K.descend), no parents
    # (each side reaches a part of the grid, and reads the other's costs only on the pages
    # the other has written: small pages)
    fwd = _Store(n_cells + 1, [n_cells], track=not lean, small_pages=True)
    bwd = _Store(n_cells + 1, [goal_cell], track=not lean, small_pages=True)
    meet = np.array([np.inf, 0.0, -1.0, -1.0, 0.0, 0.0, -1.0, 0.0])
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
    step_f = _runner(source, fwd, goal=goal, settled=settled_f, start_cell=start_cell, single=goal_cell,
                     reverse=False, g_other=bwd.g, **common)
    step_b = _runner(source, bwd, goal=start, settled=settled_b, start_cell=-1, single=start_cell, reverse=True,
                     g_other=fwd.g, **common)
    sides = ((step_f, bwd, (sr, sc)), (step_b, fwd, (gr, gc)))
    code = K.RUNNING
    while code == K.RUNNING:
        for step, other, own_start in sides:
            if _stopped(should_stop):
                return "timeout", np.full(1, np.inf), [None], both()
            meet[K.M_TOP] = other.heap[0] if other.counters[0] > 0 else np.inf
            meet[K.M_OR], meet[K.M_OC] = own_start
            code = step()
            if code != K.RUNNING:
                break

    if settled_f[0] >= 0:
        cost, cells = fwd.value(goal_cell), _route_to(source, fwd, start_cell, ones, goal_cell)
    elif settled_b[0] >= 0:
        cost, cells = bwd.value(start_cell), _route_from(source, bwd, start_cell, goal_cell, ones)
    elif not np.isfinite(meet[K.M_MU]):  # one side ran out of states: the goal cannot be reached
        return "exhausted", np.full(1, np.inf), [None], both()
    else:
        f_state, b_cell = int(meet[K.M_FWD]), int(meet[K.M_BWD])
        cost = fwd.value(f_state) + bwd.value(b_cell)
        head = _route_to(source, fwd, start_cell, ones, f_state)
        tail = _route_from(source, bwd, b_cell, goal_cell, ones)
        cells = None if head is None or tail is None else np.concatenate([head, tail[1:]])
    if cells is None:  # (flat zero-cost ground can defeat K.descend) search again, keeping parents
        keep = source._replace(parents=True)
        return _bidirectional(keep, start, goal, hmode, h_a, h_b, should_stop, chunk)
    heads = _headings_of(cells, cols, source.moves, source.runs)
    return "done", np.array([cost]), [(cells // cols, cells % cols, heads)], both()


def _calendar_width(source: _Source, h_a: float) -> float:
    """The full heading search's first bucket width: about 1/256 of the cheapest move (it adapts)."""
    width = h_a * float(source.prm[K.P_CELL]) / 256.0
    return width if width > 0.0 else 1.0


def _least_key(st: _Store) -> float:
    """A lower bound of the keys queued in a full heading search's store (``inf``: none):
    its heap's least key, or with the heap empty the start of the calendar's current
    bucket (every key queued lies in a later bucket)."""
    if st.counters[0] > 0:
        return float(st.heap[0])
    assert st.cal is not None
    if st.cal[Q.C_CNT] == 0:
        return np.inf
    inv = float(st.cal[Q.C_INV:Q.C_INV + 1].view(np.float64)[0])
    return max(0.0, float(st.cal[Q.C_CUR]) / inv)


def _two_heading_stores_fit(n_cells: int, nd: int) -> bool:
    """Whether the two stores of :func:`_bidirectional_headings` fit in the memory available
    (each as large as the one-way search's, :func:`ompl_field.memory.full_heading_store_bytes`,
    though each side writes to a part of it only); else the search runs one way."""
    return 2 * M.full_heading_store_bytes(n_cells, nd) <= M.available_memory_bytes()


def _bidirectional_headings(source: _Source, start: Cell, goal: Cell, allowed: np.ndarray, hmode: int, h_a: float,
                            h_b: float, start_allowed: np.ndarray, should_stop: StopFn, chunk: int):
    """One goal over (cell, heading) states with no heuristic table (the full heading
    search), searched from both ends at once, as :func:`_bidirectional` searches cells: a
    forward search from the start, and one on the reversed lattice from the goal (its
    state (q, k) reached by the reversed move k: the route leaves q in heading
    ``k + nd / 2``; its turn table ``allowed[b + nd/2, a + nd/2]`` for ``[a, b]``), each
    with the ``cover`` mask and the calendar queue of the one-way search, in turns of at
    most :data:`HEADING_BIDIR_CHUNK` expansions. A forward state (q, k) and a backward one (q, a)
    join into a route when ``allowed[k, a + nd / 2]``; every pair is checked when the later
    of the two is reached (the kernel's ``M_XC``, ``M_XB``: the other side's start cell and
    the moves its start allows, a route's end). Returns what :func:`_search` does; None
    when the route could not be read back from the costs (the caller then runs the one-way
    search)."""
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
    width = _calendar_width(source, h_a)
    # (small pages: np.zeros's 2 MiB huge pages made the same search take 0.49-1.44 s, median
    # 0.73, as the kernel compacted memory to find them; in small pages 0.50-1.08, median 0.53)
    fwd = _Store(n_states, [x_state], track=False, cover_cells=n_cells, calendar=width, small_pages=True)
    bwd = _Store(n_states, [x_state], track=False, cover_cells=n_cells, calendar=width, small_pages=True)
    meet = np.array([np.inf, 0.0, -1.0, -1.0, 0.0, 0.0, -1.0, 0.0])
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
    step_f = _runner(source, fwd, allowed=allowed, goal=goal, settled=settled_f, start_cell=start_cell,
                     start_allowed=start_allowed, single=goal_cell, reverse=False, g_other=bwd.g, **common)
    step_b = _runner(source, bwd, allowed=allowed_rev, goal=start, settled=settled_b, start_cell=goal_cell,
                     start_allowed=ones, single=-1, reverse=True, g_other=fwd.g, **common)
    # (own start cell; the other side's start cell and the moves its start allows, in the
    # own side's headings: the backward side's start allows every move; the forward side's,
    # reversed, are start_allowed)
    sides = ((step_f, bwd, (sr, sc), goal_cell, (1 << nd) - 1), (step_b, fwd, (gr, gc), start_cell, bits_f))
    code = K.RUNNING
    while code == K.RUNNING:
        for step, other, own_start, x_cell, x_bits in sides:
            if _stopped(should_stop):
                return "timeout", np.full(1, np.inf), [None], both()
            meet[K.M_TOP] = _least_key(other)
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
    head = _route_headings(source, fwd, allowed, start_cell, start_allowed, f_state)
    tail = _route_headings(source, bwd, allowed_rev, goal_cell, ones, b_state, backward=True)
    if head is None or tail is None:
        return None
    # the route: the start, the forward states, then the backward states' cells from the
    # meeting cell's on towards the goal, each entered in the reverse of its reversed move
    sh = nd.bit_length() - 1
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


def _search(source: _Source, start: Cell, hmode: int, h_a: float, h_b: float, start_allowed: np.ndarray,
            should_stop: StopFn, chunk: int, allowed: Optional[np.ndarray], goals: Sequence[Cell],
            htab: Optional[np.ndarray] = None):
    """One kernel search over cells (``allowed`` None) or (cell, heading) states;
    ``htab`` (rows, cols): a per-cell heuristic (replaces ``hmode``; the states are then
    kept in a sparse table, as such a search reaches few)."""
    rows, cols = source.rows, source.cols
    n_cells = rows * cols
    heading = allowed is not None
    nd = source.moves
    sr, sc = start
    start_cell = sr * cols + sc
    uniq: dict = {}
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

    if (single >= 0 and not heading and htab is None and hmode in _BIDIR_HMODES and bool(start_allowed.all())
            and source.src in BIDIRECTIONAL_SOURCES):
        status, c1, p1, expansions = _bidirectional(source, start, goals[0], hmode, h_a, h_b, should_stop, chunk)
        return status, np.full(len(goals), c1[0]), [p1[0]] * len(goals), expansions
    if (single >= 0 and heading and htab is None and hmode in _BIDIR_HMODES and source.lean and BIDIRECTIONAL_HEADINGS
            and source.src in BIDIRECTIONAL_SOURCES and _two_heading_stores_fit(n_cells, nd)):
        assert allowed is not None
        res = _bidirectional_headings(source, start, goals[0], allowed, hmode, h_a, h_b, start_allowed, should_stop,
                                      chunk)
        if res is not None:
            status, c1, p1, expansions = res
            return status, np.full(len(goals), c1[0]), [p1[0]] * len(goals), expansions
    n_states = n_cells * nd + 1 if heading else n_cells + 1
    ht = None
    if htab is not None:
        hmode, ht = K.H_TABLE, np.ascontiguousarray(htab, dtype=np.float64)
    status = "done"
    expansions = 0
    if n_goals > 0 and _stopped(should_stop):
        status = "timeout"  # before the arrays are set up
    elif n_goals > 0:
        start_state = n_cells * nd if heading else n_cells
        # a search on the field or a weight grid keeps no parents: the route is read back
        # from the costs (K.descend, K.descend_headings; not from a sparse table's), 4 B
        # per state less
        lean = source.lean and (not heading or htab is None)
        # the full heading search's mask of moves taken (the paper's heuristic depends on the move)
        full = heading and htab is None and hmode != K.H_PAPER
        calendar = _calendar_width(source, h_a) if full else 0.0  # its queue: a calendar queue
        st = _Store(n_states, [start_state], sparse=heading and htab is not None, track=not lean,
                    cover_cells=n_cells if full else 0, calendar=calendar)
        step = _runner(source, st, allowed=allowed, goal_id=goal_id, n_goals=n_goals, hmode=hmode, h_a=h_a, h_b=h_b,
                       goal=goals[0], ht=ht, stop_key=np.inf, settled=settled, chunk=chunk, start_cell=start_cell,
                       start_allowed=start_allowed, single=single, reverse=False)
        code = _drive(step, should_stop)
        status = "done" if code == K.DONE else "exhausted" if code == K.EXHAUSTED else "timeout"
        expansions = int(st.counters[2])
        for gg, i in uniq.items():
            s_ = int(settled[i])
            if s_ < 0:
                continue
            if heading:
                assert allowed is not None
                states = _route_headings(source, st, allowed, start_cell, start_allowed, s_)
                cells = None if states is None else np.concatenate([[start_cell], states // nd])
            else:
                cells = _route_to(source, st, start_cell, start_allowed, s_)
            if cells is None:  # (zero-cost ground can defeat reading it back) search again, keeping parents
                keep = source._replace(parents=True)
                return _search(keep, start, hmode, h_a, h_b, start_allowed, should_stop, chunk, allowed, goals, htab)
            if heading:
                assert states is not None
                heads = (states % nd).astype(np.int64)
                heads = np.concatenate([[heads[0] if len(heads) else 0], heads])
            else:
                heads = _headings_of(cells, cols, nd, source.runs)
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


def _headings_of(cells: np.ndarray, cols: int, nd: int = 8, runs: tuple = ()) -> np.ndarray:
    """Arrival heading of each cell of a path (the first takes the first move's heading;
    ``runs``: the moves are the bend primitives')."""
    if len(cells) < 2:
        return np.zeros(len(cells), dtype=np.int64)
    r, c = cells // cols, cells % cols
    dr, dc = np.diff(r), np.diff(c)
    reach, table = _offset_moves(nd, runs)
    side = 2 * reach + 1
    ok = (np.abs(dr) <= reach) & (np.abs(dc) <= reach)
    h = np.full(len(dr), -1, dtype=np.int64)
    h[ok] = table[(dr[ok] + reach) * side + dc[ok] + reach]
    if (h < 0).any():
        i = int(np.flatnonzero(h < 0)[0])
        raise ValueError(f"({dr[i]}, {dc[i]}) is not a move of the {nd}-move set")
    return np.concatenate([[h[0]], h])


@functools.lru_cache(maxsize=None)
def _offset_moves(nd: int, runs: tuple = ()) -> tuple[int, np.ndarray]:
    """``(reach, table)``: the move index of each offset (dr, dc) within ``reach`` cells at
    ``table[(dr + reach) * (2 reach + 1) + dc + reach]``, -1 for none (where a primitive's
    run is one cell, its offset is the single step's: the single step's index)."""
    mdr, mdc = move_set(nd)[:2] if not runs else primitive_set(*runs)[:2]
    reach = int(max(np.abs(mdr).max(), np.abs(mdc).max()))
    side = 2 * reach + 1
    table = np.full(side * side, -1, dtype=np.int64)
    idx = (np.asarray(mdr) + reach) * side + np.asarray(mdc) + reach
    table[idx[::-1]] = np.arange(nd)[::-1]  # (the last write wins: the lowest index)
    table.flags.writeable = False  # (shared by every call)
    return reach, table


# ---------------------------------------------------------------- sweeps (cost surfaces)

@dataclass
class Sweep:
    """A search from one cell to every cell it reaches, or from every cell to it
    (``reverse``), with no goal (:func:`field_sweep`): the kernel's state costs kept in
    its stored form, read as per-cell costs (:meth:`cell_costs`) and routes
    (:meth:`route`) without searching again. ``moves`` is the search's move count (the
    16 bend primitives when ``runs``), ``allowed`` its turn table (reversed with
    ``reverse``; None: a search over cells, forward only)."""

    source: _Source
    store: _Store
    allowed: Optional[np.ndarray]
    cell: int
    start_allowed: np.ndarray
    reverse: bool
    depart_ok: Optional[np.ndarray]  # reverse: (n_cells, moves) the first moves each cell's stance allows
    status: str
    expansions: int
    seconds: float

    @property
    def moves(self) -> int:
        return self.source.moves

    def _bits(self, lo: int, hi: int) -> np.ndarray:
        nd = self.moves if self.allowed is not None else 1
        g = self.store.g[lo * nd:hi * nd]
        v = np.abs((g ^ K.INF_BITS).view(np.float64))
        return v.reshape(hi - lo, nd)

    def cell_costs(self, block: int = 1 << 20, consume: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """``(cost, state)``: per cell (flat), the least cost over its states (``inf``: not
        reached) and the best state's move index (the arrival move; with ``reverse`` the
        first move out of the cell; -1 where not reached or at the sweep's own cell).
        ``consume``: a sweep over cells decodes its costs in place and drops its parents
        (no copy; :meth:`route` cannot be used after)."""
        n_cells = self.source.rows * self.source.cols
        half = self.moves // 2
        arg = np.full(n_cells, -1, dtype=np.int16)
        if consume and self.allowed is None:
            cost = self.store.costs(n_cells)  # (in place: the store's costs are used up)
        else:
            cost = np.full(n_cells, np.inf)
        reach, table = _offset_moves(self.moves, self.source.runs)
        cols = self.source.cols
        for lo in range(0, n_cells, block):
            hi = min(n_cells, lo + block)
            if self.allowed is None:  # cells: the arrival move from the parent (kept: parent + 1)
                assert self.store.parent is not None
                if consume:
                    c = cost[lo:hi]
                else:
                    c = np.abs((self.store.g[lo:hi] ^ K.INF_BITS).view(np.float64))
                    cost[lo:hi] = c
                par = self.store.parent[lo:hi].astype(np.int64) - 1
                par[par == n_cells] = self.cell
                q = np.arange(lo, hi)
                idx = (q // cols - par // cols + reach) * (2 * reach + 1) + (q % cols - par % cols + reach)
                np.clip(idx, 0, table.shape[0] - 1, out=idx)
                arg[lo:hi] = np.where(np.isfinite(c) & (par >= 0), table[idx], -1)
                continue
            v = self._bits(lo, hi)
            if self.reverse:
                assert self.depart_ok is not None
                dep = np.roll(self.depart_ok[lo:hi], -half, axis=1)  # state a leaves in a + half
                v = np.where(dep, v, np.inf)
            a = np.argmin(v, axis=1)
            c = v[np.arange(hi - lo), a]
            cost[lo:hi] = c
            ok = np.isfinite(c)
            arg[lo:hi] = np.where(ok, (a + half) % self.moves if self.reverse else a, -1)
        cost[self.cell] = 0.0
        arg[self.cell] = -1
        if consume and self.allowed is None:
            self.store.parent = None
        return cost, arg

    def route(self, cell: int) -> Optional[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """The least-cost route between the sweep's cell and ``cell`` (from it, or with
        ``reverse`` to it): ``(rows, cols, headings)`` with 8-move headings for the bend
        primitives, as :func:`field_search` gives routes; None where ``cell`` is not reached."""
        src = self.source
        cols, nd = src.cols, src.moves
        n_cells = src.rows * cols
        if cell == self.cell:
            r, c = divmod(cell, cols)
            return np.array([r]), np.array([c]), np.array([0])
        if self.allowed is None:
            if not np.isfinite(self.store.value(cell)):
                return None
            cells = _route_to(src, self.store, self.cell, self.start_allowed, cell)
            if cells is None:
                return None
            heads = _headings_of(cells, cols, nd, src.runs)
        else:
            v = self._bits(cell, cell + 1)[0]
            if self.reverse:
                assert self.depart_ok is not None
                v = np.where(np.roll(self.depart_ok[cell], -(nd // 2)), v, np.inf)
            a = int(np.argmin(v))
            if not np.isfinite(v[a]):
                return None
            states = _route_headings(src, self.store, self.allowed, self.cell, self.start_allowed, cell * nd + a,
                                     backward=self.reverse)
            if states is None:
                return None
            sh = nd.bit_length() - 1
            if self.reverse:  # from the cell towards the sweep's: each state entered by its reversed move
                tk = [int(s) % nd for s in states]
                tc = [int(s) >> sh for s in states]
                cl, hl = [cell], []
                for i in range(len(states) - 1, -1, -1):
                    cl.append(tc[i - 1] if i > 0 else self.cell)
                    hl.append((tk[i] + nd // 2) % nd)
                cells = np.array(cl, dtype=np.int64)
                heads = np.array([hl[0]] + hl, dtype=np.int64)
            else:
                cells = np.concatenate([[self.cell], states >> sh]).astype(np.int64)
                hk = (states % nd).astype(np.int64)
                heads = np.concatenate([[hk[0]], hk])
        rows_, cols_ = cells // cols, cells % cols
        if src.runs:
            return expand_primitive_path(rows_, cols_, heads, src.runs)
        return rows_, cols_, heads


def field_sweep(physics: Physics, cell: Cell, *, objective: str = "energy", constraints: bool = True,
                turning: bool = True, table: Optional[np.ndarray] = None, path_width: float = 6.0, moves: int = 8,
                reverse: bool = False, budget: float = np.inf, should_stop: StopFn = None,
                chunk: int = 1 << 20) -> Sweep:
    """The least cost from ``cell`` to every cell (``reverse``: from every cell to ``cell``)
    on the lattice of :func:`field_search` (the same moves, costs, slope and turning rules,
    the bend primitives where it uses them), by one Dijkstra of the search kernel over
    (cell, heading) states (over cells when ``turning`` is False and not ``reverse``) with
    no goal, stopped once every state left costs more than ``budget``. A state's stored
    cost is final once reached (:func:`K.search_chunk`), so the costs up to ``budget``
    are exact. ``status``: ``"done"`` (the budget reached), ``"exhausted"`` (every
    reachable state) or ``"timeout"`` (``should_stop``)."""
    t0 = time.perf_counter()
    if moves not in MOVE_SETS:
        raise ValueError(f"moves must be one of {', '.join(map(str, MOVE_SETS))}, got {moves!r}")
    f = physics.field
    rows, cols = f.shape
    r0, c0 = _cell(cell)
    if not (0 <= r0 < rows and 0 <= c0 < cols):
        raise ValueError(f"cell ({r0}, {c0}) is outside the {rows}x{cols} grid")
    source = _field_source(physics, objective, constraints, moves)
    r_min = physics.vehicle.min_turning_radius_m
    nd = moves
    start_allowed = physics.start_headings((r0, c0), moves) if constraints else np.ones(moves, dtype=np.bool_)
    allowed: Optional[np.ndarray] = None
    depart = None
    if turning and table is None and uses_primitives(r_min, f.cell_size, moves):
        runs = bend_runs(r_min, f.cell_size)
        source = source._replace(moves=PRIMITIVE_MOVES, runs=tuple(runs))
        allowed = primitive_turn_table()
        nd = PRIMITIVE_MOVES
        start_allowed = primitive_start_allowed(physics.start_headings((r0, c0), 8) if constraints
                                                else np.ones(8, dtype=np.bool_))
        if reverse:
            d8 = (physics.start_headings_grid(8) if constraints else np.ones((rows, cols, 8), dtype=np.bool_))
            depart = np.zeros((rows * cols, nd), dtype=np.bool_)
            depart[:, 0::2] = d8.reshape(-1, 8)
    elif turning:
        allowed = table if table is not None else physics.vehicle.allowed_turns(f.cell_size, path_width, moves=moves)
    elif reverse:
        allowed = np.ones((moves, moves), dtype=np.bool_)  # (the first move's stance is read per cell)
    if reverse and depart is None:
        depart = (physics.start_headings_grid(moves).reshape(-1, moves) if constraints
                  else np.ones((rows * cols, moves), dtype=np.bool_))
    n_cells = rows * cols
    heading = allowed is not None
    if heading:
        allowed = np.ascontiguousarray(allowed, dtype=np.bool_)
        if reverse:
            turn = (np.arange(nd) + nd // 2) % nd
            allowed = np.ascontiguousarray(allowed[np.ix_(turn, turn)].T)
    if not heading:  # over cells: parents kept (the routes and the directions come from them)
        source = source._replace(parents=True)
    n_states = n_cells * nd + 1 if heading else n_cells + 1
    seed = n_cells * nd if heading else n_cells
    # the cover mask and the calendar queue of the full heading search (forward only: they
    # skip states whose moves cheaper states of the cell cover, which a reverse sweep's
    # per-cell first-move rule may need)
    full = heading and not reverse
    st = _Store(n_states, [seed], track=not heading, cover_cells=n_cells if full else 0,
                calendar=_calendar_width(source, physics.heuristic_params(objective)[0]) if full else 0.0)
    step = _runner(source, st, allowed=allowed, goal_id=None, n_goals=1, hmode=K.H_NONE, h_a=0.0, h_b=0.0,
                   goal=(0, 0), ht=None, stop_key=float(budget), settled=np.full(1, -1, dtype=np.int64),
                   chunk=int(chunk), start_cell=r0 * cols + c0,
                   start_allowed=np.ones(nd, dtype=np.bool_) if reverse else start_allowed, single=-1,
                   reverse=reverse)
    code = None if _stopped(should_stop) else _drive(step, should_stop)
    status = "timeout" if code is None else "done" if code == K.DONE else "exhausted"
    return Sweep(source, st, allowed, r0 * cols + c0, np.ones(nd, dtype=np.bool_) if reverse else start_allowed,
                 reverse, depart, status, int(st.counters[2]), time.perf_counter() - t0)


def grid_sweep(weights: np.ndarray, cell: Cell, *, cell_size: float = 1.0, budget: float = np.inf,
               should_stop: StopFn = None, chunk: int = 1 << 20) -> tuple[np.ndarray, int]:
    """The least cost from ``cell`` to every cell of an isotropic weight grid (the model of
    :func:`grid_search`: a move costs ``(w_p + w_q) / 2 * length``, 8-connected, ``inf``
    weights impassable), by one Dijkstra of the search kernel with no goal, stopped once
    every cell left costs more than ``budget``. Returns ``(costs, expansions)``, costs a
    (rows, cols) float64 array (``inf``: not reached, or over the budget)."""
    w = np.asarray(weights)
    w = np.ascontiguousarray(w, dtype=np.float32 if w.dtype == np.float32 else np.float64)
    if w.ndim != 2:
        raise ValueError(f"weights must be a 2-D array, got shape {w.shape}")
    rows, cols = w.shape
    r0, c0 = _cell(cell)
    if not (0 <= r0 < rows and 0 <= c0 < cols):
        raise ValueError(f"cell ({r0}, {c0}) is outside the {rows}x{cols} grid")
    src = _Source(K.SRC_WEIGHTS, _D3F, _D2F, _D2U, _D1F, _D1B, w, _prm(float(cell_size)), _D1I, rows, cols)
    n_cells = rows * cols
    st = _Store(n_cells + 1, [n_cells], track=False)
    step = _runner(src, st, allowed=None, goal_id=None, n_goals=1, hmode=K.H_NONE, h_a=0.0, h_b=0.0, goal=(0, 0),
                   ht=None, stop_key=float(budget), settled=np.full(1, -1, dtype=np.int64), chunk=int(chunk),
                   start_cell=r0 * cols + c0, start_allowed=np.ones(8, dtype=np.bool_), single=-1, reverse=False)
    if _stopped(should_stop) or _drive(step, should_stop) is None:
        raise InterruptedError("the sweep was stopped")
    expansions = int(st.counters[2])
    out = st.costs(n_cells).reshape(rows, cols)
    out[r0, c0] = 0.0
    if np.isfinite(budget):
        out[out > budget] = np.inf
    return out, expansions
