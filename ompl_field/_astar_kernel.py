"""Compiled A* / Dijkstra kernel on plain arrays (private; see ompl_field.search).

Grid rules: ``cost[r, c, k]`` (cell-major) is the cost of the move from cell (r, c) in
heading k (``inf`` = not allowed); headings and the move offsets ``DR``, ``DC`` and lengths
``STEP`` are those of :mod:`ompl_field.lattice` (0..7 = E, NE, N, NW, W, SW, S, SE; row 0
is north). A state is a cell (``heading=False``) or ``cell * 8 + arrival heading``
(``heading=True``). The start is an extra state
(``n_cells * 8``, resp. ``n_cells``) with no arrival heading: only its moves are limited
by ``start_allowed``; the start cell reached again later is an ordinary state.

The kernel runs at most ``max_expansions`` expansions per call and keeps all of its
state in the arrays it is handed, so the caller can check a termination condition
between calls and resume.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .lattice import DC, DR, STEP  # numpy arrays, compiled in as constants

RUNNING, DONE, EXHAUSTED, GROW = 0, 1, 2, 3
H_NONE, H_LINEAR, H_PAPER, H_TABLE = 0, 1, 2, 3


# A 4-ary min-heap on (hf, hs) with lazy deletion; sifts move a hole instead of swapping.
@njit(cache=True, nogil=True)
def _heap_push(hf, hs, n, f, s):
    i = n
    while i > 0:
        p = (i - 1) >> 2
        if hf[p] <= f:
            break
        hf[i] = hf[p]
        hs[i] = hs[p]
        i = p
    hf[i] = f
    hs[i] = s
    return n + 1


@njit(cache=True, nogil=True)
def _heap_pop(hf, hs, n):
    s = hs[0]
    n -= 1
    if n > 0:
        f = hf[n]
        x = hs[n]
        i = 0
        while True:
            c = 4 * i + 1
            if c >= n:
                break
            m = c
            mf = hf[c]
            e = c + 4 if c + 4 < n else n
            for j in range(c + 1, e):
                if hf[j] < mf:
                    m = j
                    mf = hf[j]
            if f <= mf:
                break
            hf[i] = mf
            hs[i] = hs[m]
            i = m
        hf[i] = f
        hs[i] = x
    return s, n


@njit(cache=True, nogil=True)
def _h(hmode, h_a, h_b, z, zg, r, c, gr, gc, cell_size, edge_cost, k, ht):
    if hmode == H_TABLE:
        return ht[r, c]
    if hmode == H_LINEAR:
        dr = abs(r - gr)
        dc = abs(c - gc)
        if dr > dc:
            oct_ = dr + (math.sqrt(2.0) - 1.0) * dc
        else:
            oct_ = dc + (math.sqrt(2.0) - 1.0) * dr
        v = h_a * oct_ * cell_size + h_b * (zg - z[r, c])
        return v if v > 0.0 else 0.0
    if hmode == H_PAPER:
        dist = math.hypot(r - gr, c - gc) * cell_size
        return edge_cost / (STEP[k] * cell_size) * dist
    return 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def search_chunk(cost, allowed, heading, goal_id, n_goals, hmode, h_a, h_b, z, goal_r, goal_c,
                 cell_size, g, parent, closed, hf, hs, counters, settled, max_expansions,
                 start_cell, start_allowed, ht, single_goal, reverse=False):
    """Advance the search by at most ``max_expansions`` expansions.

    ``start_allowed[k]`` says whether the first move may go in heading k (the vehicle
    must be able to stand at the start facing it). ``ht`` is the per-cell heuristic of
    ``H_TABLE`` (``inf``: the goal cannot be reached from there, the state is pruned).
    ``single_goal`` >= 0: the only goal's cell (saves a lookup per expansion; its goal
    index is 0), else -1 and ``goal_id`` is used. ``reverse`` searches the reversed
    lattice (cells only, a backward search from the goals): the move from v in heading k
    costs ``cost[v + offset(k), (k + 4) % 8]``, the forward move into v, read in place
    (no reversed copy of the costs).
    ``counters`` = [heap size, settled goals, expansions so far]. Returns
    ``(status, hf, hs)``; status ``GROW`` when the heap arrays may not hold the next
    expansion's pushes: the caller gives larger ones (same first ``counters[0]``
    entries) and calls again. The heap is never reallocated here: an array variable
    rebound inside the loop costs numba reference-count updates on every access path,
    which measured 2-3x the whole search time.
    """
    rows = cost.shape[0]
    cols = cost.shape[1]
    n_cells = rows * cols
    start_state = n_cells * 8 if heading else n_cells
    n = counters[0]
    zg = z[goal_r, goal_c]
    cap = hf.shape[0]
    done = 0
    while done < max_expansions:
        if n == 0:
            counters[0] = n
            counters[2] += done
            return EXHAUSTED, hf, hs
        if n + 8 > cap:  # an expansion pushes at most 8: the caller grows the heap
            counters[0] = n
            counters[2] += done
            return GROW, hf, hs
        s, n = _heap_pop(hf, hs, n)
        if closed[s]:
            continue
        closed[s] = 1
        done += 1
        at_start = s == start_state
        if at_start:
            cell = -parent[s] - 2  # the start slot stores its cell in parent as -(cell + 2)
            hk = -1
        elif heading:
            cell = s >> 3
            hk = s & 7
        else:
            cell = s
            hk = -1
        if not at_start:
            if single_goal >= 0:
                gid = 0 if cell == single_goal else -1
            else:
                gid = goal_id[cell]
            if gid >= 0 and settled[gid] < 0:
                settled[gid] = s
                counters[1] += 1
                if counters[1] >= n_goals:
                    counters[0] = n
                    counters[2] += done
                    return DONE, hf, hs
        r = cell // cols
        c = cell - r * cols
        gs = g[s]
        for k in range(8):
            if hk >= 0 and heading and not allowed[hk, k]:
                continue
            if at_start and not start_allowed[k]:
                continue
            rq = r + DR[k]
            cq = c + DC[k]
            if reverse:
                if rq < 0 or rq >= rows or cq < 0 or cq >= cols:
                    continue
                ce = cost[rq, cq, (k + 4) & 7]
            else:
                ce = cost[r, c, k]  # inf off the raster
            if not (ce < np.inf):
                continue
            q = rq * cols + cq
            ns = q * 8 + k if heading else q
            ng = gs + ce
            if ng < g[ns]:  # (a closed state seldom passes this test: read closed after it)
                if closed[ns]:
                    continue
                hv = _h(hmode, h_a, h_b, z, zg, rq, cq, goal_r, goal_c, cell_size, ce, k, ht)
                if not (hv < np.inf):
                    continue
                g[ns] = ng
                parent[ns] = s
                n = _heap_push(hf, hs, n, ng + hv, ns)
    counters[0] = n
    counters[2] += done
    return RUNNING, hf, hs


@njit(cache=True, nogil=True)
def trace(parent, state, heading, n_cells):
    """States from the start to ``state`` (inclusive), following parents."""
    out = np.empty(64, dtype=np.int64)
    m = 0
    s = state
    start_state = n_cells * 8 if heading else n_cells
    while True:
        if m >= out.shape[0]:
            o2 = np.empty(out.shape[0] * 2, dtype=np.int64)
            o2[:m] = out[:m]
            out = o2
        out[m] = s
        m += 1
        if s == start_state:
            break
        p = parent[s]
        if p < 0:
            break
        s = p
    return out[:m][::-1].copy()
