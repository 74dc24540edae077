"""Visiting orders on an asymmetric cost matrix: Held-Karp (exact), the paper's PSO, and a
local-search polish. Orders are lists of node indices; open paths may fix the start
and/or the end; closed tours return to the start.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike
from numba import njit

__all__ = ["order_cost", "held_karp", "pso", "polish", "inertia_weight", "SOLVERS", "EXACT_MAX"]

#: The tour solvers (:func:`ompl_field.tours.plan_tour`'s ``solver``): ``auto`` is Held-Karp
#: up to :data:`EXACT_MAX` targets, the swarm beyond.
SOLVERS = ("auto", "exact", "pso")
#: Largest target count that ``solver="auto"`` solves exactly (Held-Karp).
EXACT_MAX = 12


def order_cost(C: np.ndarray, order: Sequence[int], closed: bool = False) -> float:
    """Cost of visiting ``order`` on ``C`` (closed: back to the first node)."""
    c = float(sum(C[a, b] for a, b in zip(order[:-1], order[1:])))
    return c + float(C[order[-1], order[0]]) if closed else c


def inertia_weight(k: int, iterations: int, w_initial: float = 0.9, w_final: float = 0.4) -> float:
    """Inertia of iteration ``k`` (0-based) of ``iterations`` by eq. 16,
    ``w = w_i - (w_i - w_m) (g_k / g_m)^2``, counting ``g_k / g_m = k / (iterations - 1)``
    so the first iteration uses ``w_i`` and the last exactly ``w_m`` (a single iteration
    uses ``w_i``).

    Examples
    --------
    >>> inertia_weight(0, 100), inertia_weight(99, 100)
    (0.9, 0.4)
    """
    if not (isinstance(iterations, int) and iterations >= 1):
        raise ValueError(f"iterations must be a positive integer, got {iterations!r}")
    if not 0 <= k < iterations:
        raise ValueError(f"k must be in [0, {iterations}), got {k!r}")
    frac = k / (iterations - 1) if iterations > 1 else 0.0
    return w_initial - (w_initial - w_final) * frac ** 2


def _check(C: ArrayLike, start: Optional[int], end: Optional[int], closed: bool) -> tuple[np.ndarray, int]:
    C = np.asarray(C, dtype=float)
    n = C.shape[0]
    if C.ndim != 2 or C.shape != (n, n) or n < 2:
        raise ValueError(f"cost matrix must be square with at least 2 nodes, got shape {C.shape}")
    if closed and end is not None:
        raise ValueError("a closed tour has no separate end")
    if start is not None and end is not None and start == end and n > 1:
        raise ValueError("start and end must differ for an open path")
    return C, n


def held_karp(C: np.ndarray, start: Optional[int] = 0, end: Optional[int] = None,
              closed: bool = False) -> tuple[Optional[list[int]], float]:
    """Exact least-cost order by dynamic programming over subsets, O(2^n n^2).

    Returns ``(order, cost)``; ``start=None`` lets the path start anywhere (open only).
    """
    C, n = _check(C, start, end, closed)
    if closed and start is None:
        start = 0
    starts = [start] if start is not None else list(range(n))
    best: tuple[float, Optional[list[int]]] = (math.inf, None)
    for s in starts:
        others = [i for i in range(n) if i != s]
        m = len(others)
        full = (1 << m) - 1
        dp = np.full((1 << m, m), np.inf)
        parent = np.full((1 << m, m), -1, dtype=np.int64)
        for j, v in enumerate(others):
            dp[1 << j, j] = C[s, v]
        for mask in range(1, 1 << m):
            row = dp[mask]
            for j in range(m):
                if not (mask >> j) & 1 or not np.isfinite(row[j]):
                    continue
                base = row[j]
                vj = others[j]
                for k in range(m):
                    if (mask >> k) & 1:
                        continue
                    nm = mask | (1 << k)
                    val = base + C[vj, others[k]]
                    if val < dp[nm, k]:
                        dp[nm, k] = val
                        parent[nm, k] = j
        cand: list[tuple[float, int]]
        if m == 0:
            cand = [(0.0, -1)]  # the start alone: no last node to trace back from
        else:
            ends = range(m) if end is None else [others.index(end)] if end != s else []
            cand = []
            for j in ends:
                tot = dp[full, j] + (C[others[j], s] if closed else 0.0)
                cand.append((tot, j))
        for tot, j in cand:
            if tot < best[0]:
                order: list[int] = []
                mask, jj = full, j
                while jj != -1 and mask:
                    order.append(others[jj])
                    pj = parent[mask, jj]
                    mask &= ~(1 << jj)
                    jj = pj
                best = (tot, [s] + order[::-1])
    if best[1] is None:
        return None, math.inf
    return best[1], float(best[0])


def _decode(keys: np.ndarray, free: list[int], start: Optional[int], end: Optional[int]) -> list[int]:
    mid = [free[i] for i in np.argsort(keys, kind="stable")]
    return ([start] if start is not None else []) + mid + ([end] if end is not None else [])


def _encode(keys: np.ndarray, order: list[int], slot: dict[int, int]) -> np.ndarray:
    """Keys whose argsort gives ``order``'s free nodes: the same key values, re-ranked
    (``slot[node]`` is the node's key index). Used to write a polished order back into a
    particle (Lamarckian learning)."""
    out = np.empty_like(keys)
    out[[slot[v] for v in order if v in slot]] = np.sort(keys)
    return out


def pso(C: np.ndarray, start: Optional[int] = 0, end: Optional[int] = None, closed: bool = False,
        seed: int = 0, particles: int = 20, iterations: int = 100, c1: float = 2.0, c2: float = 2.0,
        w_initial: float = 0.9, w_final: float = 0.4, polish_result: bool = True,
        memetic: bool = True) -> tuple[list[int], float]:
    """The paper's particle swarm (section 2.4) with random-key encoding.

    Each particle holds one key per free node; the order is the argsort of the keys.
    Velocities follow eq. 14, positions eq. 15, inertia eq. 16
    (:func:`inertia_weight`: ``w_initial`` in the first iteration, ``w_final`` exactly in
    the last). Initial keys are U(0, 1), velocities
    U(-0.5, 0.5) (the paper leaves both open).

    ``memetic`` (default): each particle's initial order, and every new global best, is
    finished by :func:`polish` and written back into the particle's keys (Lamarckian
    learning), so the swarm searches between local optima instead of inside one basin.
    ``polish_result`` (default): the particles' best orders are polished at the end and
    the cheapest is kept. ``memetic=False, polish_result=False`` is the paper's bare swarm.
    Returns ``(order, cost)``.
    """
    C, n = _check(C, start, end, closed)
    if closed and start is None:
        start = 0
    rng = np.random.default_rng(seed)
    free = [i for i in range(n) if i != start and i != end]
    slot = {v: i for i, v in enumerate(free)}
    d = len(free)
    if d == 0:
        order = _decode(np.zeros(0), free, start, end)
        return order, order_cost(C, order, closed)
    X = rng.random((particles, d))
    V = rng.uniform(-0.5, 0.5, (particles, d))
    fs, fe = start is not None, end is not None

    def fit(x: np.ndarray) -> float:
        return order_cost(C, _decode(x, free, start, end), closed)

    def learn(x: np.ndarray) -> tuple[np.ndarray, float]:
        o, c = polish(C, _decode(x, free, start, end), fs, fe, closed)
        return _encode(x, o, slot), c

    if memetic:
        for i in range(particles):
            X[i], _ = learn(X[i])
    F = np.array([fit(x) for x in X])
    P, PF = X.copy(), F.copy()
    g = int(np.argmin(PF))
    G, GF = P[g].copy(), PF[g]
    for k in range(iterations):
        w = inertia_weight(k, iterations, w_initial, w_final)  # eq. 16
        r1 = rng.random((particles, d))
        r2 = rng.random((particles, d))
        V = w * V + c1 * r1 * (P - X) + c2 * r2 * (G - X)  # eq. 14
        X = X + V  # eq. 15
        F = np.array([fit(x) for x in X])
        better = F < PF
        P[better], PF[better] = X[better], F[better]
        g = int(np.argmin(PF))
        if PF[g] < GF:
            G, GF = P[g].copy(), PF[g]
            if memetic:
                G, GF = learn(G)
                P[g], PF[g] = G, GF
    order = _decode(G, free, start, end)
    out = (order, float(order_cost(C, order, closed)))
    if polish_result:
        # finish every particle's personal best, keep the cheapest (ties: the swarm's best)
        seen = {tuple(order)}
        out = polish(C, order, fs, fe, closed)
        for i in np.argsort(PF, kind="stable"):
            o = _decode(P[i], free, start, end)
            if tuple(o) in seen:
                continue
            seen.add(tuple(o))
            cand = polish(C, o, fs, fe, closed)
            if cand[1] < out[1] - 1e-9:
                out = cand
    return out


def polish(C: np.ndarray, order: Sequence[int], fixed_start: bool = True, fixed_end: bool = False,
           closed: bool = False) -> tuple[list[int], float]:
    """Local search for asymmetric costs: or-opt moves (relocate a run of 1-3 nodes), then
    for each pair a swap and a run reversal (2-opt, costed in full since reversing changes
    asymmetric legs); first improvement, until no move helps. Compiled (numba).
    Returns ``(order, cost)``."""
    C = np.ascontiguousarray(C, dtype=np.float64)
    o = np.asarray(order, dtype=np.int64).copy()
    lo = 1 if (fixed_start or closed) else 0
    hi = len(o) - (1 if fixed_end else 0)
    cost = _polish_kernel(C, o, lo, hi, closed)
    return [int(v) for v in o], float(cost)


@njit(cache=True)
def _path_cost(C: np.ndarray, o: np.ndarray, closed: bool) -> float:
    c = 0.0
    for i in range(len(o) - 1):
        c += C[o[i], o[i + 1]]
    if closed:
        c += C[o[len(o) - 1], o[0]]
    return c


@njit(cache=True)
def _first_improvement(C: np.ndarray, o: np.ndarray, lo: int, hi: int, closed: bool, best: float,
                       cand: np.ndarray) -> float:
    """Scan the neighbourhood of ``o`` in a fixed order; on the first candidate cheaper
    than ``best`` copy it into ``o`` and return its cost, else return ``best``."""
    n = len(o)
    for seg in range(1, 4):  # or-opt: move o[i:i+seg] to slot j of the rest
        for i in range(lo, hi - seg + 1):
            for j in range(lo, hi - seg + 1):
                if j == i:
                    continue
                k = 0
                for p in range(n - seg):
                    if p == j:
                        for q in range(seg):
                            cand[k] = o[i + q]
                            k += 1
                    cand[k] = o[p] if p < i else o[p + seg]
                    k += 1
                if j == n - seg:
                    for q in range(seg):
                        cand[k] = o[i + q]
                        k += 1
                c = _path_cost(C, cand, closed)
                if c < best - 1e-9:
                    o[:] = cand
                    return c
    for i in range(lo, hi):
        for j in range(i + 1, hi):
            cand[:] = o  # swap
            cand[i], cand[j] = o[j], o[i]
            c = _path_cost(C, cand, closed)
            if c < best - 1e-9:
                o[:] = cand
                return c
            cand[:] = o  # reverse o[i..j]
            for q in range(j - i + 1):
                cand[i + q] = o[j - q]
            c = _path_cost(C, cand, closed)
            if c < best - 1e-9:
                o[:] = cand
                return c
    return best


@njit(cache=True)
def _polish_kernel(C: np.ndarray, o: np.ndarray, lo: int, hi: int, closed: bool) -> float:
    best = _path_cost(C, o, closed)
    cand = np.empty_like(o)
    while True:
        c = _first_improvement(C, o, lo, hi, closed, best, cand)
        if c == best:
            return best
        best = c
