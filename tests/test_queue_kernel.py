"""The full heading search's calendar queue pops what a binary heap (heapq) pops, in the
same key order, whatever the spread of the keys: within one bucket, across the bucket
window (the far chain), with full slabs (the chains), through every rescaling of the
bucket width, and with keys pushed below the current bucket."""

import heapq

import numpy as np
import pytest
from numba import njit

from ompl_field import _queue_kernel as Q


@njit  # (not cached: a cached driver would keep the queue's code of the day it was compiled)
def _drive(ops, keys, cal, slab, pool, heap):
    """Run ``ops`` (1: push ``keys[i]`` as state i, cost -i; 0: pop) on a calendar queue
    whose arrays are large enough; returns the popped keys, states and costs."""
    n = 0
    m = 0
    out_k = np.empty(ops.shape[0])
    out_s = np.empty(ops.shape[0], dtype=np.int64)
    out_v = np.empty(ops.shape[0])
    for i in range(ops.shape[0]):
        if ops[i] == 1:
            n = Q.cal_push(heap, n, cal, slab, pool, keys[i], float(i), -float(i))
        else:
            if n == 0:  # as the kernel: the common next bucket inlined, else the refill
                n = Q.cal_next(heap, n, cal, slab)
                if n == 0:
                    n = Q.cal_refill(heap, n, cal, slab, pool)
            elif n > cal[Q.C_BIG]:
                n = Q.cal_split(heap, n, cal, slab, pool)
            f, s, v, n = Q.heap3_pop(heap, n)
            out_k[m] = f
            out_s[m] = s
            out_v[m] = v
            m += 1
    return out_k[:m], out_s[:m], out_v[:m], n


def _workload(kind, rng, n_ops=60_000):
    """Pushes and pops as a search makes them: each push at or after the last pop's key
    (plus an increment of the given spread), a pop whenever anything is queued."""
    ops = np.zeros(n_ops, dtype=np.int64)
    keys = np.zeros(n_ops)
    queued = 0
    last = 0.0
    live: list = []
    for i in range(n_ops):
        if queued and (rng.random() < 0.5 or i > n_ops - 2000):
            ops[i] = 0
            queued -= 1
            last = heapq.heappop(live)
            continue
        if kind == "smooth":
            inc = rng.exponential(300.0)
        elif kind == "ties":  # few distinct keys: many equal ones
            inc = float(rng.integers(0, 3)) * 1000.0
        elif kind == "far":  # mostly near, sometimes far past the window, some below the current bucket
            inc = rng.exponential(50.0) if rng.random() < 0.9 else rng.exponential(1e9)
            if rng.random() < 0.05:
                inc = -rng.random() * 1e-3
        else:  # "bursty": scales that change by orders of magnitude along the way
            inc = rng.exponential(10.0 ** (1 + 6 * (i / n_ops)))
        k = max(0.0, last + inc)
        ops[i] = 1
        keys[i] = k
        heapq.heappush(live, k)
        queued += 1
    return ops, keys


@pytest.mark.parametrize("kind", ["smooth", "ties", "far", "bursty"])
@pytest.mark.parametrize("width", [1e-3, 1.0, 250.0, 1e7])
def test_calendar_pops_in_heap_order(kind, width):
    rng = np.random.default_rng(7)
    ops, keys = _workload(kind, rng)
    cal, slab, pool, heap = Q.new_calendar(width, [])
    cal[Q.C_BIG] = 256  # (split a current bucket from 256 entries, not 16384: this workload queues fewer)
    pool = np.zeros(4 * (ops.shape[0] + 8))  # (the search grows them; here large enough at once)
    heap = np.zeros(3 * (ops.shape[0] + 8))
    got_k, got_s, got_v, n_heap = _drive(ops, keys, cal, slab, pool, heap)
    ref: list = []
    want = []
    for i, op in enumerate(ops):
        if op == 1:
            heapq.heappush(ref, (keys[i], i))
        else:
            want.append(heapq.heappop(ref))
    want_k = np.array([k for k, _ in want])
    assert np.array_equal(got_k, want_k)  # the same keys in the same order, bit for bit
    # each popped entry is one that was pushed, with its own key and cost, popped once
    assert len(set(got_s.tolist())) == len(got_s)
    assert np.array_equal(keys[got_s], got_k)
    assert np.array_equal(got_v, -got_s.astype(float))
    assert n_heap + cal[Q.C_CNT] == len(ref)  # what is left stays queued
    if width == 1e-3 or (width == 1e7 and kind != "bursty"):  # far too narrow or too wide buckets: rescaled
        assert cal[Q.C_RESCALES] > 0


def test_memory_estimate_counts_the_calendar():
    from ompl_field.memory import FULL_HEADING_QUEUE_BYTES

    cal, slab, pool, heap = Q.new_calendar(1.0, [0])
    assert cal.nbytes + slab.nbytes == FULL_HEADING_QUEUE_BYTES
