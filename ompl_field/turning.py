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
primitives* (:func:`uses_primitives`), on every move set: from a state (cell, heading
h), a single move straight on in h, or a bend to an angularly adjacent heading h' (``h +-
45 deg`` on 8 headings) followed by a run of ``n(h')`` moves in h', arriving in (cell +
n(h') d(h'), h'). On the 16 and 32 headings of :func:`ompl_field.lattice.move_set` the
run is the fewest moves with ``n(h') len(h') >= 2 r tan(g(h') / 2)``, ``g(h')`` the larger
of the angular gaps between h' and its neighbours (:func:`primitive_runs`), so it holds
the fillets of the bend into h' and of the next bend, whichever way each turns. Every
state then has at least a run behind it (or is on the first segment, which is free), so
every route the search returns has a fillet radius of at least ``r`` at every corner. A
primitive's cost is its single moves' summed (each priced by the segment physics of that
move), and it is valid only where each of its single moves is (every cell it sweeps
passable, every stance within the slope limits).

The primitives are move indices ``2 h + t`` of a ``2 N``-move set (N headings; ``t = 0``
the single move, ``t = 1`` the bend and run; move ``k`` reversed is ``(k + N) % 2N``, as
the search kernel wants) with the turn table :func:`primitive_turn_table` over them.
Elsewhere (cells of 6 m and more with a run of one cell: the paper's resolutions) the
paper's single-bend ring rule of :mod:`ompl_field.lattice` applies, with the run counters
of :mod:`ompl_field.run_counters` where two bends it allows on successive cells would
fillet below ``r`` (at 6 m for every preset vehicle, on the 8 moves).

>>> bend_runs(5.28, 1.0)           # medium vehicle at 1 m: 5 straight or 4 diagonal cells
(5, 4)
>>> uses_primitives(5.28, 6.0), uses_primitives(5.28, 2.0)
(False, True)
>>> primitive_runs(5.28, 1.0, 16)[:4]   # on 16 headings: E, ENE, NE, NNE (then by symmetry)
(3, 2, 2, 2)
>>> round(tightest_turn_m([0, 10, 20, 30], [0, 0, 10, 10]), 3)   # 45 deg bends 14.1 m apart
17.071
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple, Optional

import numpy as np
from numpy.typing import ArrayLike

from .fillet import (BEND_RUN_FACTOR, RING_RULE_MIN_CELL_M, bend_runs, fillet_radii, tightest_turn_m,
                     uses_primitives)
from .lattice import N_HEADINGS, move_set, move_table

# (the measure and the regime rule live in ompl_field.fillet, which ompl_field.lattice uses)
__all__ = ["BEND_RUN_FACTOR", "RING_RULE_MIN_CELL_M", "PRIMITIVE_MOVES", "bend_runs", "uses_primitives",
           "primitive_runs", "primitive_headings", "primitive_moves",
           "PrimitiveSet", "primitive_set", "primitive_turn_table", "primitive_start_allowed", "primitive_route",
           "expand_primitive_path", "fillet_radii", "tightest_turn_m", "leaves_start"]

#: Moves of the 8-heading bend-primitive set: 8 single steps and 8 bends with their runs.
PRIMITIVE_MOVES = 16


def primitive_headings(runs: tuple[int, ...]) -> int:
    """The headings of a bend-primitive set given by its ``runs``: 8 for ``(n_s, n_d)``
    (the 8 lattice headings), else one run per heading of the 16- or 32-move set."""
    n = len(runs)
    if n == 2:
        return N_HEADINGS
    if n not in (16, 32):
        raise ValueError(f"runs must be (n_s, n_d) or one run per heading of 16 or 32 moves, got {len(runs)}")
    return n


def _per_heading(runs: tuple[int, ...]) -> tuple[int, ...]:
    """The run of each heading (``n(h)``, in heading order)."""
    n = primitive_headings(runs)
    return tuple(int(runs[h % 2]) for h in range(n)) if n == N_HEADINGS else tuple(int(v) for v in runs)


def primitive_moves(runs: tuple[int, ...]) -> int:
    """The number of moves of the bend-primitive set of ``runs``: twice its headings."""
    return 2 * primitive_headings(runs)


def _gaps(moves: int) -> np.ndarray:
    """(moves,) the larger of each heading's two angular gaps to its neighbours (radians)."""
    ux, uy = move_set(moves)[2:4]
    ang = np.arctan2(uy, ux)
    left = np.mod(np.roll(ang, -1) - ang, 2.0 * math.pi)
    right = np.mod(ang - np.roll(ang, 1), 2.0 * math.pi)
    return np.maximum(left, right)


def primitive_runs(min_radius_m: float, cell_size: float, moves: int = 8) -> tuple[int, ...]:
    """The runs of the bend primitives of the ``moves``-heading set: on 8 headings
    :func:`bend_runs` ``(n_s, n_d)``; on 16 or 32 one per heading h, the fewest moves
    ``n(h) >= 1`` in h with ``n(h) * len(h) >= 2 r tan(g(h) / 2)``, ``g(h)`` the larger
    of its angular gaps to the headings either side (so the run after a bend into h holds
    the fillets of that bend and of the next one, whichever way each turns)."""
    if int(moves) == N_HEADINGS:
        return bend_runs(min_radius_m, cell_size)
    step = move_set(int(moves))[4]
    need = 2.0 * float(min_radius_m) * np.tan(_gaps(int(moves)) / 2.0)
    return tuple(max(1, math.ceil(float(need[h]) / (float(step[h]) * float(cell_size)) - 1e-9))
                 for h in range(int(moves)))


class PrimitiveSet(NamedTuple):
    """The bend-primitive set's per-move arrays (the layout of
    :class:`ompl_field.lattice.MoveTable`; index ``2 h + t``)."""

    dr: np.ndarray
    dc: np.ndarray
    ux: np.ndarray
    uy: np.ndarray
    step: np.ndarray     # length in cells
    pieces: np.ndarray   # the single moves' pieces, summed: a run is priced move by move
    cross: np.ndarray    # (2N, kmax, 2): the cells swept, in driving order
    n_cross: np.ndarray
    runs: tuple[int, ...]


@lru_cache(maxsize=None)
def primitive_set(*runs: int) -> PrimitiveSet:
    """The primitives of ``runs`` (read-only): ``(n_s, n_d)`` for the 8 headings (16
    moves), or one run per heading of the 16- or 32-move set (32 or 64 moves). Move
    ``2 h`` is the single move in heading h of :func:`ompl_field.lattice.move_set`; move
    ``2 h + 1`` the run of ``n(h)`` such moves that follows a bend into h (offsets
    ``n(h)`` times the single move's, its cells swept those of its single moves in turn)."""
    nh = primitive_headings(tuple(runs))
    per = _per_heading(tuple(runs))
    tab = move_table(nh)
    nm = 2 * nh
    kmax = max((per[h] * (int(tab.n_cross[h]) - 1) + 1 for h in range(nh)), default=2)
    dr = np.zeros(nm, dtype=np.int64)
    dc = np.zeros(nm, dtype=np.int64)
    ux = np.zeros(nm)
    uy = np.zeros(nm)
    step = np.zeros(nm)
    pieces = np.zeros(nm, dtype=np.int64)
    cross = np.zeros((nm, kmax, 2), dtype=np.int64)
    n_cross = np.zeros(nm, dtype=np.int64)
    for h in range(nh):
        d1r, d1c, c1 = int(tab.dr[h]), int(tab.dc[h]), int(tab.n_cross[h])
        for t in (0, 1):
            k = 2 * h + t
            n = 1 if t == 0 else per[h]
            dr[k], dc[k] = n * d1r, n * d1c
            ux[k], uy[k] = tab.ux[h], tab.uy[h]
            step[k] = tab.step[h] if n == 1 else n * tab.step[h]
            pieces[k] = n * int(tab.pieces[h])
            for i in range(n):
                for j in range(c1 - 1):
                    cross[k, i * (c1 - 1) + j] = (i * d1r + tab.cross[h, j, 0], i * d1c + tab.cross[h, j, 1])
            cross[k, n * (c1 - 1)] = (n * d1r, n * d1c)
            n_cross[k] = n * (c1 - 1) + 1
    arrs = (dr, dc, ux, uy, step, pieces, cross, n_cross)
    for a in arrs:
        a.flags.writeable = False
    return PrimitiveSet(*arrs, runs=tuple(int(v) for v in runs))


@lru_cache(maxsize=None)
def _turn_table(nh: int) -> np.ndarray:
    nm = 2 * nh
    t = np.zeros((nm, nm), dtype=bool)
    for j in range(nm):
        for k in range(nm):
            d = ((k >> 1) - (j >> 1)) % nh
            t[j, k] = d == 0 if k % 2 == 0 else d in (1, nh - 1)
    t.flags.writeable = False
    return t


def primitive_turn_table(headings: int = N_HEADINGS) -> np.ndarray:
    """(2N, 2N) ``[arrival move, next move]`` of the N-heading primitives: a single step
    goes on in the arrival heading; a bend and run turns it to an angularly adjacent
    heading (by 45 degrees on 8 headings)."""
    return _turn_table(int(headings))


def primitive_start_allowed(start_headings: ArrayLike) -> np.ndarray:
    """The start's moves: a single step in each heading the vehicle may stand in to leave
    (``start_headings``, one entry a heading); the first segment is free, so the bend may follow."""
    sh = np.asarray(start_headings, dtype=bool)
    out = np.zeros(2 * len(sh), dtype=bool)
    out[0::2] = sh
    return out


def expand_primitive_path(rows: np.ndarray, cols: np.ndarray, moves: np.ndarray,
                          runs: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A route over primitives (its cells and arrival moves, the first entry the start) as
    every single move's end cell with its arrival heading (0..N-1, of
    :func:`ompl_field.lattice.move_set`; the start's is the first move's): on 8 headings
    every cell it drives through."""
    pset = primitive_set(*runs)
    nh = primitive_headings(tuple(runs))
    mdr, mdc = move_set(nh)[:2]
    rr, cc, hh = [int(rows[0])], [int(cols[0])], []
    for i in range(1, len(rows)):
        k = int(moves[i])
        h = k >> 1
        n = (int(pset.dr[k]) // int(mdr[h])) if mdr[h] != 0 else (int(pset.dc[k]) // int(mdc[h]))
        for j in range(1, n + 1):
            rr.append(int(rows[i - 1]) + j * int(mdr[h]))
            cc.append(int(cols[i - 1]) + j * int(mdc[h]))
            hh.append(h)
        if (rr[-1], cc[-1]) != (int(rows[i]), int(cols[i])):
            raise ValueError(f"move {k} does not lead from ({rows[i - 1]}, {cols[i - 1]}) to ({rows[i]}, {cols[i]})")
    heads = [hh[0] if hh else 0] + hh
    return np.array(rr, dtype=np.int64), np.array(cc, dtype=np.int64), np.array(heads, dtype=np.int64)


def primitive_route(path: tuple, runs: tuple[int, ...]) -> Optional[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """An N-move route ``(rows, cols, headings)`` (every single move's end cell, its
    arrival heading; the first entry the start) as a route over the primitives (the cells
    where each primitive ends and its move index), or None when it is not one: a heading
    change to other than an angularly adjacent heading, or a bend not followed by its run
    in the new heading."""
    nh = primitive_headings(tuple(runs))
    per = _per_heading(tuple(runs))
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
        if ((h - int(heads[i - 1])) % nh) not in (1, nh - 1):
            return None
        n = per[h]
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


def leaves_start(x: float, y: float, start_xy: Optional[tuple[float, float]], cell_size: float) -> bool:
    """Whether a move from ``(x, y)`` leaves the start position ``start_xy`` (the same point
    within 1e-9 of a cell; None: no start known): such a move is not turn-checked, since
    the start has no arrival heading and the vehicle may orient itself where it stands
    (docs/architecture.md, "The turning model"). The motion validator and the refinement
    both ask this; its stances are checked as any move's."""
    return (start_xy is not None and abs(x - start_xy[0]) <= 1e-9 * cell_size
            and abs(y - start_xy[1]) <= 1e-9 * cell_size)
