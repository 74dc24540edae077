"""The compiled A* / Dijkstra kernel (private; the searches of :mod:`ompl_field.search`
drive it).

Grid rules: a move set of ``nd = 1 << shift`` moves (:class:`~ompl_field._kernel_records.MoveSet`;
move ``k`` reversed is move ``(k + nd / 2) % nd``, :mod:`ompl_field.move_sets`). A state is
a cell, or ``cell * nd + arrival heading`` in a search over (cell, heading). The start is
an extra state (``n_cells * nd``, resp. ``n_cells``) with no arrival heading: only its
moves are limited by ``start_allowed``; the start cell reached again later is an ordinary
state. Move costs come from the :class:`~ompl_field._kernel_records.CostSource`, computed
when a move is relaxed: on the field by the compiled physics the validators and
objectives run (:func:`ompl_field._physics_kernel.field_move`, long moves by
:func:`ompl_field._segment_kernel.move_cost`), so a move costs here exactly what its motion
costs there.

The kernel runs at most ``max_expansions`` expansions per call and keeps all of its state
in the arrays it is handed, so the caller can check a termination condition between calls
and resume.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from . import _physics_kernel as _pk
from . import _segment_kernel as _sk
from ._kernel_records import H_BIDIR, H_EUCLID, H_LINEAR, H_NONE, H_PAPER, H_TABLE  # noqa: F401
from ._kernel_records import SRC_CUBE, SRC_FIELD, SRC_WEIGHTS  # noqa: F401
from ._physics_kernel import F_CONSTRAINTS, F_MC, F_TERRAIN, F_UNIFORM, P_CELL  # noqa: F401
from ._physics_kernel import P_MAXCROSS, P_TASC, P_TCROSS, P_TDESC, P_UMU, P_WEIGHT  # noqa: F401
from ._queue_kernel import C_BIG, C_CNT, C_HW, bit_count, cal_next, cal_push, cal_refill, cal_split, heap3_pop
from ._queue_kernel import heap_pop, heap_push, lowest_bit
from ._store_kernel import INF_BITS, ZERO_BITS, gload, gstore, slot  # noqa: F401
from .lattice import DC, DR, STEP  # noqa: F401  (re-exported: the 8-move set)

RUNNING, DONE, EXHAUSTED, GROW, GROW_STORE, GROW_POOL = 0, 1, 2, 3, 4, 5
M_MU, M_TOP, M_FWD, M_BWD, M_OR, M_OC, M_XC, M_XB = range(8)  # the slots of a bidirectional search's ``meet``
SEEN_SHIFT = 9  # a bidirectional search's ``seen`` has a flag per 2**9 states: a 4 KiB page of costs
_SQRT2M1 = math.sqrt(2.0) - 1.0


@njit(cache=True, nogil=True, inline="always")
def _h(hmode, h_a, h_b, z, zg, r, c, gr, gc, cell_size, edge_cost, step_k):
    """The heuristics other than ``H_LINEAR`` (written out in :func:`search_chunk`'s loop),
    ``H_TABLE`` and ``H_BIDIR``: the straight-line bound (``H_EUCLID``), the paper's eq. 5,
    or none."""
    if hmode == H_EUCLID:
        return _bound(False, h_a, h_b, z, zg, r, c, gr, gc, cell_size)
    if hmode == H_PAPER:
        dist = math.hypot(r - gr, c - gc) * cell_size
        return edge_cost / (step_k * cell_size) * dist
    return 0.0


@njit(cache=True, nogil=True, inline="always")
def _dist(octile, r, c, tr, tc):
    """The length in cells of the shortest route from cell (r, c) to (tr, tc): octile
    (``octile``: the 8 moves) or the straight line (longer moves cut an octile's corners)."""
    adr = abs(r - tr)
    adc = abs(c - tc)
    if octile:
        return adr + _SQRT2M1 * adc if adr > adc else adc + _SQRT2M1 * adr
    return math.sqrt(float(adr * adr + adc * adc))


@njit(cache=True, nogil=True, inline="always")
def _bound(octile, h_a, h_b, z, zt, r, c, tr, tc, cell_size):
    """The ``H_LINEAR`` / ``H_EUCLID`` bound from cell (r, c) to cell (tr, tc) of
    elevation ``zt``: ``max(0, h_a * distance + h_b * (zt - z[r, c]))`` (:func:`_dist`)."""
    v = h_a * _dist(octile, r, c, tr, tc) * cell_size
    if h_b != 0.0:
        v += h_b * (zt - np.float64(z[r, c]))
    return v if v > 0.0 else 0.0


@njit(cache=True, nogil=True, inline="always")
def _potential(octile, h_a, h_b, z, zg, zo, r, c, goal_r, goal_c, orr, occ, cell_size,
               reverse):
    """A bidirectional side's key offset at cell (r, c): half of (the bound to its goal
    minus the bound from its own start (orr, occ), of elevation ``zo``); both bounds are
    :func:`_bound`'s (written out: one test of ``h_b`` for both), the climb counted along
    the forward direction (``reverse``: this side runs backward)."""
    to_goal = h_a * _dist(octile, r, c, goal_r, goal_c) * cell_size
    from_start = h_a * _dist(octile, r, c, orr, occ) * cell_size
    if h_b != 0.0:
        zq = np.float64(z[r, c])
        if reverse:  # own goal = the route's start, own start = the route's goal
            to_goal += h_b * (zq - zg)
            from_start += h_b * (zo - zq)
        else:
            to_goal += h_b * (zg - zq)
            from_start += h_b * (zq - zo)
    if to_goal < 0.0:
        to_goal = 0.0
    if from_start < 0.0:
        from_start = 0.0
    return 0.5 * (to_goal - from_start)


@njit(cache=True, nogil=True, inline="always")
def _record_meet(meet, mu, via, fwd_state, bwd_state):
    """``min(mu, via)``; when ``via`` is less, it is a bidirectional search's new best
    route (``meet``'s ``M_MU``, ``M_FWD``, ``M_BWD``)."""
    if via < mu:
        meet[M_MU] = via
        meet[M_FWD] = fwd_state
        meet[M_BWD] = bwd_state
        return via
    return mu


@njit(cache=True, nogil=True, inline="always")
def long_move(src, mv, r, c, k):
    """:func:`ompl_field._segment_kernel.move_cost` of move k from cell (r, c) on the field."""
    prm, flg = src.prm, src.flg
    return _sk.move_cost(src.z, src.ci, src.mu_lut, src.pass_lut, r, c, mv.dr[k], mv.dc[k], mv.ux[k], mv.uy[k],
                         mv.step[k], mv.pieces[k], mv.cross[k], mv.n_cross[k], prm[P_CELL], src.geo[0], src.geo[1],
                         prm[P_WEIGHT], prm[P_UMU], prm[P_TASC], prm[P_TDESC], prm[P_TCROSS], prm[P_MAXCROSS],
                         flg[F_UNIFORM] != 0, flg[F_TERRAIN] != 0, flg[F_MC], flg[F_CONSTRAINTS] != 0)


# ``_nrt=False``: no reference counting in the kernel (it allocates nothing; the turn
# table's bits come in as ``abits``), so numba wraps no inlined helper that takes an array
# in an atomic incref/decref pair. (The ignore: numba's type stubs do not list ``_nrt``.)
@njit(cache=True, nogil=True, error_model="numpy", _nrt=False)  # type: ignore[call-overload]
def search_chunk(src, mv_, qy, st, mt, settled, max_expansions):
    """Advance the search by at most ``max_expansions`` expansions; returns the status.

    ``src``, ``mv_``, ``qy``, ``st``, ``mt``: the :mod:`ompl_field._kernel_records` (cost
    source, move set, query, store, meeting); ``settled[i]``: the state that settled goal
    i (-1: none yet). What a record leaves empty is not used (each test is made at run
    time, branches the processor predicts: one compiled variant for every search of a
    source kind).

    - Costs: ``g`` in the stored form of :mod:`ompl_field._store_kernel`; a closed state
      has its sign bit set (never reopened). ``parent`` holds each parent state + 1.
      ``stop_key``: a search whose next key exceeds it stops (DONE).
    - ``cover`` (dense heading store only): bit k of ``cover[cell]`` is set once an
      expanded state of the cell relaxed move k. A state (q, k) is entered only from the
      cell q - offset(k), whose states share one heuristic value: the first arrival's cost
      is final, and a state whose allowed moves are all covered is not pushed (a goal's
      states are) or not expanded.
    - ``g_other`` (``H_BIDIR``): one side of a bidirectional search (forward from the
      start, or ``reverse`` from the goal), run in turns by the caller. ``meet`` holds the
      best route through a state reached by both sides (``M_MU``, ``M_FWD``, ``M_BWD``),
      the opposite heap's least key (``M_TOP``), this side's start (``M_OR``, ``M_OC``)
      and, in a heading search, the other side's start cell and the moves it allows as
      bits (``M_XC``, ``M_XB``). Both sides run A* on the average potential
      ``(pi_goal - pi_start) / 2``; DONE once the next key plus ``M_TOP`` reaches ``M_MU``.
      ``seen``: a flag per page of costs each side wrote; the other side's cost of a state
      is read only on a page flagged so.
    - ``cal`` (with ``cover``): the calendar queue of :mod:`ompl_field._queue_kernel`; the
      heap then holds its current bucket as (key, state, cost) triples, each state pushed
      once with its final cost.

    ``counters`` = [heap size, settled goals, expansions, states in the sparse table].
    Returns ``RUNNING``, ``DONE``, ``EXHAUSTED``, or asks the caller to grow an array and
    call again: ``GROW`` (the heap: same first ``counters[0]`` entries), ``GROW_STORE``
    (the sparse table: :func:`~ompl_field._store_kernel.rehash`), ``GROW_POOL`` (the
    calendar's pool).
    """
    cube, w, z, ci, mu_lut, pass_lut, prm, flg, geo = (src.cube, src.w, src.z, src.ci, src.mu_lut, src.pass_lut,
                                                       src.prm, src.flg, src.geo)
    rows, cols = src.rows, src.cols
    use_w = src.kind == SRC_WEIGHTS
    use_cube = src.kind == SRC_CUBE
    mdr, mdc, mux, muy, mstep, sh, mpieces = mv_.dr, mv_.dc, mv_.ux, mv_.uy, mv_.step, mv_.shift, mv_.pieces
    heading, abits, start_cell, start_allowed = qy.heading, qy.abits, qy.start_cell, qy.start_allowed
    single_goal, goal_id, n_goals, goal_r, goal_c = qy.single_goal, qy.goal_id, qy.n_goals, qy.goal_r, qy.goal_c
    hmode, h_a, h_b, ht, stop_key, reverse = qy.hmode, qy.h_a, qy.h_b, qy.ht, qy.stop_key, qy.reverse
    has_goal_id = goal_id.shape[0] > 0
    use_ht = hmode == H_TABLE
    keys, g, parent, heap, counters, cover, cal, slab, pool = st
    sparse = keys.shape[0] > 0
    track = parent.shape[0] > 0
    use_cover = cover.shape[0] > 0
    use_cal = cal.shape[0] > 0
    g_other, meet, seen = mt
    bidir = g_other.shape[0] > 0
    octile = mv_.octile  # the octile distance bounds its routes (the 8 moves)
    nd = 1 << sh
    mask = nd - 1
    half = nd >> 1
    n_cells = rows * cols
    start_state = n_cells * nd if heading else n_cells
    n = counters[0]
    zg = np.float64(z[goal_r, goal_c]) if h_b != 0.0 else 0.0
    cap = heap.shape[0] >> 1
    cell_size = prm[P_CELL]
    reach = 1  # the longest move's offset, in cells
    for k in range(nd):
        reach = max(reach, abs(mdr[k]), abs(mdc[k]))
    sbits = 0  # the moves the start allows, as bits (abits: each arrival heading's)
    for k in range(nd):
        if start_allowed[k]:
            sbits |= 1 << k
    mu = np.inf  # a bidirectional side's meet, in locals (written back when it improves)
    top_o = np.inf
    orr = 0
    occ = 0
    zo = 0.0
    own_row = 1 if reverse else 0
    other_row = 1 - own_row
    x_cell = -1  # a bidirectional heading search's other side: its start cell, the moves it allows as bits, its slot
    x_bits = 0
    x_state = start_state
    if bidir:
        mu = meet[M_MU]
        top_o = meet[M_TOP]
        orr = np.int64(meet[M_OR])
        occ = np.int64(meet[M_OC])
        x_cell = np.int64(meet[M_XC])
        x_bits = np.int64(meet[M_XB])
        if h_b != 0.0:
            zo = np.float64(z[orr, occ])
    done = 0
    while done < max_expansions:
        if use_cal:  # the full heading search's calendar queue: the heap is its current bucket
            if n == 0 and cal[C_CNT] == 0:
                counters[0] = n
                counters[2] += done
                return EXHAUSTED
            if n + nd + cal[C_CNT] > heap.shape[0] // 3:  # (a refill may move every entry into the heap)
                counters[0] = n
                counters[2] += done
                return GROW
            if 4 * (cal[C_HW] + cal[C_CNT] + n + nd) > pool.shape[0]:  # (a rescaling moves every entry there)
                counters[0] = n
                counters[2] += done
                return GROW_POOL
            if n == 0:  # (the common next bucket inlined; the rest calls, not inlined: the loop's code stays small)
                n = cal_next(heap, n, cal, slab)
                if n == 0:
                    n = cal_refill(heap, n, cal, slab, pool)
            elif n > cal[C_BIG]:
                n = cal_split(heap, n, cal, slab, pool)
            fk, s, gs, n = heap3_pop(heap, n)
            si = s
            if fk > stop_key:
                counters[0] = n
                counters[2] += done
                return DONE
            if bidir:
                if fk + top_o >= mu:  # no cheaper route than meet's is left
                    counters[0] = n
                    counters[2] += done
                    return DONE
        else:
            if n == 0:
                counters[0] = n
                counters[2] += done
                return EXHAUSTED
            if n + nd > cap:  # an expansion pushes at most nd: the caller grows the heap
                counters[0] = n
                counters[2] += done
                return GROW
            if sparse:
                if 2 * (counters[3] + nd) > keys.shape[0]:  # load factor <= 1/2
                    counters[0] = n
                    counters[2] += done
                    return GROW_STORE
            fk, s, n = heap_pop(heap, n)
            if sparse:
                si = slot(keys, s)
            else:
                si = s
            gs = gload(g, si)
            if math.copysign(1.0, gs) < 0.0:  # closed already (a stale entry)
                continue
            if fk > stop_key:  # every open state's cost is above stop_key (the search is over)
                counters[0] = n
                counters[2] += done
                return DONE
            if bidir:
                if fk + top_o >= mu:  # no cheaper route than meet's is left
                    counters[0] = n
                    counters[2] += done
                    return DONE
            gstore(g, si, -gs)
        done += 1
        at_start = s == start_state
        if at_start:
            cell = start_cell
            hk = -1
        elif heading:
            cell = s >> sh
            hk = s & mask
        else:
            cell = s
            hk = -1
        if not at_start:
            if single_goal >= 0:
                gid = 0 if cell == single_goal else -1
            elif has_goal_id:
                gid = goal_id[cell]
            else:
                gid = -1
            if gid >= 0 and settled[gid] < 0:
                settled[gid] = s
                counters[1] += 1
                if counters[1] >= n_goals:
                    counters[0] = n
                    counters[2] += done
                    return DONE
        if bidir and not heading and seen[other_row, cell >> SEEN_SHIFT]:  # a route through this cell
            via = gs + abs(gload(g_other, cell))
            mu = _record_meet(meet, mu, via, cell if reverse else s, s if reverse else cell)
        todo = 0  # with ``cover``: the moves still to relax, as bits
        if use_cover:
            covered = np.int64(cover[cell])
            todo = (sbits if at_start else abits[hk]) & ~covered
            if todo == 0:  # every move it allows is final already
                continue
            cover[cell] = covered | todo
        r = cell // cols
        c = cell - r * cols
        interior = r >= reach and c >= reach and r < rows - reach and c < cols - reach
        gxp = 0.0
        gyp = 0.0
        p_ok = True
        wp = 0.0
        if use_w:
            wp = np.float64(w[r, c])
        elif not use_cube:
            gxp, gyp = _pk.horn(z, r, c, cell_size)
            p_ok = pass_lut[ci[r, c]]
        # a search over (cell, heading) states takes its moves from a bit mask, lowest first
        # (no branch per move left out: the full search relaxes about 1.4 of 8 an expansion);
        # one over cells, all nd in turn
        mv = todo if use_cover else (abits[hk] if hk >= 0 else sbits)
        for it in range(bit_count(mv) if heading else nd):
            if heading:
                k = lowest_bit(mv)
                mv &= mv - 1
            else:
                k = it
                if at_start and not start_allowed[k]:
                    continue
            rq = r + mdr[k]
            cq = c + mdc[k]
            if not interior:
                if rq < 0 or rq >= rows or cq < 0 or cq >= cols:
                    continue
            q = rq * cols + cq
            ns = (q << sh) + k if heading else q
            if sparse:
                nsi = slot(keys, ns)
            else:
                nsi = ns
            gq = gload(g, nsi)
            if math.copysign(1.0, gq) < 0.0:  # closed: no need to price the move
                continue
            if heading and hmode != H_PAPER and gq < np.inf:
                # (q, k) is entered only from this cell, whose states share one heuristic
                # value, so they are expanded in the order of their costs: the one that
                # reached (q, k) first cost no more than this one, and its cost is final
                continue
            if use_cover:
                if abits[k] & ~np.int64(cover[q]) == 0:  # every move (q, k) allows is final already
                    if single_goal >= 0:
                        if q != single_goal:
                            continue
                    elif not has_goal_id or goal_id[q] < 0:
                        continue
            if use_w:
                ce = 0.5 * (wp + np.float64(w[rq, cq])) * mstep[k] * cell_size
            elif use_cube:
                ce = cube[rq, cq, (k + half) & mask] if reverse else cube[r, c, k]
            elif mpieces[k] > 1:  # a long move: the continuous segment physics of its motion
                if reverse:  # the forward move (rq, cq) -> (r, c)
                    ce = long_move(src, mv_, rq, cq, (k + half) & mask)
                else:
                    ce = long_move(src, mv_, r, c, k)
            else:
                if not (p_ok and pass_lut[ci[rq, cq]]):
                    continue
                gxq, gyq = _pk.horn(z, rq, cq, cell_size)
                # one call site for both directions (the physics is inlined once): the
                # reversed search prices the forward move (rq, cq) -> (r, c)
                if reverse:
                    kf = (k + half) & mask
                    ar, ac, br, bc = rq, cq, r, c
                    gxa, gya, gxb, gyb = gxq, gyq, gxp, gyp
                else:
                    kf = k
                    ar, ac, br, bc = r, c, rq, cq
                    gxa, gya, gxb, gyb = gxp, gyp, gxq, gyq
                ce = _pk.field_move(z, ci, mu_lut, prm, flg, ar, ac, br, bc, cell_size * mstep[kf], mux[kf], muy[kf],
                                    gxa, gya, gxb, gyb)
            if not (ce < np.inf):
                continue
            ng = gs + ce
            if ng < gq:
                if use_ht:
                    hv = ht[rq, cq]
                    if not (hv < np.inf):
                        continue
                elif hmode == H_LINEAR:  # (written out, not through :func:`_h`: the hot case)
                    hv = _bound(True, h_a, h_b, z, zg, rq, cq, goal_r, goal_c, cell_size)
                elif bidir:
                    hv = _potential(octile, h_a, h_b, z, zg, zo, rq, cq, goal_r, goal_c, orr, occ, cell_size, reverse)
                else:
                    hv = _h(hmode, h_a, h_b, z, zg, rq, cq, goal_r, goal_c, cell_size, ce, mstep[k])
                if sparse:
                    if keys[nsi] < 0:
                        keys[nsi] = ns
                        counters[3] += 1
                gstore(g, nsi, ng)
                if track:
                    parent[nsi] = s + 1  # (stored + 1: zeros = no parent)
                if bidir:
                    seen[own_row, nsi >> SEEN_SHIFT] = 1
                    if heading:
                        if q == x_cell and (x_bits >> ((k + half) & mask)) & 1:  # the other side's start: a route
                            if reverse:
                                mu = _record_meet(meet, mu, ng, x_state, ns)
                            else:
                                mu = _record_meet(meet, mu, ng, ns, x_state)
                        if seen[other_row, nsi >> SEEN_SHIFT]:  # routes on through the other side's states of q
                            b0 = q << sh
                            bk = abits[k]
                            for y in range(nd):
                                if (bk >> y) & 1:
                                    so = b0 + ((y + half) & mask)
                                    go = abs(gload(g_other, so))
                                    if go < np.inf:
                                        if reverse:
                                            mu = _record_meet(meet, mu, ng + go, so, ns)
                                        else:
                                            mu = _record_meet(meet, mu, ng + go, ns, so)
                    elif seen[other_row, nsi >> SEEN_SHIFT]:  # a route through q (the same cell on both sides)
                        mu = _record_meet(meet, mu, ng + abs(gload(g_other, nsi)), ns, ns)
                    if ng + hv + top_o >= mu:  # no route through (q, this cost) can beat meet's
                        continue
                if use_cover:  # pushed only if it may relax a move no cheaper state of q will
                    u = np.int64(cover[q])
                    if abits[k] & ~u != 0:
                        b0 = q << sh
                        for j in range(nd):
                            if j != k and abs(gload(g, b0 + j)) <= ng:
                                u |= abits[j]
                    if abits[k] & ~u == 0:  # (a goal's states are all pushed: one of them settles it)
                        if single_goal >= 0:
                            if q != single_goal:
                                continue
                        elif not has_goal_id or goal_id[q] < 0:
                            continue
                if use_cal:
                    n = cal_push(heap, n, cal, slab, pool, ng + hv, ns, ng)
                else:
                    n = heap_push(heap, n, ng + hv, ns)
    counters[0] = n
    counters[2] += done
    return RUNNING


def turn_bits(allowed: Any, nd: int) -> np.ndarray:
    """:func:`search_chunk`'s ``abits``: the moves each arrival heading of the turn table
    ``allowed`` allows, as bits (zeros when ``allowed`` is None)."""
    if allowed is None:
        return np.zeros(nd, dtype=np.int64)
    return (np.asarray(allowed, dtype=np.int64) << np.arange(nd, dtype=np.int64)).sum(axis=1)


# numba's cache of this module's functions keyed to every source compiled into them
# (ompl_field._kernel_cache: numba's own key is this file alone)
from . import _kernel_cache, _kernel_records, _queue_kernel, _store_kernel, lattice  # noqa: E402
_kernel_cache.key_to_sources(globals(), [__file__, _pk.__file__, _sk.__file__, _queue_kernel.__file__,
                                         _store_kernel.__file__, _kernel_records.__file__, lattice.__file__])
