"""The isotropic sweep's kernel (private; :func:`ompl_field.search_sweep.grid_sweep` drives it).

A Dijkstra over the cells of a weight grid with every move costing at least ``delta`` > 0
(8 moves, a move costing ``(w[p] + w[q]) / 2 * length * cell_size`` as in the search
kernel's ``SRC_WEIGHTS`` source) whose queue is a ring of buckets of width ``delta``
(Dinitz's rule, also called Dial's algorithm with real costs): every state in the lowest
nonempty bucket is final, since a move out of it costs at least the bucket's width and
lands in a later bucket; so a bucket is drained in any order (last in, first out here),
without a heap. A state is settled with its stored cost (the least of every move into
it from a settled state), so the costs are those of the heap's Dijkstra, bit for bit.

``bk[b, :cnt[b]]`` holds bucket ``b``'s states (stale ones are skipped when popped:
their state is closed already); ``stt`` = [current bucket (absolute), states queued,
largest bucket count since the current bucket began, expansions]. ``g`` holds float64
costs (``inf`` not reached; a closed state's sign bit set: -0.0 for the seed). The kernel
allocates nothing (``_nrt=False``: no reference counting in the loop); it returns
``GROW`` when a bucket might overflow before the next expansion (the caller doubles
``bk``'s columns) and ``RUNNING`` after ``max_expansions``."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

RUNNING, DONE, EXHAUSTED, GROW = 0, 1, 2, 3


@njit(cache=True, nogil=True, error_model="numpy", _nrt=False)  # type: ignore[call-overload]
def bucket_sweep(w, cell_size, g, bk, cnt, stt, inv, mask, mdr, mdc, mstep, max_expansions, stop_key, delta):
    """Advance the sweep by at most ``max_expansions`` expansions (``mask`` + 1 buckets, a
    power of two, at least the largest move's cost over ``delta`` plus 3; ``inv`` =
    1 / ``delta``). DONE once the current bucket starts past ``stop_key`` plus a bucket
    (every state at most ``stop_key`` is settled then)."""
    rows, cols = w.shape
    cap = bk.shape[1]
    nd = mdr.shape[0]
    cur_abs = stt[0]
    total = stt[1]
    mx = stt[2]
    done = 0
    code = RUNNING
    while True:
        if total == 0:
            code = EXHAUSTED
            break
        cur = cur_abs & mask
        if cnt[cur] == 0:  # the next bucket: the largest count is taken afresh
            cur_abs += 1
            mx = 0
            for b in range(mask + 1):
                if cnt[b] > mx:
                    mx = cnt[b]
            continue
        if (cur_abs - 1) * delta > stop_key:
            code = DONE
            break
        if done >= max_expansions:
            break
        if mx + nd > cap:  # an expansion pushes at most nd states into one bucket
            code = GROW
            break
        m = cnt[cur] - 1
        cnt[cur] = m
        total -= 1
        s = bk[cur, m]
        gs = g[s]
        if math.copysign(1.0, gs) < 0.0:  # closed already (a stale entry)
            continue
        g[s] = -gs
        done += 1
        r = s // cols
        c = s - r * cols
        wp = np.float64(w[r, c])
        interior = r >= 1 and c >= 1 and r < rows - 1 and c < cols - 1
        for k in range(nd):
            rq = r + mdr[k]
            cq = c + mdc[k]
            if not interior:
                if rq < 0 or rq >= rows or cq < 0 or cq >= cols:
                    continue
            q = rq * cols + cq
            gq = g[q]
            if math.copysign(1.0, gq) < 0.0:
                continue
            ce = 0.5 * (wp + np.float64(w[rq, cq])) * mstep[k] * cell_size  # (the search kernel's expression)
            if not (ce < np.inf):
                continue
            ng = gs + ce
            if ng < gq:
                g[q] = ng
                b = np.int64(ng * inv) & mask
                n = cnt[b] + 1
                bk[b, n - 1] = q
                cnt[b] = n
                if n > mx:
                    mx = n
                total += 1
    stt[0] = cur_abs
    stt[1] = total
    stt[2] = mx
    stt[3] += done
    return code

