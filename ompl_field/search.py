"""Lattice search over (cell, arrival heading): the public entries.

:func:`field_search` is the entry for one vehicle on one field (the planner and the tours
use it): it gathers the cost source (the field's arrays, or a stored lattice), the turn
table and the start headings from a :class:`ompl_field.Physics` and runs the search.
:func:`lattice_search` works on a stored cube of move costs, :func:`grid_search` on an
isotropic weight grid, :func:`relaxed_cost_to_go` gives the cost-to-go table.

The layers below: :mod:`ompl_field.search_strategy` (which searches answer a query),
:mod:`ompl_field.search_core` (one search to its end), :mod:`ompl_field.search_bidir`
(from both ends), :mod:`ompl_field.search_routes` (read-back),
:mod:`ompl_field.search_driver` (the kernel in chunks), :mod:`ompl_field.search_store`
and :mod:`ompl_field.search_sources`; the compiled kernels under them. Headings and move
offsets are those of :mod:`ompl_field.lattice` and :mod:`ompl_field.move_sets`.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any, Optional, Sequence

import numpy as np

from ._kernel_records import SRC_CUBE
from .move_sets import MOVE_SET_SIZES, PAPER_MOVES, check_moves
from .search_core import cost_to_go
from .search_driver import StopFn, stopped
from .search_result import Cell, SearchResult, timed_out
from .search_sources import (NO_ELEVATION, Source, cube_source, field_source, primitive_cube, turning_moves,
                             weights_source)
from .labelled_moves import LabelledMoves
from .search_strategy import COST_TO_GO_SLACK, HEURISTICS, as_cell, plan_search
from .turning import (expand_primitive_path, primitive_headings, primitive_moves, primitive_route,
                      primitive_start_allowed, primitive_turn_table)

if TYPE_CHECKING:
    from .physics import Physics

__all__ = ["SearchResult", "lattice_search", "field_search", "grid_search", "relaxed_cost_to_go",
           "HEURISTICS", "COST_TO_GO_SLACK"]

def field_search(physics: Physics, start: Cell, goals: Sequence[Cell], *, objective: str = "energy",
                 constraints: bool = True, turning: bool = True, table: Optional[np.ndarray] = None,
                 path_width: float = 6.0, heuristic: str = "admissible", should_stop: StopFn = None,
                 chunk: int = 200_000, relax: bool = True, reuse_lattice: bool = True,
                 costs: str = "field", moves: int = PAPER_MOVES,
                 first_moves: Optional[np.ndarray] = None) -> SearchResult:
    """Least-cost lattice routes of ``physics.vehicle`` on ``physics.field`` from the cell
    ``start`` to every cell of ``goals`` (``(row, col)`` each).

    Parameters
    ----------
    objective : the move costs, :meth:`Physics.lattice` under this objective.
    constraints : apply the slope limits (to the moves and to the first move's stance at
        the start, :meth:`Physics.start_headings`); False avoids only impassable cells.
    turning : search over (cell, arrival heading) with the turn ``table`` (default: the
        vehicle's, :meth:`Vehicle.allowed_turns` at the field's cell size and
        ``path_width``; the turning model's bend primitives of the move set's headings on
        fine cells, :mod:`ompl_field.turning`, and on 8 moves the run counters where
        they bind, :mod:`ompl_field.run_counters`); False searches cells only.
    costs : ``"field"`` (default): the kernel computes each move's cost when it relaxes
        it, from the field's arrays, with the compiled physics every other component
        calls (nothing stored per move); ``"lattice"``: from the stored move costs of
        :meth:`Physics.lattice` (built once, 64 B per cell; pays when many searches run
        on one field).
    reuse_lattice : with ``costs="lattice"``, take the lattice from the caches of
        :meth:`Physics.lattice` (False: build it afresh and keep nothing).
    moves : the move set, a size of :data:`ompl_field.move_sets.MOVE_SETS` (8: the
        paper's; 16 with the knight moves of the 5x5 neighbourhood; 32 the 7x7's); a long
        move costs the continuous segment physics of its motion
        (:mod:`ompl_field._segment_kernel`; with ``costs="lattice"`` stored,
        :meth:`Physics.move_lattice`) and needs every cell it crosses passable; the turn
        table is :meth:`Vehicle.allowed_turns` for that set, or on fine cells the set's
        bend primitives (:func:`ompl_field.turning.primitive_runs`).
    heuristic, should_stop, chunk, relax : as for :func:`lattice_search`; ``should_stop``
        is also called between the blocks of a lattice build.
    first_moves : (moves,) bool, the headings the first move may take besides the start's
        stance (a route continued from an arrival heading: the turn table's row); on the
        bend primitives (moves,) the headings of the first single move; on the run counters
        (8,) headings (each in its free label) or the labelled moves themselves (their
        turn table's row after the arrival move; searched without the relaxation).

    Returns the :class:`SearchResult` of :func:`lattice_search`, with
    ``extra["lattice_built"]`` and ``extra["lattice_s"]`` (whether this call built the
    lattice, and the seconds it took to get it; False and the time to gather the field's
    arrays with ``costs="field"``); when ``should_stop`` stopped the build,
    status ``"timeout"`` and ``extra["stopped_in"] == "lattice"``.
    """
    if costs not in ("field", "lattice"):
        raise ValueError(f"costs must be 'field' or 'lattice', got {costs!r}")
    check_moves(moves)
    f = physics.field
    built: list[bool] = []
    t0 = time.perf_counter()
    if moves != PAPER_MOVES and costs == "lattice":  # (the larger sets' stored lattice: Physics.move_lattice)
        if stopped(should_stop):
            return timed_out(len(goals), time.perf_counter() - t0, 0, dict(stopped_in="lattice", costs="lattice"))
        cm = physics.move_lattice(moves, objective, constraints)
        built.append(True)
        source = cube_source(cm, f.z_filled, f.cell_size)
        h_a, h_b = physics.heuristic_params(objective)
    elif costs == "lattice":
        def build_stop() -> bool:  # called only while a lattice is being built
            built.append(True)
            return stopped(should_stop)

        lat = physics.lattice(objective, constraints, should_stop=build_stop, cache=reuse_lattice)
        if lat is None:
            info0: dict[str, Any] = dict(lattice_built=True, lattice_s=time.perf_counter() - t0, costs=costs)
            return timed_out(len(goals), info0["lattice_s"], 0, dict(info0, stopped_in="lattice"))
        source = cube_source(np.ascontiguousarray(lat.cost.transpose(1, 2, 0)), f.z_filled, f.cell_size)
        h_a, h_b = lat.h_a, lat.h_b
    else:
        source = field_source(physics, objective, constraints, moves)
        h_a, h_b = physics.heuristic_params(objective)
    info: dict[str, Any] = dict(lattice_built=bool(built), lattice_s=time.perf_counter() - t0, costs=costs)
    tm = turning_moves(physics, moves, turning, table, path_width)
    if tm.runs:
        return _primitive_search(source, start, goals, tuple(tm.runs), heuristic=heuristic, h_a=h_a,
                                 h_b=h_b, start_headings=_first(physics, start, moves, constraints, first_moves),
                                 should_stop=should_stop, chunk=chunk, relax=relax, info=info)
    if tm.labels is not None:
        labels_first = first_moves is not None and len(first_moves) != PAPER_MOVES
        if labels_first:
            assert first_moves is not None
            if len(first_moves) != tm.labels.n_moves:
                raise ValueError(f"first_moves must have {PAPER_MOVES} headings or the run counters' "
                                 f"{tm.labels.n_moves} moves, got {len(first_moves)}")
        return _labelled_search(source, start, goals, tm.labels, heuristic=heuristic, h_a=h_a, h_b=h_b,
                                start_headings=_first(physics, start, PAPER_MOVES, constraints,
                                                      None if labels_first else first_moves),
                                first_labels=np.asarray(first_moves, dtype=np.bool_) if labels_first else None,
                                should_stop=should_stop, chunk=chunk, relax=relax and not labels_first, info=info)
    res = plan_search(source, start, goals, allowed=tm.allowed, heuristic=heuristic, h_a=h_a, h_b=h_b,
                      start_allowed=_first(physics, start, moves, constraints, first_moves),
                      should_stop=should_stop, chunk=chunk, relax=relax, t0=time.perf_counter())
    res.extra.update(info)
    return res


def _first(physics: Physics, start: Cell, moves: int, constraints: bool,
           first_moves: Optional[np.ndarray]) -> Optional[np.ndarray]:
    """The (moves,) headings the first move may take: the start's stance (with
    ``constraints``) and ``first_moves`` (None: any)."""
    first = physics.start_headings(start, moves) if constraints else None
    if first_moves is not None:
        fm = np.asarray(first_moves, dtype=np.bool_)
        first = fm.copy() if first is None else fm & first
    return first


def _primitive_search(source: Source, start: Cell, goals: Sequence[Cell], runs: tuple[int, ...], *, heuristic: str,
                      h_a: float, h_b: float, start_headings: Optional[np.ndarray], should_stop: StopFn, chunk: int,
                      relax: bool, info: dict[str, Any]) -> SearchResult:
    """:func:`field_search` on the bend primitives (:mod:`ompl_field.turning`) of an N-move
    source (N = 8, 16 or 32): the search over (cell, arrival primitive) with their turn
    table, the routes given back single move by single move with N-move headings
    (``extra["primitives"]`` the runs)."""
    nh = primitive_headings(runs)
    single = source
    if source.kind == SRC_CUBE:  # a run costs its single moves' stored costs, summed
        z = source.z
        source = cube_source(primitive_cube(source.cost.cube, runs), None if z is NO_ELEVATION else z,
                             source.cell_size)
    source = source._replace(moves=primitive_moves(runs), runs=tuple(runs))
    ones = np.ones(nh, dtype=np.bool_)
    # the relaxation runs on the single steps alone (a run costs its steps), its route kept
    # where its bends have their runs (primitive_route)
    res = plan_search(source, start, goals, allowed=primitive_turn_table(nh), heuristic=heuristic, h_a=h_a,
                      h_b=h_b, start_allowed=primitive_start_allowed(ones if start_headings is None
                                                                     else start_headings),
                      should_stop=should_stop, chunk=chunk, relax=relax, t0=time.perf_counter(),
                      relaxed=(single, lambda p: primitive_route(p, runs)))
    res.paths = [None if p is None else expand_primitive_path(p[0], p[1], p[2], runs) for p in res.paths]
    res.extra.update(info, primitives=tuple(runs))
    return res


def _labelled_search(source: Source, start: Cell, goals: Sequence[Cell], labelled: LabelledMoves, *,
                     heuristic: str, h_a: float, h_b: float, start_headings: Optional[np.ndarray],
                     should_stop: StopFn, chunk: int, relax: bool, info: dict[str, Any],
                     first_labels: Optional[np.ndarray] = None) -> SearchResult:
    """:func:`field_search` on a labelled move set (:mod:`ompl_field.labelled_moves`) of an
    8-move source: the search over (cell, arrival move) with its turn table, relaxed on the
    8 single steps (its moves cost theirs), the routes given back with 8-move headings.
    ``first_labels`` (n_moves,): the labelled moves the first move may be (a route
    continued from an arrival move: the turn table's row; the start's stance still
    applies), instead of each heading's free label."""
    single = source
    if source.kind == SRC_CUBE:
        z = source.z
        source = cube_source(labelled.cube(source.cost.cube), None if z is NO_ELEVATION else z, source.cell_size)
    source = source._replace(moves=labelled.n_moves, labels=labelled)
    stance = np.ones(PAPER_MOVES, dtype=np.bool_) if start_headings is None else start_headings
    first = (labelled.start_allowed(stance) if first_labels is None
             else first_labels & np.asarray(stance, dtype=np.bool_)[labelled.heading])
    res = plan_search(source, start, goals, allowed=labelled.turn_table, heuristic=heuristic, h_a=h_a,
                      h_b=h_b, start_allowed=first,
                      should_stop=should_stop, chunk=chunk, relax=relax, t0=time.perf_counter(),
                      relaxed=(single, labelled.from_single))
    res.paths = [None if p is None else labelled.expand(p) for p in res.paths]
    res.extra.update(info, **labelled.info)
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
    cost : (n, rows, cols) float64 array of move costs, ``inf`` = not allowed (cheapest
        when it is a view of a cell-major (rows, cols, n) array, as Physics.lattice builds);
        n a size of :data:`ompl_field.move_sets.MOVE_SETS` (8: the paper's).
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
        solve the relaxation without headings (:mod:`ompl_field.search_strategy`). The
        costs are those of the full search; among equal-cost routes another may be
        returned.
    """
    t0 = time.perf_counter()
    cost = np.asarray(cost)
    if cost.ndim != 3 or cost.shape[0] not in MOVE_SET_SIZES:
        raise ValueError(f"cost must have shape (n, rows, cols) with n in {MOVE_SET_SIZES}, got {cost.shape}")
    # the kernel reads cell-major (rows, cols, n); free when cost is a view of such an
    # array (as Physics.lattice builds it), one copy otherwise
    cm = np.ascontiguousarray(cost.transpose(1, 2, 0), dtype=np.float64)
    zz = None if z is None else np.ascontiguousarray(z)
    if z is None:
        h_b = 0.0
    return plan_search(cube_source(cm, zz, float(cell_size)), start, goals, allowed=allowed,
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
    lo = float(np.min(w, initial=np.inf, where=~np.isnan(w)))  # (no copy of the grid)
    if lo < 0:
        raise ValueError("weights must not be negative")
    h_a = lo if np.isfinite(lo) else 0.0
    return plan_search(weights_source(w, float(cell_size)), start, goals, allowed=None, heuristic=heuristic,
                       h_a=h_a, h_b=0.0, start_allowed=None, should_stop=should_stop, chunk=chunk, relax=False,
                       t0=time.perf_counter())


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
    if cost.ndim != 3 or cost.shape[0] != PAPER_MOVES:
        raise ValueError(f"cost must have shape (8, rows, cols), got {cost.shape}")
    cm = np.ascontiguousarray(cost.transpose(1, 2, 0), dtype=np.float64)
    return cost_to_go(cube_source(cm, None, 1.0), [as_cell(g) for g in goals], should_stop, int(chunk), np.inf)

