"""The search kernel's queues (private; see :mod:`ompl_field._astar_kernel`).

- A 4-ary min-heap of (key, state) pairs (:func:`heap_push`, :func:`heap_pop`): every
  search but the full heading search.
- The full heading search's calendar queue (Brown 1988), whose entries are (key, state,
  cost) triples: the bucket being drained is a 4-ary heap of triples (:func:`heap3_push`,
  :func:`heap3_pop`); the later entries wait, unsorted, in ``CAL_NB`` buckets of width
  ``1 / inv`` by key. Each bucket is a slab of ``CAL_SLOT`` float64 in ``slab`` (up to
  ``CAL_CAP`` entries), bucket after bucket, so draining them in turn reads memory in
  order; its count is kept apart, in ``cal`` (from ``C_N``: 128 KB that stay in cache, so
  a push only writes to the slab and does not wait to read it); a full slab continues in a
  chain in ``pool`` ((key, state, cost, next) quadruples), and keys past the buckets'
  window wait in a "far" chain, spread into the buckets when the window wraps. ``cal``
  (int64) holds the queue's scalars (``C_*``), each bucket's chain head (from ``C_CH``;
  -1: none) and count (from ``C_N``); :func:`new_calendar` makes one. The width adapts:
  every 1024 buckets (or 8192 entries) it doubles when the buckets held fewer than 0.5
  entries each or a quarter of the entries wait in the far chain, and halves when they
  held more than ``CAL_CAP``; a current bucket past ``cal[C_BIG]`` entries is split
  (:func:`cal_split`). Pops come in key order, exactly as from the heap: the heap holds
  every entry of the current bucket and of none later. The entry's cost travels with it,
  so a pop reads nothing from the state store (the small current heap stays in cache; the
  counts kept apart from the slabs spare a push the wait on its slab's load).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic


def _f64_of_bits(typingctx, x):
    """The float64 whose bits are the int64 ``x`` (an LLVM bit cast)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen


def _bits_of_f64(typingctx, x):
    """The bits of the float64 ``x`` as an int64 (an LLVM bit cast)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.int64(types.float64), codegen


def _trailing_zeros(typingctx, x):
    """The index of the lowest set bit of the int64 ``x`` (not 0; ``llvm.cttz``)."""
    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(i64, [i64, ir.IntType(1)]),
                                            "llvm.cttz.i64")
        return builder.call(fn, [args[0], ir.Constant(ir.IntType(1), 1)])
    return types.int64(types.int64), codegen


def _population_count(typingctx, x):
    """The number of set bits of the int64 ``x`` (``llvm.ctpop``)."""
    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(i64, [i64]), "llvm.ctpop.i64")
        return builder.call(fn, [args[0]])
    return types.int64(types.int64), codegen


# (numba intrinsics, called in compiled code with the one argument ``x``)
as_f64: Any = intrinsic(_f64_of_bits)
as_bits: Any = intrinsic(_bits_of_f64)
lowest_bit: Any = intrinsic(_trailing_zeros)
bit_count: Any = intrinsic(_population_count)


# A 4-ary min-heap of (key, state) pairs interleaved in one float64 array (a state id is
# exact in a float64 up to 2**53), with lazy deletion; sifts move a hole instead of swapping.
@njit(cache=True, nogil=True, inline="always")
def heap_push(hp, n, f, s):
    i = n
    while i > 0:
        p = (i - 1) >> 2
        pf = hp[2 * p]
        if pf <= f:
            break
        hp[2 * i] = pf
        hp[2 * i + 1] = hp[2 * p + 1]
        i = p
    hp[2 * i] = f
    hp[2 * i + 1] = s
    return n + 1


@njit(cache=True, nogil=True, inline="always")
def heap_pop(hp, n):
    """Remove the smallest entry: returns ``(key, state, new size)``."""
    f0 = hp[0]
    s = np.int64(hp[1])
    n -= 1
    if n > 0:
        f = hp[2 * n]
        x = hp[2 * n + 1]
        i = 0
        while True:
            c = 4 * i + 1
            if c >= n:
                break
            m = c
            mf = hp[2 * c]
            e = c + 4 if c + 4 < n else n
            for j in range(c + 1, e):
                v = hp[2 * j]
                if v < mf:
                    m = j
                    mf = v
            if f <= mf:
                break
            hp[2 * i] = mf
            hp[2 * i + 1] = hp[2 * m + 1]
            i = m
        hp[2 * i] = f
        hp[2 * i + 1] = x
    return f0, s, n


CAL_LOG = 14
CAL_NB = 1 << CAL_LOG
CAL_CAP = 5  # a bucket's slab: 5 (key, state, cost) triples, 16 float64 with a pad: two cache lines
CAL_SLOT = 16
C_CUR, C_FREE, C_CNT, C_HW, C_INV, C_FAR, C_NFAR, C_STEPS, C_DRAINED, C_BIG, C_RESCALES, C_LOCK = range(12)
C_CH = 16
C_N = C_CH + CAL_NB  # each bucket's count in its slab, apart from the slabs (see _cal_place)
CAL_LEN = C_N + CAL_NB


@njit(cache=True, nogil=True, inline="always")
def heap3_push(hp, n, f, s, v):
    """:func:`heap_push` for (key, state, cost) triples."""
    i = n
    while i > 0:
        p = (i - 1) >> 2
        pf = hp[3 * p]
        if pf <= f:
            break
        hp[3 * i] = pf
        hp[3 * i + 1] = hp[3 * p + 1]
        hp[3 * i + 2] = hp[3 * p + 2]
        i = p
    hp[3 * i] = f
    hp[3 * i + 1] = s
    hp[3 * i + 2] = v
    return n + 1


@njit(cache=True, nogil=True, inline="always")
def heap3_pop(hp, n):
    """:func:`heap_pop` for (key, state, cost) triples: ``(key, state, cost, new size)``."""
    f0 = hp[0]
    s = np.int64(hp[1])
    v0 = hp[2]
    n -= 1
    if n > 0:
        f = hp[3 * n]
        x = hp[3 * n + 1]
        y = hp[3 * n + 2]
        i = 0
        while True:
            c = 4 * i + 1
            if c >= n:
                break
            m = c
            mf = hp[3 * c]
            e = c + 4 if c + 4 < n else n
            for j in range(c + 1, e):
                v = hp[3 * j]
                if v < mf:
                    m = j
                    mf = v
            if f <= mf:
                break
            hp[3 * i] = mf
            hp[3 * i + 1] = hp[3 * m + 1]
            hp[3 * i + 2] = hp[3 * m + 2]
            i = m
        hp[3 * i] = f
        hp[3 * i + 1] = x
        hp[3 * i + 2] = y
    return f0, s, v0, n


@njit(cache=True, nogil=True, inline="always")
def _pool_new(cal, pool, f, s, v, nxt):
    """A pool slot holding (f, s, v) linked to ``nxt``."""
    j = cal[C_FREE]
    if j >= 0:
        cal[C_FREE] = np.int64(pool[4 * j + 3])
    else:
        j = cal[C_HW]
        cal[C_HW] = j + 1
    pool[4 * j] = f
    pool[4 * j + 1] = s
    pool[4 * j + 2] = v
    pool[4 * j + 3] = nxt
    return j


@njit(cache=True, nogil=True, inline="always")
def _cal_place(cal, slab, pool, b, f, s, v):
    """Put an entry of bucket ``b`` (> the current one) in its slab, its chain or the far chain."""
    if b - cal[C_CUR] >= CAL_NB:
        cal[C_FAR] = _pool_new(cal, pool, f, s, v, cal[C_FAR])
        cal[C_NFAR] += 1
        return
    i = b & (CAL_NB - 1)
    c = cal[C_N + i]  # (the counts, 128 KB, stay in cache; the slab is then only written to)
    if c < CAL_CAP:
        o = i * CAL_SLOT + 3 * c
        slab[o] = f
        slab[o + 1] = s
        slab[o + 2] = v
        cal[C_N + i] = c + 1
    else:
        cal[C_CH + i] = _pool_new(cal, pool, f, s, v, cal[C_CH + i])


@njit(cache=True, nogil=True, inline="always")
def cal_push(hp, n, cal, slab, pool, f, s, v):
    """Queue (key f, state s, cost v): into the heap if its bucket is the current one."""
    b = np.int64(f * as_f64(cal[C_INV]))
    if b <= cal[C_CUR]:
        return heap3_push(hp, n, f, s, v)
    _cal_place(cal, slab, pool, b, f, s, v)
    cal[C_CNT] += 1
    return n


@njit(cache=True, nogil=True, inline="always")
def _cal_spread_far(hp, n, cal, slab, pool):
    """Move the far chain's entries now within the window (or at the current bucket, into
    the heap)."""
    inv = as_f64(cal[C_INV])
    cur = cal[C_CUR]
    j = cal[C_FAR]
    cal[C_FAR] = -1
    cal[C_NFAR] = 0
    while j >= 0:
        nx = np.int64(pool[4 * j + 3])
        f = pool[4 * j]
        b = np.int64(f * inv)
        if b <= cur or b - cur < CAL_NB:
            if b <= cur:
                n = heap3_push(hp, n, f, pool[4 * j + 1], pool[4 * j + 2])
                cal[C_CNT] -= 1
            else:
                _cal_place(cal, slab, pool, b, f, pool[4 * j + 1], pool[4 * j + 2])
            pool[4 * j + 3] = cal[C_FREE]
            cal[C_FREE] = j
        else:
            pool[4 * j + 3] = cal[C_FAR]
            cal[C_FAR] = j
            cal[C_NFAR] += 1
        j = nx
    return n


@njit(cache=True, nogil=True, inline="always")
def _cal_advance(hp, n, cal, slab, pool):
    """Advance to the next bucket holding entries and move them into the (empty) heap."""
    m = CAL_NB - 1
    while n == 0:
        if cal[C_CNT] == cal[C_NFAR]:  # all in the far chain: the window moves to its least key
            inv = as_f64(cal[C_INV])
            lo = np.int64(1) << 62
            j = cal[C_FAR]
            while j >= 0:
                b = np.int64(pool[4 * j] * inv)
                if b < lo:
                    lo = b
                j = np.int64(pool[4 * j + 3])
            cal[C_CUR] = lo - 1
            n = _cal_spread_far(hp, n, cal, slab, pool)  # (what stays far is past this window's end)
        cur = cal[C_CUR] + 1
        cal[C_CUR] = cur
        i = cur & m
        if i == 0 and cal[C_NFAR] > 0:
            n = _cal_spread_far(hp, n, cal, slab, pool)
        c = cal[C_N + i]
        for t in range(c):
            o = i * CAL_SLOT + 3 * t
            n = heap3_push(hp, n, slab[o], slab[o + 1], slab[o + 2])
        cal[C_N + i] = 0
        j = cal[C_CH + i]
        cal[C_CH + i] = -1
        while j >= 0:
            nx = np.int64(pool[4 * j + 3])
            n = heap3_push(hp, n, pool[4 * j], pool[4 * j + 1], pool[4 * j + 2])
            pool[4 * j + 3] = cal[C_FREE]
            cal[C_FREE] = j
            c += 1
            j = nx
        cal[C_CNT] -= c
        cal[C_STEPS] += 1
        cal[C_DRAINED] += c
    return n


@njit(cache=True, nogil=True, inline="always")
def cal_next(hp, n, cal, slab):
    """:func:`cal_refill` (the heap empty) in its common case, inlined: the next bucket has
    entries, all in its slab, is not the window's first (no far chain to spread) and does
    not end an adaptation period; returns the heap's new size, 0 when the case is not
    that one (then call :func:`cal_refill`)."""
    cur = cal[C_CUR] + 1
    i = cur & (CAL_NB - 1)
    c = cal[C_N + i]
    if c == 0 or i == 0 or cal[C_CH + i] >= 0 or cal[C_STEPS] + 1 >= 1024 or cal[C_DRAINED] + c >= 8192:
        return 0
    cal[C_CUR] = cur
    for t in range(c):
        o = i * CAL_SLOT + 3 * t
        n = heap3_push(hp, n, slab[o], slab[o + 1], slab[o + 2])
    cal[C_N + i] = 0
    cal[C_CNT] -= c
    cal[C_STEPS] += 1
    cal[C_DRAINED] += c
    return n


@njit(cache=True, nogil=True)
def _cal_rescale(hp, n, cal, slab, pool, factor):
    """Make the buckets ``factor`` times narrower: every entry (the heap's too) goes to the
    far chain, and the queue advances to the bucket of the least key at the new width.
    (The pool must have room for all of them.)"""
    inv = as_f64(cal[C_INV]) * factor
    cal[C_RESCALES] += 1
    kmax = 0.0
    for i in range(n):
        f = hp[3 * i]
        if f > kmax:
            kmax = f
        cal[C_FAR] = _pool_new(cal, pool, f, hp[3 * i + 1], hp[3 * i + 2], cal[C_FAR])
    cal[C_CNT] += n
    for i in range(CAL_NB):
        c = cal[C_N + i]
        for t in range(c):
            o = i * CAL_SLOT + 3 * t
            if slab[o] > kmax:
                kmax = slab[o]
            cal[C_FAR] = _pool_new(cal, pool, slab[o], slab[o + 1], slab[o + 2], cal[C_FAR])
        cal[C_N + i] = 0
        j = cal[C_CH + i]
        cal[C_CH + i] = -1
        while j >= 0:
            nx = np.int64(pool[4 * j + 3])
            pool[4 * j + 3] = cal[C_FAR]
            cal[C_FAR] = j
            j = nx
    cal[C_NFAR] = cal[C_CNT]
    cal[C_STEPS] = 0
    cal[C_DRAINED] = 0
    if kmax * inv < 2.0 ** 60 and inv > 0.0:  # (else keep the width: bucket numbers must fit an int64)
        cal[C_INV] = as_bits(inv)
    return _cal_advance(hp, 0, cal, slab, pool)


@njit(cache=True, nogil=True)
def cal_refill(hp, n, cal, slab, pool):
    """Advance to the next bucket holding entries and move them into the (empty) heap.
    Every 1024 buckets (or 8192 entries), adapt the width: double it when the buckets
    held fewer than 0.5 entries each or a quarter of the entries wait in the far chain
    (and then do not halve it for the next 8 periods: that would shorten the window
    again), halve it when they held more than ``CAL_CAP``. (The pool must have room for
    every entry.)"""
    n = _cal_advance(hp, n, cal, slab, pool)
    if cal[C_STEPS] >= 1024 or cal[C_DRAINED] >= 8192:
        per = cal[C_DRAINED] / cal[C_STEPS]
        cal[C_STEPS] = 0
        cal[C_DRAINED] = 0
        if cal[C_LOCK] > 0:
            cal[C_LOCK] -= 1
        if per < 0.5 or 4 * cal[C_NFAR] > cal[C_CNT]:  # mostly empty buckets, or a window too short
            if per >= 0.5:  # (then no narrowing for a while: it would bring the window back)
                cal[C_LOCK] = 8
            n = _cal_rescale(hp, n, cal, slab, pool, 0.5)
        elif per > CAL_CAP and 16 * cal[C_NFAR] < cal[C_CNT] and cal[C_LOCK] == 0:  # slabs overflowing
            n = _cal_rescale(hp, n, cal, slab, pool, 2.0)
    return n


@njit(cache=True, nogil=True)
def cal_split(hp, n, cal, slab, pool):
    """Split a current bucket that grew past ``cal[C_BIG]`` entries (buckets too wide for
    the keys): 4 times narrower; if that leaves it as large (equal keys), the limit
    doubles. (The pool must have room for every entry.)"""
    n = _cal_rescale(hp, n, cal, slab, pool, 4.0)
    if 2 * n > cal[C_BIG]:
        cal[C_BIG] *= 2
    return n


def new_calendar(width: float, seeds: Sequence[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A calendar queue of buckets ``width`` wide (> 0; it adapts) holding the ``seeds``
    (states) at key and cost 0: ``(cal, slab, pool, heap)``."""
    cal = np.full(CAL_LEN, -1, dtype=np.int64)
    cal[[C_CUR, C_CNT, C_HW, C_NFAR, C_STEPS, C_DRAINED]] = 0
    cal[C_N:] = 0
    cal[C_INV] = np.float64(1.0 / width).view(np.int64)
    cal[C_BIG] = 1 << 14
    cal[C_RESCALES] = 0
    cal[C_LOCK] = 0
    slab = np.zeros(CAL_SLOT * CAL_NB)
    pool = np.zeros(4 * (1 << 12))
    heap = np.zeros(3 * max(1 << 14, 2 * len(seeds)))
    heap[1:3 * len(seeds):3] = seeds  # all keys 0: already a heap
    return cal, slab, pool, heap
