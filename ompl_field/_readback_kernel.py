"""Reading a finished search's route back (private; see :mod:`ompl_field.search_routes`):
from the parents (:func:`trace`) or, where a search kept none, from its costs
(:func:`descend`, :func:`descend_headings`), each move priced by the very functions the
search kernel added (:func:`price`), so a step's cost matches bit for bit.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import _physics_kernel as _pk
from ._astar_kernel import long_move
from ._kernel_records import SRC_CUBE, SRC_WEIGHTS
from ._physics_kernel import P_CELL
from ._store_kernel import gload, slot

__all__ = ["price", "trace", "descend", "descend_headings"]


@njit(cache=True, nogil=True, inline="always")
def _append(out, m, v):
    """``out[m] = v`` in a growing int64 buffer (doubled when full): ``(out, m + 1)``."""
    if m >= out.shape[0]:
        o2 = np.empty(out.shape[0] * 2, dtype=np.int64)
        o2[:m] = out[:m]
        out = o2
    out[m] = v
    return out, m + 1


@njit(cache=True, nogil=True)
def trace(keys, parent, state, heading, n_cells, nd):
    """States from the start to ``state`` (inclusive), following parents (dense store:
    ``keys`` empty; else the sparse table's)."""
    out = np.empty(64, dtype=np.int64)
    m = 0
    s = state
    start_state = n_cells * nd if heading else n_cells
    sparse = keys.shape[0] > 0
    while True:
        out, m = _append(out, m, s)
        if sparse:
            p = parent[slot(keys, s)] - 1
        else:
            p = parent[s] - 1
        if s == start_state or p < 0:
            break
        s = p
    return out[:m][::-1].copy()


@njit(cache=True, nogil=True)
def price(src, mv, r, c, rq, cq, k):
    """Cost of the forward move (r, c) -> (rq, cq) in heading k (``inf``: not allowed),
    from the same source and by the same functions as the search kernel (a call, not
    inlined: one copy of the physics for every read-back)."""
    cell_size = src.prm[P_CELL]
    if src.kind == SRC_WEIGHTS:
        return 0.5 * (np.float64(src.w[r, c]) + np.float64(src.w[rq, cq])) * mv.step[k] * cell_size
    if src.kind == SRC_CUBE:
        return src.cube[r, c, k]
    if mv.pieces[k] > 1:
        return long_move(src, mv, r, c, k)
    z, ci = src.z, src.ci
    if not (src.pass_lut[ci[r, c]] and src.pass_lut[ci[rq, cq]]):
        return np.inf
    gxp, gyp = _pk.horn(z, r, c, cell_size)
    gxq, gyq = _pk.horn(z, rq, cq, cell_size)
    return _pk.field_move(z, ci, src.mu_lut, src.prm, src.flg, r, c, rq, cq, cell_size * mv.step[k], mv.ux[k],
                          mv.uy[k], gxp, gyp, gxq, gyq)


@njit(cache=True, nogil=True)
def descend(src, mv, g, start_cell, start_allowed, end_cell, backward):
    """The cells of a least-cost route read back from the costs ``g`` of a finished search
    over cells, without parents: each step takes a neighbour whose cost plus the move's
    equals the cell's, bit for bit (``abs`` of the stored ``g``, whose sign marks closed
    cells).

    ``backward`` False: ``g`` is the forward search's (cost from ``start_cell``; the start
    slot ``g[rows * cols]``, its first moves limited by ``start_allowed``); the route is
    read from ``end_cell`` (a settled goal) back to the start. True: ``g`` is a backward
    search's cost to ``end_cell`` (the goal) and the route is read from ``start_cell``
    forward (its first move limited by ``start_allowed``). Every step lowers the cost, or
    keeps it and moves against the slope (with a positive friction a move costs 0 only
    downhill; on weight grids only moves costing more than 0 are taken), so the walk ends.
    Returns the cells from start to goal (empty if the walk got stuck or looped: the
    caller then searches again keeping parents)."""
    rows, cols = src.rows, src.cols
    use_w = src.kind == SRC_WEIGHTS
    z = src.z
    mdr, mdc = mv.dr, mv.dc
    nd = mdr.shape[0]
    n_cells = rows * cols
    out = np.empty(64, dtype=np.int64)
    v = start_cell if backward else end_cell
    out[0] = v
    m = 1
    limit = n_cells + 1
    while m <= limit:
        if backward and v == end_cell:
            break
        r = v // cols
        c = v - r * cols
        gv = abs(gload(g, v))
        nxt = -1
        if not backward:  # from the start slot first
            sr = start_cell // cols
            sc = start_cell - sr * cols
            for k in range(nd):
                if start_allowed[k] and sr + mdr[k] == r and sc + mdc[k] == c:
                    if price(src, mv, sr, sc, r, c, k) == gv:
                        nxt = -2
                    break
            if nxt == -2:
                out, m = _append(out, m, start_cell)
                break
        for k in range(nd):
            if backward:  # forward move v -> u in heading k, u = v + offset(k)
                ur = r + mdr[k]
                uc = c + mdc[k]
            else:  # forward move u -> v in heading k, u = v - offset(k)
                ur = r - mdr[k]
                uc = c - mdc[k]
            if ur < 0 or ur >= rows or uc < 0 or uc >= cols:
                continue
            u = ur * cols + uc
            gu = abs(gload(g, u))
            if not (gu < np.inf):
                continue
            if backward:
                if m == 1 and not start_allowed[k]:
                    continue
                ce = price(src, mv, r, c, ur, uc, k)
            else:
                ce = price(src, mv, ur, uc, r, c, k)
            if use_w:  # (a weight grid has no elevation: a move costing 0 ends the walk)
                ok = gu + ce == gv and ce > 0.0
            elif backward:
                ok = gu + ce == gv and (ce > 0.0 or np.float64(z[ur, uc]) < np.float64(z[r, c]))
            else:
                ok = gu + ce == gv and (ce > 0.0 or np.float64(z[ur, uc]) > np.float64(z[r, c]))
            if ok:
                nxt = u
                break
        if nxt < 0:
            return np.empty(0, dtype=np.int64)
        out, m = _append(out, m, nxt)
        v = nxt
    if m > limit:  # zero-cost moves on flat ground (a friction of 0) can loop: give up
        return np.empty(0, dtype=np.int64)
    res = out[:m].copy()
    if not backward:
        res = res[::-1].copy()
    return res


@njit(cache=True, nogil=True)
def descend_headings(src, mv, g, allowed, start_cell, start_allowed, state, backward):
    """The states of a least-cost route of a finished dense search over (cell, heading)
    states, read back from its costs ``g`` without parents, from the first move's state to
    ``state`` (a settled goal's): state (q, k) is entered only from the cell
    p = q - offset(k), so its predecessor is the start (when p is the start cell,
    ``start_allowed[k]`` and the move alone costs ``g[q, k]``) or a state (p, j) with
    ``allowed[j, k]`` whose cost plus the move's equals it, bit for bit. Every step lowers
    the cost, or keeps it and climbs back up, so the walk ends. Returns the states in
    route order (empty if the walk got stuck or looped: the caller then searches again
    keeping parents).

    ``backward``: ``g`` is the backward side of a bidirectional heading search (the
    reversed lattice: its state (q, k) is reached by the forward move from q in heading
    ``k + nd / 2``; ``allowed`` its reversed turn table; ``start_cell`` the goal); the
    states come from the goal's end to ``state``."""
    rows, cols = src.rows, src.cols
    use_w = src.kind == SRC_WEIGHTS
    z = src.z
    sh = mv.shift
    nd = 1 << sh
    mask = nd - 1
    n_cells = rows * cols
    out = np.empty(64, dtype=np.int64)
    m = 0
    s = state
    limit = n_cells * nd + 1
    while m <= limit:
        out, m = _append(out, m, s)
        q = s >> sh
        k = s & mask
        qr = q // cols
        qc = q - qr * cols
        pr = qr - mv.dr[k]
        pc = qc - mv.dc[k]
        if pr < 0 or pr >= rows or pc < 0 or pc >= cols:
            return np.empty(0, dtype=np.int64)
        gv = abs(gload(g, s))
        if backward:
            ce = price(src, mv, qr, qc, pr, pc, (k + (nd >> 1)) & mask)
        else:
            ce = price(src, mv, pr, pc, qr, qc, k)
        p = pr * cols + pc
        if use_w:
            climbs = False
        elif backward:
            climbs = np.float64(z[qr, qc]) > np.float64(z[pr, pc])
        else:
            climbs = np.float64(z[pr, pc]) > np.float64(z[qr, qc])
        if p == start_cell and start_allowed[k] and ce == gv:
            return out[:m][::-1].copy()
        if not (ce > 0.0 or climbs):
            return np.empty(0, dtype=np.int64)
        nxt = -1
        for j in range(nd):
            if allowed[j, k]:
                gp = abs(gload(g, (p << sh) + j))
                if gp < np.inf and gp + ce == gv:
                    nxt = (p << sh) + j
                    break
        if nxt < 0:
            return np.empty(0, dtype=np.int64)
        s = nxt
    return np.empty(0, dtype=np.int64)


# numba's cache keyed to every source compiled in (ompl_field._kernel_cache)
from . import _astar_kernel, _kernel_cache, _kernel_records, _segment_kernel, _store_kernel  # noqa: E402
_kernel_cache.key_to_sources(globals(), [__file__, _astar_kernel.__file__, _pk.__file__, _segment_kernel.__file__,
                                         _store_kernel.__file__, _kernel_records.__file__])
