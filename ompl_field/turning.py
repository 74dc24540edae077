"""The turning model at every cell size: bend primitives, the regime rule, fillet radii.

A vehicle of minimum turning radius ``r`` can drive a polyline whose corners turn by
``phi_i`` iff arcs of radius ``r`` tangent to both segments of every corner (fillets) fit:
the fillet of corner i takes ``r * tan(phi_i / 2)`` of each of its two segments, so a
segment between corners i and j must be at least ``r * (tan(phi_i / 2) + tan(phi_j / 2))``
long. The start and the goal are free ends: the vehicle orients itself where it stands
and may arrive in any heading, so the first and the last segment bound nothing (a vehicle
leaving the start on an arc through it, tangent to the second segment, touches that
segment no further from the corner than the fillet would; the goal is the same curve
driven the other way). :func:`fillet_radii` gives, per corner, the largest radius with
which the polyline can be driven so; :func:`tightest_turn_m` their least. 180 degree
corners have radius 0.

On the 8-heading lattice a bend is 45 degrees, and two bends need a straight run of
``BEND_RUN_FACTOR * r = 2 r tan(22.5 deg) ~ 0.83 r`` between them (:func:`bend_runs`: that
many cells, ``n_s`` straight and ``n_d`` diagonal). On cells finer than the paper's (under
:data:`RING_RULE_MIN_CELL_M`), or where a run is longer than one cell, bends on successive
cells would compound into turns the vehicle cannot make, and the search runs on *bend
primitives* (:func:`uses_primitives`): from a state (cell, heading
h), a single step straight on in h, or a bend to ``h' = h +- 45 deg`` followed by a run of
``n(h')`` cells in h', arriving in (cell + n(h') d(h'), h'). Every state then has at least
a run behind it (or is on the first segment, which is free), so every route the search
returns has a fillet radius of at least ``r`` at every corner. A primitive's cost is its
single moves' summed (the segment physics of the straight run, cut at the cell centres),
and it is valid only where each of its single moves is (every cell it sweeps passable,
every stance within the slope limits).

The primitives are move indices ``2 h + t`` of a 16-move set (``t = 0`` the single step,
``t = 1`` the bend and run; move ``k`` reversed is ``(k + 8) % 16``, as the search kernel
wants) with the turn table :func:`primitive_turn_table` over them. Elsewhere (cells of 6 m
and more with a run of one cell: the paper's resolutions) the paper's single-bend ring
rule of :mod:`ompl_field.lattice` applies, with the run counters of
:mod:`ompl_field.run_counters` where two bends it allows on successive cells would fillet
below ``r`` (at 6 m for every preset vehicle).

>>> bend_runs(5.28, 1.0)           # medium vehicle at 1 m: 5 straight or 4 diagonal cells
(5, 4)
>>> uses_primitives(5.28, 6.0), uses_primitives(5.28, 2.0)
(False, True)
>>> round(tightest_turn_m([0, 10, 20, 30], [0, 0, 10, 10]), 3)   # 45 deg bends 14.1 m apart
17.071
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple, Optional

import numpy as np
from numpy.typing import ArrayLike

from .fillet import (BEND_RUN_FACTOR, RING_RULE_MIN_CELL_M, bend_runs, fillet_radii, tightest_turn_m,
                     uses_primitives)
from .lattice import DC, DR, N_HEADINGS, STEP, UX, UY

# (the measure and the regime rule live in ompl_field.fillet, which ompl_field.lattice uses)
__all__ = ["BEND_RUN_FACTOR", "RING_RULE_MIN_CELL_M", "PRIMITIVE_MOVES", "bend_runs", "uses_primitives",
           "PrimitiveSet", "primitive_set", "primitive_turn_table", "primitive_start_allowed", "primitive_route",
           "expand_primitive_path", "fillet_radii", "tightest_turn_m", "leaves_start", "check_move_set"]

#: Moves of the bend-primitive set: 8 single steps and 8 bends with their runs.
PRIMITIVE_MOVES = 16


class PrimitiveSet(NamedTuple):
    """The bend-primitive set's per-move arrays (the layout of
    :class:`ompl_field.lattice.MoveTable`; index ``2 h + t``)."""

    dr: np.ndarray
    dc: np.ndarray
    ux: np.ndarray
    uy: np.ndarray
    step: np.ndarray     # length in cells
    pieces: np.ndarray   # one piece per cell of the move: a run is priced cell by cell
    cross: np.ndarray    # (16, n + 1, 2): the cells swept, in driving order
    n_cross: np.ndarray
    runs: tuple[int, int]


@lru_cache(maxsize=None)
def primitive_set(n_s: int, n_d: int) -> PrimitiveSet:
    """The 16 primitives for runs of ``n_s`` straight and ``n_d`` diagonal cells (read-only).
    Move ``2 h`` is the single step in heading h; move ``2 h + 1`` the run of ``n(h)``
    cells in h that follows a bend into h."""
    kmax = max(n_s, n_d) + 1
    dr = np.zeros(PRIMITIVE_MOVES, dtype=np.int64)
    dc = np.zeros(PRIMITIVE_MOVES, dtype=np.int64)
    ux = np.zeros(PRIMITIVE_MOVES)
    uy = np.zeros(PRIMITIVE_MOVES)
    step = np.zeros(PRIMITIVE_MOVES)
    pieces = np.zeros(PRIMITIVE_MOVES, dtype=np.int64)
    cross = np.zeros((PRIMITIVE_MOVES, kmax, 2), dtype=np.int64)
    n_cross = np.zeros(PRIMITIVE_MOVES, dtype=np.int64)
    for h in range(N_HEADINGS):
        for t in (0, 1):
            k = 2 * h + t
            n = 1 if t == 0 else (n_s if h % 2 == 0 else n_d)
            dr[k], dc[k] = n * DR[h], n * DC[h]
            ux[k], uy[k] = UX[h], UY[h]
            step[k] = STEP[h] if n == 1 else n * STEP[h]
            pieces[k] = n
            for i in range(n + 1):
                cross[k, i] = (i * DR[h], i * DC[h])
            n_cross[k] = n + 1
    arrs = (dr, dc, ux, uy, step, pieces, cross, n_cross)
    for a in arrs:
        a.flags.writeable = False
    return PrimitiveSet(*arrs, runs=(int(n_s), int(n_d)))


@lru_cache(maxsize=None)
def _turn_table() -> np.ndarray:
    t = np.zeros((PRIMITIVE_MOVES, PRIMITIVE_MOVES), dtype=bool)
    for j in range(PRIMITIVE_MOVES):
        for k in range(PRIMITIVE_MOVES):
            d = ((k >> 1) - (j >> 1)) % N_HEADINGS
            t[j, k] = d == 0 if k % 2 == 0 else d in (1, N_HEADINGS - 1)
    t.flags.writeable = False
    return t


def primitive_turn_table() -> np.ndarray:
    """(16, 16) ``[arrival move, next move]``: a single step goes on in the arrival
    heading; a bend and run turns it by 45 degrees either way."""
    return _turn_table()


def primitive_start_allowed(start_headings: ArrayLike) -> np.ndarray:
    """The start's moves: a single step in each heading the vehicle may stand in to leave
    (``start_headings``, 8 entries); the first segment is free, so the bend may follow."""
    out = np.zeros(PRIMITIVE_MOVES, dtype=bool)
    out[0::2] = np.asarray(start_headings, dtype=bool)
    return out


def expand_primitive_path(rows: np.ndarray, cols: np.ndarray, moves: np.ndarray,
                          runs: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A route over primitives (its cells and arrival moves, the first entry the start) as
    every cell it drives through with each cell's arrival heading (0..7; the start's is
    the first move's)."""
    pset = primitive_set(*runs)
    rr, cc, hh = [int(rows[0])], [int(cols[0])], []
    for i in range(1, len(rows)):
        k = int(moves[i])
        h = k >> 1
        n = int(pset.n_cross[k]) - 1
        for j in range(1, n + 1):
            rr.append(int(rows[i - 1]) + j * int(DR[h]))
            cc.append(int(cols[i - 1]) + j * int(DC[h]))
            hh.append(h)
        if (rr[-1], cc[-1]) != (int(rows[i]), int(cols[i])):
            raise ValueError(f"move {k} does not lead from ({rows[i - 1]}, {cols[i - 1]}) to ({rows[i]}, {cols[i]})")
    heads = [hh[0] if hh else 0] + hh
    return np.array(rr, dtype=np.int64), np.array(cc, dtype=np.int64), np.array(heads, dtype=np.int64)


def primitive_route(path: tuple, runs: tuple[int, int]) -> Optional[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """An 8-move route ``(rows, cols, headings)`` (every cell, its arrival heading; the
    first entry the start) as a route over the primitives (the cells where each primitive
    ends and its move index), or None when it is not one: a heading change other than 45
    degrees, or a bend not followed by its run in the new heading."""
    rows, cols, heads = (np.asarray(a) for a in path)
    m = len(rows) - 1
    keep, moves = [0], [0]
    i = 1
    while i <= m:
        h = int(heads[i])
        if i == 1 or h == int(heads[i - 1]):
            keep.append(i)
            moves.append(2 * h)
            i += 1
            continue
        if ((h - int(heads[i - 1])) % N_HEADINGS) not in (1, N_HEADINGS - 1):
            return None
        n = runs[h % 2]
        if i + n - 1 > m or not all(int(heads[j]) == h for j in range(i, i + n)):
            return None
        keep.append(i + n - 1)
        moves.append(2 * h + 1)
        i += n
    k = np.array(keep, dtype=np.int64)
    mv = np.array(moves, dtype=np.int64)
    if len(mv) > 1:
        mv[0] = mv[1]
    return np.asarray(rows)[k], np.asarray(cols)[k], mv


def check_move_set(moves: int, min_radius_m: float, cell_size: float) -> None:
    """Refuse (:class:`ompl_field.errors.FieldError`, one line) the 16- and 32-move sets
    where they cannot keep routes drivable: wherever the 8 moves run on bend primitives
    (:func:`uses_primitives`), the larger sets' single-bend ring rule lets bends on
    successive cells compound into turns tighter than ``min_radius_m`` (or allows none)."""
    from .errors import FieldError

    if int(moves) != 8 and uses_primitives(min_radius_m, cell_size):
        raise FieldError(f"moves={int(moves)} at {float(cell_size):g} m cells: the {int(moves)}-move set's "
                         f"single-bend turning rule cannot keep routes drivable for a minimum turning radius of "
                         f"{float(min_radius_m):.3g} m (its bends on successive cells compound into tighter turns); "
                         f"use moves=8, whose bend primitives keep routes drivable at this cell size")


def leaves_start(x: float, y: float, start_xy: Optional[tuple[float, float]], cell_size: float) -> bool:
    """Whether a move from ``(x, y)`` leaves the start position ``start_xy`` (the same point
    within 1e-9 of a cell; None: no start known): such a move is not turn-checked, since
    the start has no arrival heading and the vehicle may orient itself where it stands
    (docs/architecture.md, "The turning model"). The motion validator and the refinement
    both ask this; its stances are checked as any move's."""
    return (start_xy is not None and abs(x - start_xy[0]) <= 1e-9 * cell_size
            and abs(y - start_xy[1]) <= 1e-9 * cell_size)
