"""Compiled A* / Dijkstra kernel on plain arrays (private; the searches of
:mod:`ompl_field.search` drive it).

Grid rules: a move set of ``nd = 1 << sh`` moves ``(mdr[k], mdc[k])`` (its sizes, all
powers of two: :mod:`ompl_field.move_sets`) of length ``mstep[k]`` cells and unit
direction ``(mux[k], muy[k])`` (the 8 of :mod:`ompl_field.lattice`: 0..7 = E, NE, N, NW,
W, SW, S, SE; row 0 is north; move ``k`` reversed is move ``(k + nd / 2) % nd``). A state
is a cell (``heading=False``) or ``cell * nd + arrival heading`` (``heading=True``). The
start is an extra state (``n_cells * nd``, resp. ``n_cells``) with no arrival heading:
only its moves are limited by ``start_allowed``; the start cell reached again later is an
ordinary state.

Move costs come from one of three sources (``src``), computed when a move is relaxed:

- ``SRC_FIELD``: the segment physics of :mod:`ompl_field._physics_kernel` on the field's
  planning arrays (elevation ``z``, class index ``ci`` with the friction and passability
  lookup tables, Horn's gradient per cell by :func:`~ompl_field._physics_kernel.horn`):
  the very functions the validators and objectives run, so a move costs here exactly
  what its motion costs there; nothing is stored per move;
- ``SRC_CUBE``: a stored cell-major ``cube[r, c, k]`` (``inf`` = not allowed), as
  :meth:`ompl_field.Physics.lattice` builds it;
- ``SRC_WEIGHTS``: ``(w[p] + w[q]) / 2 * length`` on a weight grid (scikit-image
  ``MCP_Geometric``'s isotropic model).

The kernel runs at most ``max_expansions`` expansions per call and keeps all of its
state in the arrays it is handed, so the caller can check a termination condition
between calls and resume.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit, types
from numba.extending import overload

from . import _physics_kernel as _pk
from . import _segment_kernel as _sk
from ._queue_kernel import C_BIG, C_CNT, C_HW, as_bits, as_f64, bit_count, cal_next, cal_push, cal_refill, cal_split
from ._queue_kernel import heap3_pop, heap_pop, heap_push, lowest_bit
from ._kernel_records import H_BIDIR, H_EUCLID, H_LINEAR, H_NONE, H_PAPER, H_TABLE  # noqa: F401
from ._kernel_records import SRC_CUBE, SRC_FIELD, SRC_WEIGHTS  # noqa: F401
from .lattice import DC, DR, STEP  # noqa: F401  (re-exported: the 8-move set)

RUNNING, DONE, EXHAUSTED, GROW, GROW_STORE, GROW_POOL = 0, 1, 2, 3, 4, 5
M_MU, M_TOP, M_FWD, M_BWD, M_OR, M_OC, M_XC, M_XB = range(8)  # the slots of a bidirectional search's ``meet``
SEEN_SHIFT = 9  # a bidirectional search's ``seen`` has a flag per 2**9 states: a 4 KiB page of costs
from ._physics_kernel import F_CONSTRAINTS, F_MC, F_TERRAIN, F_UNIFORM, P_CELL  # noqa: F401,E402
from ._physics_kernel import P_MAXCROSS, P_TASC, P_TCROSS, P_TDESC, P_UMU, P_WEIGHT  # noqa: F401,E402
_SQRT2M1 = math.sqrt(2.0) - 1.0

# A state's cost is stored as the bits of the float64 XOR those of +inf (in int64 arrays):
# a state not reached is all zero bits, so a store of zeros takes memory only for the pages
# the search touches. The sign bit (closed) is kept as it is.
INF_BITS = 0x7FF0000000000000
ZERO_BITS = INF_BITS  # the stored form of a cost of 0.0


@njit(cache=True, nogil=True, inline="always")
def _gload(g, i):
    """The cost stored at ``g[i]`` (``inf``: not reached; the sign bit set: closed)."""
    return as_f64(g[i] ^ INF_BITS)


@njit(cache=True, nogil=True, inline="always")
def _gstore(g, i, v):
    g[i] = as_bits(v) ^ INF_BITS


@njit(cache=True, nogil=True, inline="always")
def _h(hmode, h_a, h_b, z, zg, r, c, gr, gc, cell_size, edge_cost, step_k):
    """The heuristics other than ``H_LINEAR`` (:func:`_bound`, written out in
    :func:`search_chunk`'s loop: the hot case), ``H_TABLE`` and ``H_BIDIR``: the straight-line bound (``H_EUCLID``), the
    paper's eq. 5, or none."""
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
def _potential(nd, h_a, h_b, z, zg, zo, r, c, goal_r, goal_c, orr, occ, cell_size, reverse):
    """A bidirectional side's key offset at cell (r, c): half of (the bound to its goal
    minus the bound from its own start (orr, occ), of elevation ``zo``); both bounds are
    :func:`_bound`'s (written out: one test of ``h_b`` for both), the climb counted along
    the forward direction (``reverse``: this side runs backward)."""
    to_goal = h_a * _dist(nd == 8, r, c, goal_r, goal_c) * cell_size
    from_start = h_a * _dist(nd == 8, r, c, orr, occ) * cell_size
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
def _long_move(fa, mv, r, c, k):
    """:func:`ompl_field._segment_kernel.move_cost` of move k from cell (r, c) (``fa`` a
    :class:`ompl_field._kernel_records.FieldArrays`, ``mv`` a :class:`MoveSet`)."""
    z, ci, mu_lut, pass_lut, prm, flg, geo = fa
    mdr, mdc, mux, muy, mstep = mv.dr, mv.dc, mv.ux, mv.uy, mv.step
    mpieces, mcross, mncross = mv.pieces, mv.cross, mv.n_cross
    return _sk.move_cost(z, ci, mu_lut, pass_lut, r, c, mdr[k], mdc[k], mux[k], muy[k], mstep[k], mpieces[k], mcross[k],
                         mncross[k], prm[P_CELL], geo[0], geo[1], prm[P_WEIGHT], prm[P_UMU], prm[P_TASC], prm[P_TDESC],
                         prm[P_TCROSS], prm[P_MAXCROSS], flg[F_UNIFORM] != 0, flg[F_TERRAIN] != 0, flg[F_MC],
                         flg[F_CONSTRAINTS] != 0)


@njit(cache=True, nogil=True, inline="always")
def _slot(keys, s):
    """Slot of state ``s`` in the open-addressing table ``keys`` (linear probing; -1 =
    empty): where it is, or the empty slot where it goes."""
    m = keys.shape[0] - 1  # a power of two minus one
    i = ((s ^ (s >> 16)) * 73244475) & m
    while True:
        k = keys[i]
        if k == s or k == -1:
            return i
        i = (i + 1) & m


@njit(cache=True, nogil=True)
def rehash(keys, g, parent, new_keys, new_g, new_parent):
    """Move a sparse state table into larger arrays (fresh: keys -1, g zeros)."""
    for i in range(keys.shape[0]):
        k = keys[i]
        if k >= 0:
            j = _slot(new_keys, k)
            new_keys[j] = k
            new_g[j] = g[i]
            if parent is not None:
                new_parent[j] = parent[i]


def _keep_parent(parent: Any, i: int, s: int, k: int) -> None:
    """``parent[i] = s + 1``, the parent state + 1; in an int8 or int16 ``parent`` (a
    search over cells that keeps its arrival moves only: 1 or 2 bytes a cell, not 4)
    ``k + 1``, the arrival move + 1. Chosen when the kernel is compiled (:func:`_keep_parent_impl`)."""
    raise NotImplementedError("compiled code only")


@overload(_keep_parent, inline="always")
def _keep_parent_impl(parent: Any, i: Any, s: Any, k: Any) -> Any:
    if isinstance(parent, types.Array) and parent.dtype in (types.int8, types.int16):
        def moves(parent: Any, i: Any, s: Any, k: Any) -> None:
            parent[i] = k + 1
        return moves

    def states(parent: Any, i: Any, s: Any, k: Any) -> None:
        parent[i] = s + 1
    return states


@njit(cache=True, nogil=True)
def _corner_cut(ci, pass_lut, r, c, dr, dc):
    """:func:`ompl_field._physics_kernel.corner_cut`, called (not inlined: the moves other
    than the unit diagonals that may pass a corner are rare, their loop stays out of the
    kernel's)."""
    return _pk.corner_cut(ci, pass_lut, r, c, dr, dc)


# ``_nrt=False``: no reference counting in the kernel (it allocates nothing; the turn
# table's bits come in as ``abits``), so numba wraps no inlined helper that takes an array
# in an atomic incref/decref pair. (The ignore: numba's type stubs do not list ``_nrt``.)
@njit(cache=True, nogil=True, error_model="numpy", _nrt=False)  # type: ignore[call-overload]
def search_chunk(cube, w, fa, move_set, query, allowed, goal_id, ht, keys, g, parent, heap, counters, settled,
                 start_allowed, cover, g_other, meet, seen, abits, cal, slab, pool):
    """Advance the search by at most ``max_expansions`` expansions; returns the status.

    ``query``: the query's scalars (a :class:`ompl_field._kernel_records.Query`): the grid's
    ``rows``, ``cols``, ``n_goals``, ``hmode``, ``h_a``, ``h_b``, ``goal_r``, ``goal_c``,
    ``stop_key``, ``max_expansions``, ``start_cell``, ``single_goal``, ``reverse``.
    Inputs that are None select a variant at compile time (numba prunes the branches on
    ``is None``): each combination is its own machine code, with no test of the mode per
    move. Cost source: ``w`` (weights) if not None, else ``cube`` if not None, else the
    field's arrays ``fa`` (a :class:`ompl_field._kernel_records.FieldArrays`; ``geo`` the
    raster's left and top edges for long moves, ``move_set.pieces[k] > 1``). ``fa.z`` is also
    the elevation of the heuristics' climb term, ``fa.prm[P_CELL]`` the cell size in every
    mode. ``move_set``: the move set (:class:`ompl_field._kernel_records.MoveSet`).

    - ``allowed`` None: a search over cells; else the (nd, nd) turn table ``[arrival,
      next]`` of a search over (cell, heading), ``abits`` its rows as bits
      (:func:`turn_bits`). ``start_allowed[k]``: whether the first move may go in k.
    - Goals: ``single_goal`` >= 0 is the only goal's cell, else ``goal_id`` per cell
      (``n_goals`` of them); ``settled[i]`` the state that settled goal i. ``hmode`` the
      heuristic (``H_*``; ``ht`` the per-cell table of ``H_TABLE``, ``inf`` prunes).
      ``stop_key``: a search whose next key exceeds it stops (DONE). ``reverse``: the
      reversed lattice (a backward search from the seeds).
    - Store: dense (``keys`` None) or an open-addressing table (:func:`rehash`); ``g`` the
      costs in their stored form (:data:`INF_BITS`; a closed state's sign bit set, never
      reopened); ``parent`` each parent state + 1 (int8 / int16, a search over cells: the
      arrival move + 1; None: not kept, the route is read back
      from the costs by :func:`descend`, :func:`descend_headings`).
    - ``cover`` (a dense heading store): bit k of ``cover[cell]`` set once an expanded
      state of the cell relaxed move k. A state (q, k) is entered only from q - offset(k),
      whose states share one heuristic value: the first arrival's cost is final, and a
      state whose allowed moves are all covered is not pushed (a goal's are) or expanded.
    - ``g_other`` (``H_BIDIR``): one side of a search from both ends, run in turns by the
      caller; ``meet`` holds the best route through a state both sides reached (``M_MU``,
      ``M_FWD``, ``M_BWD``), the opposite heap's least key (``M_TOP``), this side's start
      (``M_OR``, ``M_OC``) and, over headings, the other side's start cell and the moves
      it allows as bits (``M_XC``, ``M_XB``). Both sides run A* on the average potential
      ``(pi_goal - pi_start) / 2``; DONE once the next key plus ``M_TOP`` reaches
      ``M_MU``. ``seen``: a flag per page of costs each side wrote; the other side's cost
      of a state is read only on a page flagged so.
    - ``cal``, ``slab``, ``pool`` (with ``cover``): the calendar queue of
      :mod:`ompl_field._queue_kernel`, the heap then its current bucket as (key, state,
      cost) triples, each state pushed once with its final cost.

    ``counters`` = [heap size, settled goals, expansions, states in the sparse table].
    Returns ``RUNNING``, ``DONE``, ``EXHAUSTED``, or asks the caller to grow an array and
    call again: ``GROW`` (the heap, same first ``counters[0]`` entries), ``GROW_STORE``
    (the sparse table: :func:`rehash`), ``GROW_POOL`` (the calendar's pool).
    """
    z, ci, mu_lut, pass_lut, prm, flg, geo = fa
    mdr, mdc, mux, muy, mstep = move_set.dr, move_set.dc, move_set.ux, move_set.uy, move_set.step
    mpieces, mcross, mncross, sh = move_set.pieces, move_set.cross, move_set.n_cross, move_set.shift
    (rows, cols, n_goals, hmode, h_a, h_b, goal_r, goal_c, stop_key, max_expansions, start_cell, single_goal,
     reverse) = query
    nd = 1 << sh
    mask = nd - 1
    half = nd >> 1
    n_cells = rows * cols
    heading = allowed is not None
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
    # the moves the corner-cutting rule (:func:`ompl_field._physics_kernel.corner_cut`) is
    # checked for, as bits: the unit diagonals (the corner they pass is that of the two
    # cells beside them, (r, c + dc) and (r + dr, c)) and the other moves whose offsets are
    # both odd or both even (corner_cut is False for every other move)
    diag_bits = 0
    cut_bits = 0
    for k in range(nd):
        if abs(mdr[k]) == 1 and abs(mdc[k]) == 1:
            diag_bits |= 1 << k
        elif (mdr[k] & 1) == (mdc[k] & 1):
            cut_bits |= 1 << k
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
    if meet is not None:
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
        if cal is not None:  # the full heading search's calendar queue: the heap is its current bucket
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
            if g_other is not None:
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
            if keys is not None:
                if 2 * (counters[3] + nd) > keys.shape[0]:  # load factor <= 1/2
                    counters[0] = n
                    counters[2] += done
                    return GROW_STORE
            fk, s, n = heap_pop(heap, n)
            if keys is not None:
                si = _slot(keys, s)
            else:
                si = s
            gs = _gload(g, si)
            if math.copysign(1.0, gs) < 0.0:  # closed already (a stale entry)
                continue
            if fk > stop_key:  # every open state's cost is above stop_key (the search is over)
                counters[0] = n
                counters[2] += done
                return DONE
            if g_other is not None:
                if fk + top_o >= mu:  # no cheaper route than meet's is left
                    counters[0] = n
                    counters[2] += done
                    return DONE
            _gstore(g, si, -gs)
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
            elif goal_id is not None:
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
        if g_other is not None and not heading and seen[other_row, cell >> SEEN_SHIFT]:  # a route through this cell
            via = gs + abs(_gload(g_other, cell))
            mu = _record_meet(meet, mu, via, cell if reverse else s, s if reverse else cell)
        todo = 0  # with ``cover``: the moves still to relax, as bits
        if cover is not None:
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
        if w is not None:
            wp = np.float64(w[r, c])
        elif cube is None:
            gxp, gyp = _pk.horn(z, r, c, cell_size)
            p_ok = pass_lut[ci[r, c]]
        # a search over (cell, heading) states takes its moves from a bit mask, lowest first
        # (no branch per move left out: the full search relaxes about 1.4 of 8 an expansion);
        # one over cells, all nd in turn
        mv = todo if cover is not None else (abits[hk] if hk >= 0 else sbits)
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
            if keys is not None:
                nsi = _slot(keys, ns)
            else:
                nsi = ns
            gq = _gload(g, nsi)
            if math.copysign(1.0, gq) < 0.0:  # closed: no need to price the move
                continue
            if heading and hmode != H_PAPER and gq < np.inf:
                # (q, k) is entered only from this cell, whose states share one heuristic
                # value, so they are expanded in the order of their costs: the one that
                # reached (q, k) first cost no more than this one, and its cost is final
                continue
            if cover is not None:
                if abits[k] & ~np.int64(cover[q]) == 0:  # every move (q, k) allows is final already
                    if single_goal >= 0:
                        if q != single_goal:
                            continue
                    elif goal_id is None or goal_id[q] < 0:
                        continue
            if w is not None:
                ce = 0.5 * (wp + np.float64(w[rq, cq])) * mstep[k] * cell_size
            elif cube is not None:
                ce = cube[rq, cq, (k + half) & mask] if reverse else cube[r, c, k]
            elif mpieces[k] > 1:  # a long move: the continuous segment physics of its motion
                if reverse:
                    kr = (k + half) & mask
                    ce = _long_move(fa, move_set, rq, cq, kr)
                else:
                    ce = _long_move(fa, move_set, r, c, k)
            else:
                if not (p_ok and pass_lut[ci[rq, cq]]):
                    continue
                if (diag_bits >> k) & 1:
                    if not pass_lut[ci[r, cq]] and not pass_lut[ci[rq, c]]:
                        continue
                elif (cut_bits >> k) & 1:
                    if _corner_cut(ci, pass_lut, r, c, mdr[k], mdc[k]):
                        continue
                gxq, gyq = _pk.horn(z, rq, cq, cell_size)
                if reverse:  # the forward move (rq, cq) -> (r, c)
                    kf = (k + half) & mask
                    ce = _pk.field_move(z, ci, mu_lut, prm, flg, rq, cq, r, c, cell_size * mstep[kf], mux[kf],
                                        muy[kf], gxq, gyq, gxp, gyp)
                else:
                    ce = _pk.field_move(z, ci, mu_lut, prm, flg, r, c, rq, cq, cell_size * mstep[k], mux[k], muy[k],
                                        gxp, gyp, gxq, gyq)
            if not (ce < np.inf):
                continue
            ng = gs + ce
            if ng < gq:
                if ht is not None:
                    hv = ht[rq, cq]
                    if not (hv < np.inf):
                        continue
                elif hmode == H_LINEAR:  # (written out, not through :func:`_h`: the hot case)
                    hv = _bound(True, h_a, h_b, z, zg, rq, cq, goal_r, goal_c, cell_size)
                elif meet is not None:  # (H_BIDIR: comes with meet, so this branch is compiled only then)
                    hv = _potential(nd, h_a, h_b, z, zg, zo, rq, cq, goal_r, goal_c, orr, occ, cell_size, reverse)
                else:
                    hv = _h(hmode, h_a, h_b, z, zg, rq, cq, goal_r, goal_c, cell_size, ce, mstep[k])
                if keys is not None:
                    if keys[nsi] < 0:
                        keys[nsi] = ns
                        counters[3] += 1
                _gstore(g, nsi, ng)
                if parent is not None:
                    _keep_parent(parent, nsi, s, k)  # (stored + 1: zeros = no parent)
                if g_other is not None:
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
                                    go = abs(_gload(g_other, so))
                                    if go < np.inf:
                                        if reverse:
                                            mu = _record_meet(meet, mu, ng + go, so, ns)
                                        else:
                                            mu = _record_meet(meet, mu, ng + go, ns, so)
                    elif seen[other_row, nsi >> SEEN_SHIFT]:  # a route through q (the same cell on both sides)
                        mu = _record_meet(meet, mu, ng + abs(_gload(g_other, nsi)), ns, ns)
                    if ng + hv + top_o >= mu:  # no route through (q, this cost) can beat meet's
                        continue
                if cover is not None:  # pushed only if it may relax a move no cheaper state of q will
                    u = np.int64(cover[q])
                    if abits[k] & ~u != 0:
                        b0 = q << sh
                        for j in range(nd):
                            if j != k and abs(_gload(g, b0 + j)) <= ng:
                                u |= abits[j]
                    if abits[k] & ~u == 0:  # (a goal's states are all pushed: one of them settles it)
                        if single_goal >= 0:
                            if q != single_goal:
                                continue
                        elif goal_id is None or goal_id[q] < 0:
                            continue
                if cal is not None:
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
    """States from the start to ``state`` (inclusive), following parents (dense or
    sparse store, as :func:`search_chunk`)."""
    out = np.empty(64, dtype=np.int64)
    m = 0
    s = state
    start_state = n_cells * nd if heading else n_cells
    while True:
        out, m = _append(out, m, s)
        if keys is not None:
            p = parent[_slot(keys, s)] - 1
        else:
            p = parent[s] - 1
        if s == start_state or p < 0:
            break
        s = p
    return out[:m][::-1].copy()


@njit(cache=True, nogil=True)
def slot_of(keys, s):
    """:func:`_slot` for callers outside the kernel."""
    return _slot(keys, s)


@njit(cache=True, nogil=True)
def _price(cube, w, fa, mv, r, c, rq, cq, k):
    """Cost of the forward move (r, c) -> (rq, cq) in heading k (``inf``: not allowed),
    from the same source and by the same functions as :func:`search_chunk` (called, not
    inlined: one copy of the physics for every read-back)."""
    z, ci, mu_lut, pass_lut, prm, flg, geo = fa
    mdr, mdc, mux, muy, mstep = mv.dr, mv.dc, mv.ux, mv.uy, mv.step
    mpieces, mcross, mncross = mv.pieces, mv.cross, mv.n_cross
    cell_size = prm[P_CELL]
    if w is not None:
        return 0.5 * (np.float64(w[r, c]) + np.float64(w[rq, cq])) * mstep[k] * cell_size
    if cube is not None:
        return cube[r, c, k]
    if mpieces[k] > 1:
        return _long_move(fa, mv, r, c, k)
    if not (pass_lut[ci[r, c]] and pass_lut[ci[rq, cq]]) or _pk.corner_cut(ci, pass_lut, r, c, mdr[k], mdc[k]):
        return np.inf
    gxp, gyp = _pk.horn(z, r, c, cell_size)
    gxq, gyq = _pk.horn(z, rq, cq, cell_size)
    return _pk.field_move(z, ci, mu_lut, prm, flg, r, c, rq, cq, cell_size * mstep[k], mux[k], muy[k], gxp, gyp,
                          gxq, gyq)


@njit(cache=True, nogil=True)
def descend(cube, w, fa, rows, cols, mv, g, start_cell, start_allowed, end_cell, backward):
    """The cells of a least-cost route read back from the costs ``g`` of a finished search
    over cells, without parents: each step takes a neighbour whose cost plus the move's
    equals the cell's, bit for bit (the move is priced by the very functions the search
    added; ``abs`` of the stored ``g``, whose sign marks closed cells).

    ``backward`` False: ``g`` is the forward search's (cost from ``start_cell``; the start
    slot ``g[rows * cols]``, its first moves limited by ``start_allowed``); the route is
    read from ``end_cell`` (a settled goal) back to the start. True: ``g`` is a backward
    search's cost to ``end_cell`` (the goal) and the route is read from ``start_cell``
    forward (its first move limited by ``start_allowed``). Every step lowers the cost, or
    keeps it and moves against the slope (with a positive friction a move costs 0 only
    downhill), so the walk ends. For the field source (``z`` the elevation) and weight
    grids (``w``; there only moves costing more than 0 are taken). Returns the cells
    from start to goal (empty if the walk got stuck or looped: the caller then searches
    again keeping parents)."""
    z, ci, mu_lut, pass_lut, prm, flg, geo = fa
    mdr, mdc, mux, muy, mstep = mv.dr, mv.dc, mv.ux, mv.uy, mv.step
    mpieces, mcross, mncross = mv.pieces, mv.cross, mv.n_cross
    nd = mdr.shape[0]
    n_cells = rows * cols
    out = np.empty(64, dtype=np.int64)
    m = 0
    v = start_cell if backward else end_cell
    out[0] = v
    m = 1
    limit = n_cells + 1
    while m <= limit:
        if backward and v == end_cell:
            break
        r = v // cols
        c = v - r * cols
        gv = abs(_gload(g, v))
        nxt = -1
        if not backward:  # from the start slot first
            sr = start_cell // cols
            sc = start_cell - sr * cols
            for k in range(nd):
                if start_allowed[k] and sr + mdr[k] == r and sc + mdc[k] == c:
                    ce = _price(cube, w, fa, mv, sr, sc, r, c, k)
                    if ce == gv:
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
            gu = abs(_gload(g, u))
            if not (gu < np.inf):
                continue
            if backward:
                if m == 1 and not start_allowed[k]:
                    continue
                ce = _price(cube, w, fa, mv, r, c, ur, uc, k)
                if w is not None:  # (a weight grid has no elevation: a move costing 0 ends the walk)
                    ok = gu + ce == gv and ce > 0.0
                else:
                    ok = gu + ce == gv and (ce > 0.0 or np.float64(z[ur, uc]) < np.float64(z[r, c]))
            else:
                ce = _price(cube, w, fa, mv, ur, uc, r, c, k)
                if w is not None:
                    ok = gu + ce == gv and ce > 0.0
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
def descend_headings(cube, w, fa, rows, cols, mv, g, allowed, start_cell, start_allowed, state, backward):
    """The states of a least-cost route of a finished dense search over (cell, heading)
    states, read back from its costs ``g`` without parents, from the first move's state to
    ``state`` (a settled goal's): state (q, k) is entered only from the cell
    p = q - offset(k), by a move priced by the very functions the search added, so its
    predecessor is the start (when p is the start cell, ``start_allowed[k]`` and the move
    alone costs ``g[q, k]``) or a state (p, j) with ``allowed[j, k]`` whose cost plus the
    move's equals it, bit for bit. Every step lowers the cost, or keeps it and climbs
    back up (a move costs 0 only downhill, on the field; on weight grids only moves
    costing more than 0 are taken), so the walk ends. Returns the states in route order
    (empty if the walk got stuck or looped: the caller then searches again keeping
    parents).

    ``backward``: ``g`` is the backward side of a bidirectional heading search (the
    reversed lattice: its state (q, k) is reached by the reversed move k, i.e. the forward
    move from q in heading ``k + nd / 2``, and its turn table ``allowed`` is the reversed
    one; ``start_cell`` is the goal), so each move is priced forward from q to p and a
    zero-cost step walks down; the states come from the goal's end to ``state``."""
    z, ci, mu_lut, pass_lut, prm, flg, geo = fa
    mdr, mdc, mux, muy, mstep = mv.dr, mv.dc, mv.ux, mv.uy, mv.step
    mpieces, mcross, mncross = mv.pieces, mv.cross, mv.n_cross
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
        pr = qr - mdr[k]
        pc = qc - mdc[k]
        if pr < 0 or pr >= rows or pc < 0 or pc >= cols:
            return np.empty(0, dtype=np.int64)
        gv = abs(_gload(g, s))
        if backward:
            kf = (k + (nd >> 1)) & mask
            ce = _price(cube, w, fa, mv, qr, qc, pr, pc, kf)
        else:
            ce = _price(cube, w, fa, mv, pr, pc, qr, qc, k)
        p = pr * cols + pc
        if p == start_cell and start_allowed[k] and ce == gv:
            return out[:m][::-1].copy()
        if w is not None:
            climbs = False
        elif backward:
            climbs = np.float64(z[qr, qc]) > np.float64(z[pr, pc])
        else:
            climbs = np.float64(z[pr, pc]) > np.float64(z[qr, qc])
        if not (ce > 0.0 or climbs):
            return np.empty(0, dtype=np.int64)
        nxt = -1
        for j in range(nd):
            if allowed[j, k]:
                gp = abs(_gload(g, (p << sh) + j))
                if gp < np.inf and gp + ce == gv:
                    nxt = (p << sh) + j
                    break
        if nxt < 0:
            return np.empty(0, dtype=np.int64)
        s = nxt
    return np.empty(0, dtype=np.int64)


# numba's cache of this module's functions keyed to every source compiled into them
# (ompl_field._kernel_cache: numba's own key is this file alone)
from . import _kernel_cache, _kernel_records, _queue_kernel, lattice  # noqa: E402
_kernel_cache.key_to_sources(globals(), [__file__, _pk.__file__, _sk.__file__, _queue_kernel.__file__,
                                         _kernel_records.__file__, lattice.__file__])
