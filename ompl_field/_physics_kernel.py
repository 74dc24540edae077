"""Compiled segment physics (private; see :mod:`ompl_field.physics`).

The one definition of a piece's cost, energy and validity (docs/architecture.md, "The physics") as numba
scalar functions: :func:`piece` and :func:`stance_ok`. :class:`ompl_field.physics.Physics`
calls them through the array loops :func:`pieces_array` and :func:`stances_array` (the
validators, objectives and Route), and the lattice build :func:`lattice_block` calls the
same scalars per move, so every component gets the same number, bit for bit.

Objective codes (from :class:`ompl_field.objective_kinds.ObjectiveKind`): ``move_cost``
0 = energy, 1 = planar length, 2 = surface length; ``uniform`` = one friction
``uniform_mu`` for every passable class; ``terrain`` = the energy uses the rise and
``V_theta`` (else ``weight * mu * d``). Cross slopes are given as tangents
``|-gx * uy + gy * ux|`` of the Horn gradient at a cell for the unit direction (ux, uy).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .lattice import DC, DR, STEP, UX, UY  # numpy arrays, compiled in as constants

#: Annotations are for readers and mypy: numba compiles from the argument types of each
#: call, not from them (scalars arrive as float64 / int64 / bool, arrays as given).
Arr = np.ndarray

MC_ENERGY, MC_PLANAR, MC_SURFACE = 0, 1, 2
#: Indices into the float parameters ``prm`` of :func:`field_move` ...
P_CELL, P_WEIGHT, P_UMU, P_TASC, P_TDESC, P_TCROSS, P_MAXCROSS = 0, 1, 2, 3, 4, 5, 6
#: ... and into its integer flags ``flg``.
F_UNIFORM, F_TERRAIN, F_MC, F_CONSTRAINTS = 0, 1, 2, 3
_DEG = 180.0 / math.pi
_T15 = math.tan(math.radians(15.0))
_T30 = math.tan(math.radians(30.0))
#: Relative margin around a threshold's tangent inside which the angle itself is compared.
_MARGIN = 1e-9


@njit(cache=True, nogil=True, inline="always")
def _deg(x: float) -> float:
    return x * _DEG


@njit(cache=True, nogil=True, inline="always")
def max_nan(a: float, b: float) -> float:
    # np.maximum: NaN if either is NaN
    if a != a or b != b:
        return math.nan
    return a if a >= b else b


@njit(cache=True, nogil=True, inline="always")
def v_theta_scalar(theta_deg: float) -> float:
    """Cross-slope factor of eq. 9: 1 below 15 deg, 2 below 30 deg, 3 from 30 deg on."""
    if theta_deg < 15.0:
        return 1.0
    if theta_deg < 30.0:
        return 2.0
    return 3.0


@njit(cache=True, nogil=True, inline="always")
def _below(t: float, t_thr: float, thr_deg: float) -> bool:
    """``degrees(atan(t)) < thr_deg`` for ``t >= 0`` (or NaN), ``t_thr = tan(thr_deg)``:
    decided on the tangents away from the threshold, on the angle within a relative
    :data:`_MARGIN` of it (atan is monotonic and accurate to far better), so the answer is
    the angle comparison's, bit for bit, without an arctangent per move."""
    if t < t_thr * (1.0 - _MARGIN):
        return True
    if t > t_thr * (1.0 + _MARGIN):
        return False
    return _deg(math.atan(t)) < thr_deg


@njit(cache=True, nogil=True, inline="always")
def v_theta_tan(t: float) -> float:
    """:func:`v_theta_scalar` of the angle whose tangent is ``t``."""
    if _below(t, _T15, 15.0):
        return 1.0
    if _below(t, _T30, 30.0):
        return 2.0
    return 3.0


@njit(cache=True, nogil=True, inline="always")
def cross_tan(gx: float, gy: float, ux: float, uy: float) -> float:
    """Tangent of the cross slope at a cell of gradient (gx, gy) for direction (ux, uy)."""
    return abs(-gx * uy + gy * ux)


@njit(cache=True, nogil=True, inline="always")
def piece_cost(d: float, dz: float, mu_p: float, mu_q: float, t: float, weight: float, uniform_mu: float,
               tan_asc: float, tan_desc: float, tan_cross: float, max_cross: float, uniform: bool, terrain: bool,
               move_cost: int) -> tuple[float, float, bool]:
    """``(cost, energy, slope_ok)`` of one piece with cross-slope tangent ``t`` (the larger
    of the end cells'); passability of the end cells is the caller's."""
    mu_used = uniform_mu if uniform else 0.5 * (mu_p + mu_q)
    if terrain:
        w = mu_used * d + dz
        if not (w != w) and w < 0.0:
            w = 0.0
        energy = v_theta_tan(t) * weight * w
    else:
        energy = weight * mu_used * d
    # compare tangents rather than degrees so the lattice and segments agree bit for bit
    slope_ok = (dz <= tan_asc * d) and (-dz <= tan_desc * d) and _below(t, tan_cross, max_cross)
    if move_cost == MC_ENERGY:
        cost = energy
    elif move_cost == MC_PLANAR:
        cost = d
    else:
        cost = math.hypot(d, dz)
    return cost, energy, slope_ok


@njit(cache=True, nogil=True)
def piece(d: float, dz: float, mu_p: float, mu_q: float, tp: float, tq: float, weight: float, uniform_mu: float,
          tan_asc: float, tan_desc: float, tan_cross: float, max_cross: float, uniform: bool, terrain: bool,
          move_cost: int) -> tuple[float, float, bool, float, float, float]:
    """``(cost, energy, slope_ok, alpha_deg, theta_deg, mu)`` of one piece: :func:`piece_cost`
    and the angles and mean friction it implies."""
    t = max_nan(tp, tq)
    cost, energy, slope_ok = piece_cost(d, dz, mu_p, mu_q, t, weight, uniform_mu, tan_asc, tan_desc, tan_cross,
                                        max_cross, uniform, terrain, move_cost)
    return cost, energy, slope_ok, _deg(math.atan2(dz, d)), _deg(math.atan(t)), 0.5 * (mu_p + mu_q)


@njit(cache=True, nogil=True)
def stance_ok(gx: float, gy: float, ux: float, uy: float, tan_asc: float, tan_desc: float, tan_cross: float,
              max_cross: float) -> bool:
    """Slopes along (ux, uy) and across within limits at a cell of gradient (gx, gy)."""
    along = gx * ux + gy * uy
    return (along <= tan_asc) and (-along <= tan_desc) and _below(cross_tan(gx, gy, ux, uy), tan_cross, max_cross)


@njit(cache=True, nogil=True)
def pieces_array(d: Arr, dz: Arr, mu_p: Arr, mu_q: Arr, tp: Arr, tq: Arr, pass_p: Arr, pass_q: Arr, weight: float,
                 uniform_mu: float, tan_asc: float, tan_desc: float, tan_cross: float, max_cross: float, uniform: bool,
                 terrain: bool, move_cost: int, constraints: bool, cost: Arr, energy: Arr, passable: Arr,
                 slope_ok: Arr, ok: Arr, alpha: Arr, theta: Arr, mu: Arr) -> None:
    """:func:`piece` over 1-D arrays of equal length, into the output arrays."""
    for i in range(d.shape[0]):
        c, e, s_ok, a, t, m = piece(d[i], dz[i], mu_p[i], mu_q[i], tp[i], tq[i], weight, uniform_mu, tan_asc,
                                    tan_desc, tan_cross, max_cross, uniform, terrain, move_cost)
        p = pass_p[i] and pass_q[i]
        cost[i] = c
        energy[i] = e
        passable[i] = p
        slope_ok[i] = s_ok
        ok[i] = p and (s_ok or not constraints)
        alpha[i] = a
        theta[i] = t
        mu[i] = m


@njit(cache=True, nogil=True, inline="always")
def _pinched(ci: Arr, pass_lut: Arr, r: int, c: int, dr: int, dc: int) -> bool:
    """Whether the straight move from the centre of cell (r, c) by (dr, dc), both odd,
    passes at its midpoint between two impassable cells: the midpoint is a cell corner, and
    the two cells round it that the move does not enter are both impassable."""
    vr = r + (dr + 1) // 2  # the corner's row and column lines
    vc = c + (dc + 1) // 2
    if (dr > 0) == (dc > 0):  # down-right or up-left: the cells beside it are NE and SW of the corner
        return not pass_lut[ci[vr - 1, vc]] and not pass_lut[ci[vr, vc - 1]]
    return not pass_lut[ci[vr - 1, vc - 1]] and not pass_lut[ci[vr, vc]]


@njit(cache=True, nogil=True, inline="always")
def corner_cut(ci: Arr, pass_lut: Arr, r: int, c: int, dr: int, dc: int) -> bool:
    """Whether the straight move from the centre of cell (r, c) to that of (r + dr, c + dc)
    passes through a cell corner shared by two impassable cells (the corner-cutting rule:
    such a move is not allowed, so a wall of impassable cells touching at their corners
    stops every move). The move is ``g`` equal steps (a, b) (``g`` the greatest common
    divisor of ``|dr|`` and ``|dc|``); a step passes through a corner, at its midpoint,
    exactly when a and b are both odd (a diagonal step, a (1, 3) move, each cell of a
    diagonal run), and through none otherwise. The cells checked lie within the move's
    bounding box, inside the raster when its end cells are."""
    if (dr & 1) != (dc & 1):  # (one odd, one even: so are its steps)
        return False
    a = abs(dr)
    b = abs(dc)
    while b != 0:
        a, b = b, a % b
    g = a
    sr = dr // g
    sc = dc // g
    if (sr & 1) == 0 or (sc & 1) == 0:
        return False
    for i in range(g):
        if _pinched(ci, pass_lut, r + i * sr, c + i * sc, sr, sc):
            return True
    return False


@njit(cache=True, nogil=True)
def stances_array(gx: Arr, gy: Arr, ux: Arr, uy: Arr, tan_asc: float, tan_desc: float, tan_cross: float,
                  max_cross: float, out: Arr) -> None:
    """:func:`stance_ok` over 1-D arrays of equal length, into ``out``."""
    for i in range(gx.shape[0]):
        out[i] = stance_ok(gx[i], gy[i], ux[i], uy[i], tan_asc, tan_desc, tan_cross, max_cross)


@njit(cache=True, nogil=True, inline="always")
def field_move(z: Arr, ci: Arr, mu_lut: Arr, prm: Arr, flg: Arr, r: int, c: int, rq: int, cq: int, d: float,
               ux: float, uy: float, gxp: float, gyp: float, gxq: float, gyq: float) -> float:
    """Cost of the move from cell (r, c) to (rq, cq) (both passable) of length ``d``
    metres in direction (ux, uy) on a field given as its planning arrays (elevation
    ``z``, class index ``ci`` and friction lookup ``mu_lut``), the end cells' Horn
    gradients given: :func:`piece_cost` and, with constraints, the arrival stance
    (:func:`stance_ok`); ``inf`` when not allowed. ``prm``/``flg``: the parameters of
    :meth:`ompl_field.physics.Physics.kernel_params` (indices ``P_*``, ``F_*``). The
    search kernel prices its moves with it, and :func:`lattice_block` stores them."""
    tp = cross_tan(gxp, gyp, ux, uy)
    tq = cross_tan(gxq, gyq, ux, uy)
    dz = np.float64(z[rq, cq]) - np.float64(z[r, c])
    ce, _, s_ok = piece_cost(d, dz, mu_lut[ci[r, c]], mu_lut[ci[rq, cq]], max_nan(tp, tq), prm[P_WEIGHT],
                             prm[P_UMU], prm[P_TASC], prm[P_TDESC], prm[P_TCROSS], prm[P_MAXCROSS],
                             flg[F_UNIFORM] != 0, flg[F_TERRAIN] != 0, flg[F_MC])
    if flg[F_CONSTRAINTS] != 0:
        if not (s_ok and stance_ok(gxq, gyq, ux, uy, prm[P_TASC], prm[P_TDESC], prm[P_TCROSS], prm[P_MAXCROSS])):
            return np.inf
    return ce


# (no reference counting, as the search kernel: see ompl_field._astar_kernel.search_chunk;
# measured: the demo's 30 m lattice in 0.176 s instead of 0.254 s)
@njit(cache=True, nogil=True, _nrt=False)  # type: ignore[call-overload]
def lattice_block(cost: Arr, k: int, r_lo: int, r_hi: int, z: Arr, ci: Arr, mu_lut: Arr, pass_lut: Arr, prm: Arr,
                  flg: Arr) -> None:
    """Move costs in heading ``k`` from the cells of rows ``r_lo:r_hi`` into the cell-major
    ``cost[r, c, k]`` (``inf``: not allowed; moves off the raster or from or to an
    impassable cell are not allowed): :func:`field_move` per move, the function the search
    kernel prices its moves with."""
    rows, cols = z.shape
    dr = DR[k]
    dc = DC[k]
    ux = UX[k]
    uy = UY[k]
    cell_size = prm[P_CELL]
    d = cell_size * STEP[k]
    for r in range(r_lo, r_hi):
        rq = r + dr
        for c in range(cols):
            cq = c + dc
            if rq < 0 or rq >= rows or cq < 0 or cq >= cols:
                cost[r, c, k] = np.inf
                continue
            if not (pass_lut[ci[r, c]] and pass_lut[ci[rq, cq]]) or corner_cut(ci, pass_lut, r, c, dr, dc):
                cost[r, c, k] = np.inf
                continue
            gxp, gyp = horn(z, r, c, cell_size)
            gxq, gyq = horn(z, rq, cq, cell_size)
            cost[r, c, k] = field_move(z, ci, mu_lut, prm, flg, r, c, rq, cq, d, ux, uy, gxp, gyp, gxq, gyq)


@njit(cache=True, nogil=True, inline="always")
def horn(z: Arr, r: int, c: int, cell_size: float) -> tuple[float, float]:
    """Horn's gradient ``(dz/dx east, dz/dy north)`` at cell (r, c) of the planning
    elevation ``z`` (row 0 north; neighbours outside the raster replicate the edge): the
    one definition, used by the search kernel per cell and by :attr:`FieldModel.gradient`
    and :class:`ompl_field.physics.Physics` through :func:`horn_cells`."""
    rows, cols = z.shape
    r0 = r - 1 if r > 0 else 0
    r2 = r + 1 if r + 1 < rows else rows - 1
    c0 = c - 1 if c > 0 else 0
    c2 = c + 1 if c + 1 < cols else cols - 1
    a = np.float64(z[r0, c0])
    b = np.float64(z[r0, c])
    cc = np.float64(z[r0, c2])
    d = np.float64(z[r, c0])
    f = np.float64(z[r, c2])
    g = np.float64(z[r2, c0])
    h = np.float64(z[r2, c])
    i = np.float64(z[r2, c2])
    s8 = 8.0 * cell_size
    gx = ((cc + 2.0 * f + i) - (a + 2.0 * d + g)) / s8
    gy = ((a + 2.0 * b + cc) - (g + 2.0 * h + i)) / s8
    return gx, gy


@njit(cache=True, nogil=True)
def horn_cells(z: Arr, rows_idx: Arr, cols_idx: Arr, cell_size: float, gx_out: Arr, gy_out: Arr) -> None:
    """:func:`horn` at the cells ``(rows_idx[i], cols_idx[i])`` (1-D int arrays) into the outputs."""
    for i in range(rows_idx.shape[0]):
        gx, gy = horn(z, rows_idx[i], cols_idx[i], cell_size)
        gx_out[i] = gx
        gy_out[i] = gy


@njit(cache=True, nogil=True)
def horn_grid(z: Arr, cell_size: float, gx_out: Arr, gy_out: Arr) -> None:
    """:func:`horn` at every cell of ``z`` into the (rows, cols) outputs."""
    rows, cols = z.shape
    for r in range(rows):
        for c in range(cols):
            gx, gy = horn(z, r, c, cell_size)
            gx_out[r, c] = gx
            gy_out[r, c] = gy


# numba's cache of this module's functions keyed to every source compiled into them
# (ompl_field._kernel_cache: numba's own key is this file alone)
from . import lattice  # noqa: E402
from ._kernel_cache import key_to_sources  # noqa: E402
key_to_sources(globals(), [__file__, lattice.__file__])
