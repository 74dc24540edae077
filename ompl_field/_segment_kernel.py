"""Compiled physics of one long lattice move (private; issue 12, the 16- and 32-move sets),
and of the free segments the refinement tries (:func:`segments_figures`, at the end).

A move of :func:`ompl_field.lattice.move_set` from the centre of cell (r, c) to the centre
of cell (r + dr, c + dc) is scored as the continuous straight segment between the two
centres, exactly as :meth:`ompl_field.physics.Physics.cost` scores it for a sampling
planner (``subdivide=True``): cut into ``pieces`` equal pieces no longer than one diagonal
step (:func:`ompl_field.lattice.subdivide`; 1 for the 8 lattice moves, 2 for knight moves,
3 for the 7x7 moves), each piece the compiled :func:`ompl_field._physics_kernel.piece_cost`
of its end points: bilinear elevation, the friction and Horn gradient
(:func:`ompl_field._physics_kernel.horn`, computed here, never read from a stored
gradient) of the cell each end point lies in. So the lattice cost of a move is the
``motionCost`` of that motion.

Validity (``inf`` when the move is not allowed) is stricter than the pieces' own test,
because the pieces' end cells do not cover every cell a knight or (2, 3) move passes
through (:func:`ompl_field.lattice.crossed_cells`: a knight move crosses 4 cells, its
pieces' end points lie in 3; a (2, 3) move crosses 6, its pieces' end points lie in 4;
the (1, 3) moves' 4 are covered): every crossed cell must be passable (no cutting through
water), and with ``constraints`` every piece's slopes must be within limits and the
vehicle must be able to stand in every crossed cell after the first facing the move's
direction (:func:`ompl_field._physics_kernel.stance_ok`: no cutting through too-steep
cells; the last one is the arrival stance of the 8-move lattice). On the 8 lattice moves
this is :func:`ompl_field._physics_kernel.lattice_block`, bit for bit.

A piece end point lying exactly on a cell boundary (the midpoint of a knight move) takes
the cell that :meth:`FieldModel.cells_of` gives for the point Physics computes in map
coordinates (so the kernel needs the raster's ``left`` and ``top``); every other point's
cell is the exact one.

The arrays are plain and explicit: ``z`` the planning elevation (``FieldModel.z_filled``,
float64 or float32; the rise of a piece is taken in float64, as Physics takes it), ``ci``
an integer class index per cell and the lookup tables ``mu_lut``
(friction per class; any value where impassable) and ``pass_lut`` (bool per class), the
lean field's layout and the search kernel's; per-cell friction and passability arrays
feed it through :func:`dense_layout` (each cell its own class). The physics parameters
and objective codes are those of ``lattice_block``. Nothing is allocated per call.
Every move set is symmetric: move ``k`` reversed is move ``(k + n/2) % n``, so a
backward search prices the forward move by calling :func:`move_cost` from the other end.
A move whose offsets have a common divisor ``g > 1`` (a bend primitive's run of ``g``
single moves, :mod:`ompl_field.turning`) costs its single moves' costs summed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from ._physics_kernel import corner_cut, cross_tan, horn, max_nan, piece_cost, stance_ok

__all__ = ["move_cost", "move_costs", "dense_layout", "field_layout"]


@njit(cache=True, nogil=True, inline="always")
def _vertex_cell(r: int, c: int, dr: int, dc: int, i: int, n: int, cell_size: float, left: float, top: float,
                 rows: int, cols: int) -> tuple[int, int]:
    """Cell (row, col) of the i-th of n+1 equally spaced points from the centre of (r, c)
    to that of (r + dr, c + dc), as FieldModel.cells_of finds it for the map coordinates
    Physics computes (cell_to_world, then subdivide's interpolation)."""
    if i == 0:
        return r, c
    if i == n:
        return r + dr, c + dc
    t = i / n
    x0 = left + (c + 0.5) * cell_size
    x1 = left + (c + dc + 0.5) * cell_size
    y0 = top - (r + 0.5) * cell_size
    y1 = top - (r + dr + 0.5) * cell_size
    return _cell_of(x0 + (x1 - x0) * t, y0 + (y1 - y0) * t, left, top, cell_size, rows, cols)


@njit(cache=True, nogil=True, inline="always")
def _cell_of(x: float, y: float, left: float, top: float, cell_size: float, rows: int, cols: int) -> tuple[int, int]:
    """:meth:`FieldModel.cells_of` of one point: its (row, col), clipped to the raster."""
    fc = min(max(np.floor((x - left) / cell_size), 0.0), cols - 1.0)  # (floats, as numpy's clip)
    fr = min(max(np.floor((top - y) / cell_size), 0.0), rows - 1.0)
    return int(fr), int(fc)


@njit(cache=True, nogil=True, inline="always")
def _vertex_z(z: np.ndarray, r: int, c: int, dr: int, dc: int, i: int, n: int) -> float:
    """Bilinear elevation (FieldModel.elevation_at) at the i-th of n+1 points of the move
    (exact at the centres)."""
    if i == 0:
        return np.float64(z[r, c])
    if i == n:
        return np.float64(z[r + dr, c + dc])
    t = i / n
    return _bilinear(z, r + dr * t, c + dc * t)


@njit(cache=True, nogil=True, inline="always")
def _bilinear(z: np.ndarray, fr: float, fc: float) -> float:
    """The elevation at fractional row ``fr`` and column ``fc`` (cell centres at whole
    numbers; clamped to the raster), bilinear between the four centres around it, in
    float64: FieldModel.elevation_at's arithmetic."""
    rows, cols = z.shape
    fr = min(max(fr, 0.0), rows - 1.0)
    fc = min(max(fc, 0.0), cols - 1.0)
    r0 = min(int(np.floor(fr)), rows - 2)
    c0 = min(int(np.floor(fc)), cols - 2)
    tr = fr - r0
    tc = fc - c0
    z00 = np.float64(z[r0, c0])
    z01 = np.float64(z[r0, c0 + 1])
    z10 = np.float64(z[r0 + 1, c0])
    z11 = np.float64(z[r0 + 1, c0 + 1])
    top_row = z00 + (z01 - z00) * tc
    bot_row = z10 + (z11 - z10) * tc
    return top_row + (bot_row - top_row) * tr


@njit(cache=True, nogil=True)
def move_cost(z: np.ndarray, ci: np.ndarray, mu_lut: np.ndarray, pass_lut: np.ndarray, r: int, c: int, dr: int, dc: int, ux: float,
              uy: float, step: float, pieces: int, cross: np.ndarray, n_cross: int, cell_size: float, left: float,
              top: float, weight: float, uniform_mu: float, tan_asc: float, tan_desc: float, tan_cross: float,
              max_cross: float, uniform: bool, terrain: bool, move_cost_code: int, constraints: bool) -> float:
    """Cost under the objective codes of the move from cell (r, c) by (dr, dc), or ``inf``
    when it is not allowed (off the raster, a crossed cell impassable, or with
    ``constraints`` a piece's slopes or a crossed cell's stance out of limits).

    Per move (:class:`ompl_field.lattice.MoveTable`, row m): ``dr, dc`` offsets, ``ux, uy``
    unit vector, ``step`` length in cells, ``pieces`` its number of pieces, ``cross`` the
    ``(k, 2)`` offsets of its crossed cells of which the first ``n_cross`` count. ``left``
    and ``top``: the raster's bounds in map units (see the module docstring).

    A move whose offsets have a common divisor ``g > 1`` is a run of ``g`` equal single
    moves (a bend primitive's, :mod:`ompl_field.turning`: its pieces and crossed cells
    those of its single moves in turn): it costs its single moves' costs summed, each
    priced as the single move is, and is allowed where each of them is."""
    a = abs(dr)
    b = abs(dc)
    while b != 0:
        a, b = b, a % b
    g = a
    if g <= 1:
        return _single_move_cost(z, ci, mu_lut, pass_lut, r, c, dr, dc, ux, uy, step, pieces, cross, n_cross,
                                 cell_size, left, top, weight, uniform_mu, tan_asc, tan_desc, tan_cross, max_cross,
                                 uniform, terrain, move_cost_code, constraints)
    dr1 = dr // g
    dc1 = dc // g
    step1 = math.sqrt(dr1 * dr1 + dc1 * dc1)  # (the move table's length, bit for bit)
    c1 = (n_cross - 1) // g + 1  # the single move's crossed cells: the first c1 of the run's
    total = 0.0
    for i in range(g):
        ce = _single_move_cost(z, ci, mu_lut, pass_lut, r + i * dr1, c + i * dc1, dr1, dc1, ux, uy, step1, pieces // g,
                               cross, c1, cell_size, left, top, weight, uniform_mu, tan_asc, tan_desc, tan_cross,
                               max_cross, uniform, terrain, move_cost_code, constraints)
        if not (ce < np.inf):
            return np.inf
        total += ce
    return total


@njit(cache=True, nogil=True, inline="always")
def _single_move_cost(z: np.ndarray, ci: np.ndarray, mu_lut: np.ndarray, pass_lut: np.ndarray, r: int, c: int, dr: int,
                      dc: int, ux: float, uy: float, step: float, pieces: int, cross: np.ndarray, n_cross: int,
                      cell_size: float, left: float, top: float, weight: float, uniform_mu: float, tan_asc: float,
                      tan_desc: float, tan_cross: float, max_cross: float, uniform: bool, terrain: bool,
                      move_cost_code: int, constraints: bool) -> float:
    """:func:`move_cost` of one move whose offsets have no common divisor."""
    rows, cols = z.shape
    rq = r + dr
    cq = c + dc
    if rq < 0 or rq >= rows or cq < 0 or cq >= cols:
        return np.inf
    # passable cells all along (for the 8 moves: the two end cells)
    for j in range(n_cross):
        if not pass_lut[ci[r + cross[j, 0], c + cross[j, 1]]]:
            return np.inf
    if corner_cut(ci, pass_lut, r, c, dr, dc):  # no passing between two impassable cells that share a corner
        return np.inf
    if constraints:
        for j in range(1, n_cross):
            rj = r + cross[j, 0]
            cj = c + cross[j, 1]
            gx, gy = horn(z, rj, cj, cell_size)
            if not stance_ok(gx, gy, ux, uy, tan_asc, tan_desc, tan_cross, max_cross):
                return np.inf
    d = cell_size * step / pieces
    total = 0.0
    rp, cp = r, c
    zp = np.float64(z[r, c])
    gx, gy = horn(z, r, c, cell_size)
    tp = cross_tan(gx, gy, ux, uy)
    for i in range(1, pieces + 1):
        rv, cv = _vertex_cell(r, c, dr, dc, i, pieces, cell_size, left, top, rows, cols)
        zv = _vertex_z(z, r, c, dr, dc, i, pieces)
        dz = zv - zp  # in float64, as Physics takes it
        gx, gy = horn(z, rv, cv, cell_size)
        tq = cross_tan(gx, gy, ux, uy)
        ce, _, s_ok = piece_cost(d, dz, mu_lut[ci[rp, cp]], mu_lut[ci[rv, cv]], max_nan(tp, tq), weight, uniform_mu, tan_asc,
                                 tan_desc, tan_cross, max_cross, uniform, terrain, move_cost_code)
        if constraints and not s_ok:
            return np.inf
        total += ce
        rp, cp, zp, tp = rv, cv, zv, tq
    return total


# (no reference counting, as the search kernel: see ompl_field._astar_kernel.search_chunk)
@njit(cache=True, nogil=True, _nrt=False)  # type: ignore[call-overload]
def move_costs(z: np.ndarray, ci: np.ndarray, mu_lut: np.ndarray, pass_lut: np.ndarray, rows_idx: np.ndarray, cols_idx: np.ndarray,
               moves_idx: np.ndarray, t_dr: np.ndarray, t_dc: np.ndarray, t_ux: np.ndarray, t_uy: np.ndarray,
               t_step: np.ndarray, t_pieces: np.ndarray, t_cross: np.ndarray, t_ncross: np.ndarray, cell_size: float,
               left: float, top: float, weight: float, uniform_mu: float, tan_asc: float, tan_desc: float,
               tan_cross: float, max_cross: float, uniform: bool, terrain: bool, move_cost_code: int,
               constraints: bool, out: np.ndarray) -> None:
    """:func:`move_cost` of move ``moves_idx[i]`` of a move table (the ``t_*`` arrays of
    :class:`ompl_field.lattice.MoveTable`) from cell ``(rows_idx[i], cols_idx[i])`` into
    ``out[i]`` (1-D arrays of equal length)."""
    for i in range(rows_idx.shape[0]):
        m = moves_idx[i]
        out[i] = move_cost(z, ci, mu_lut, pass_lut, rows_idx[i], cols_idx[i], t_dr[m], t_dc[m], t_ux[m], t_uy[m], t_step[m],
                           t_pieces[m], t_cross[m], t_ncross[m], cell_size, left, top, weight, uniform_mu, tan_asc,
                           tan_desc, tan_cross, max_cross, uniform, terrain, move_cost_code, constraints)


def dense_layout(friction: np.ndarray, passable: np.ndarray, fill: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(ci, mu_lut, pass_lut)`` for per-cell friction and passability arrays: each cell
    its own class (``ci`` the flat cell index), ``fill`` as the friction where impassable."""
    rows, cols = passable.shape
    ci = np.arange(rows * cols, dtype=np.int64).reshape(rows, cols)
    mu_lut = np.where(passable, friction, fill).astype(np.float64).reshape(-1)
    return ci, mu_lut, np.ascontiguousarray(passable, dtype=np.bool_).reshape(-1)


def field_layout(field: Any, fill: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(ci, mu_lut, pass_lut)`` of a FieldModel: its own class index and lookup tables
    when it has them (``class_index``, ``mu_lut``, ``pass_lut``; NaN friction where
    impassable is replaced by ``fill``), else :func:`dense_layout` of its per-cell arrays."""
    if hasattr(field, "class_index"):
        lut = np.asarray(field.mu_lut, dtype=np.float64)
        return field.class_index, np.where(np.asarray(field.pass_lut), lut, fill), np.asarray(field.pass_lut)
    return dense_layout(field.friction, field.passable, fill)


# ----------------------------------------------------------------- free segments
# The refinement (:mod:`ompl_field.refine`) prices straight segments between any two points,
# not only between cell centres. The functions below are what :meth:`Physics._polyline`,
# :meth:`Physics.states_ok` and :meth:`FieldModel.cells_of` / ``elevation_at`` compute, point
# by point in the same arithmetic, with the same compiled physics (``piece_cost``,
# ``stance_ok``, ``horn``; only the stance direction's cosine and sine come from the C
# library here and from numpy there, which may differ in the last bit); the refinement calls
# them once per batch of candidate segments instead of some fifty numpy calls. What it keeps
# is scored again by Physics itself (its final check).

@njit(cache=True, nogil=True, inline="always")
def _point_cell(x: float, y: float, left: float, bottom: float, right: float, top: float, cell_size: float,
                rows: int, cols: int) -> tuple[int, int, bool]:
    """:meth:`FieldModel.cells_of` of one point: (row, col) clipped to the raster (:func:`_cell_of`), inside."""
    inside = (x >= left) and (x < right) and (y > bottom) and (y <= top)
    r, c = _cell_of(x, y, left, top, cell_size, rows, cols)
    return r, c, inside


@njit(cache=True, nogil=True, inline="always")
def _point_z(z: np.ndarray, x: float, y: float, left: float, top: float, cell_size: float) -> float:
    """:meth:`FieldModel.elevation_at` of one point (bilinear between cell centres)."""
    return _bilinear(z, (top - y) / cell_size - 0.5, (x - left) / cell_size - 0.5)


@njit(cache=True, nogil=True, inline="always")
def _point_figures(z: np.ndarray, ci: np.ndarray, mu_lut: np.ndarray, pass_lut: np.ndarray, x: float, y: float,
                   left: float, bottom: float, right: float, top: float, cell_size: float,
                   uniform_mu: float) -> tuple[float, bool, float, float, float]:
    """What Physics._polyline takes at one vertex: (elevation, passable, friction, gx, gy).
    Passable: inside the raster, on a passable class; the friction is ``uniform_mu`` where
    not passable or not finite; (gx, gy): Horn's gradient of the vertex's cell."""
    rows, cols = z.shape
    r, c, inside = _point_cell(x, y, left, bottom, right, top, cell_size, rows, cols)
    k = ci[r, c]
    ok = inside and pass_lut[k]
    mu = mu_lut[k] if ok else math.nan
    if not np.isfinite(mu):
        mu = uniform_mu
    gx, gy = horn(z, r, c, cell_size)
    return _point_z(z, x, y, left, top, cell_size), ok, mu, gx, gy


@njit(cache=True, nogil=True)
def rise(z: np.ndarray, x0: float, y0: float, x1: float, y1: float, left: float, top: float,
         cell_size: float) -> float:
    """``elevation_at(x1, y1) - elevation_at(x0, y0)`` (:meth:`FieldModel.elevation_at`) in one call (a sampler's cost-to-go
    bound asks it of every pair of states it weighs)."""
    return _point_z(z, x1, y1, left, top, cell_size) - _point_z(z, x0, y0, left, top, cell_size)


@njit(cache=True, nogil=True)
def segment_figures(z: np.ndarray, ci: np.ndarray, mu_lut: np.ndarray, pass_lut: np.ndarray, left: float,
                    bottom: float, right: float, top: float, cell_size: float, x0: float, y0: float, x1: float,
                    y1: float, step: float, weight: float, uniform_mu: float, tan_asc: float, tan_desc: float,
                    tan_cross: float, max_cross: float, uniform: bool, terrain: bool, move_cost_code: int,
                    constraints: bool) -> tuple[float, int]:
    """(cost, faults) of the straight segment (x0, y0) -> (x1, y1), cut into
    ``max(1, ceil(length / step - 1e-9))`` equal pieces: the sum of its pieces' costs under
    the objective codes (as :func:`move_cost`), and the number of its pieces that are
    impassable, out of slope limits (with ``constraints``) or of no finite cost, plus (with
    ``constraints``) the points after the first where the vehicle may not stand facing the
    segment. One segment of :func:`segments_figures`; also a sampling planner's straight
    motion (``motionCost`` and ``checkMotion`` on the SE2 space)."""
    dx = x1 - x0
    dy = y1 - y0
    n = max(1, int(math.ceil(math.hypot(dx, dy) / step - 1e-9)))
    yaw = math.atan2(dy, dx)
    sux, suy = math.cos(yaw), math.sin(yaw)  # the stance direction (Physics.states_ok's)
    total = 0.0
    faults = 0
    xa, ya = x0, y0
    za, oka, mua, gxa, gya = _point_figures(z, ci, mu_lut, pass_lut, xa, ya, left, bottom, right, top, cell_size,
                                            uniform_mu)
    for j in range(1, n + 1):
        t = j / n
        xb = x0 + dx * t
        yb = y0 + dy * t
        zb, okb, mub, gxb, gyb = _point_figures(z, ci, mu_lut, pass_lut, xb, yb, left, bottom, right, top,
                                                cell_size, uniform_mu)
        ex = xb - xa
        ey = yb - ya
        d = math.hypot(ex, ey)
        if d > 0.0:
            ux = ex / d
            uy = ey / d
        else:
            ux = 1.0
            uy = 0.0
        dz = zb - za
        tp = cross_tan(gxa, gya, ux, uy)
        tq = cross_tan(gxb, gyb, ux, uy)
        c, _, s_ok = piece_cost(d, dz, mua, mub, max_nan(tp, tq), weight, uniform_mu, tan_asc, tan_desc,
                                tan_cross, max_cross, uniform, terrain, move_cost_code)
        ok = oka and okb
        if constraints:
            ok = ok and s_ok
        if not ok or not np.isfinite(c):
            faults += 1
        if constraints and not (okb and stance_ok(gxb, gyb, sux, suy, tan_asc, tan_desc, tan_cross, max_cross)):
            faults += 1
        total += c
        xa, ya, za, oka, mua, gxa, gya = xb, yb, zb, okb, mub, gxb, gyb
    return total, faults


@njit(cache=True, nogil=True)
def segments_figures(z: np.ndarray, ci: np.ndarray, mu_lut: np.ndarray, pass_lut: np.ndarray, bounds: np.ndarray,
                     cell_size: float, px: np.ndarray, py: np.ndarray, qx: np.ndarray, qy: np.ndarray,
                     step: float, weight: float, uniform_mu: float, tan_asc: float, tan_desc: float,
                     tan_cross: float, max_cross: float, uniform: bool, terrain: bool, move_cost_code: int,
                     constraints: bool, cost: np.ndarray, bad: np.ndarray) -> None:
    """:func:`segment_figures` of each straight segment p -> q (1-D arrays): ``cost[i]``,
    ``bad[i]`` its cost and faults. ``bounds`` = (left, bottom, right, top)."""
    left, bottom, right, top = bounds[0], bounds[1], bounds[2], bounds[3]
    for i in range(px.shape[0]):
        cost[i], bad[i] = segment_figures(z, ci, mu_lut, pass_lut, left, bottom, right, top, cell_size, px[i], py[i],
                                          qx[i], qy[i], step, weight, uniform_mu, tan_asc, tan_desc, tan_cross,
                                          max_cross, uniform, terrain, move_cost_code, constraints)


@njit(cache=True, nogil=True)
def segments_passable(passable: np.ndarray, bounds: np.ndarray, cell_size: float, px: np.ndarray, py: np.ndarray,
                      qx: np.ndarray, qy: np.ndarray, sample: float, out: np.ndarray) -> None:
    """Whether every point sampled along each segment p -> q (``max(1, ceil(length /
    sample))`` equal intervals, ends included) lies inside the raster on a passable cell."""
    rows, cols = passable.shape
    left, bottom, right, top = bounds[0], bounds[1], bounds[2], bounds[3]
    for i in range(px.shape[0]):
        dx = qx[i] - px[i]
        dy = qy[i] - py[i]
        n = max(1, int(math.ceil(math.hypot(dx, dy) / sample)))
        ok = True
        for j in range(n + 1):
            t = j / n
            r, c, inside = _point_cell(px[i] + dx * t, py[i] + dy * t, left, bottom, right, top, cell_size, rows,
                                       cols)
            if not (inside and passable[r, c]):
                ok = False
                break
        out[i] = ok


# numba's cache of this module's functions keyed to every source compiled into them
# (ompl_field._kernel_cache: numba's own key is this file alone)
from . import _kernel_cache, _physics_kernel, lattice  # noqa: E402
_kernel_cache.key_to_sources(globals(), [__file__, _physics_kernel.__file__, lattice.__file__])
