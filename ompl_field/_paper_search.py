"""The paper's A* as written (Ma et al. 2023, section 2.3, eq. 1-9): a search over cells.

The paper's improved A* keeps one ``G`` and one parent per cell and closes each cell
once. Extending a node checks the bend parent -> current -> child against the vehicle's
turning rule (§2.3.3): "When the path bend of the extending node was less than the
minimum turning angle of the vehicle, the node would be added to the list of impassable
nodes." ``G(n) = G' + Cost * sqrt(dx^2 + dy^2)`` (eq. 4; here the move's cost from the
lattice, the same numbers every planner of the package uses) and ``H(n) = Cost * D``
(eq. 5: the cost per metre of the move that reached ``n``, times the straight planar
distance ``D`` to the target). Traditional A* (eq. 1-3) is the same search with the
distance objectives, no turning rule and ``H = D``.

This is weaker than :func:`ompl_field.search.lattice_search`, which searches (cell,
arrival heading) states: a cell reached first along a cheap arrival whose heading forbids
every exit is closed with that arrival for good, so the paper's search can miss routes (or
return dearer ones) that the heading search finds. Routes it returns obey the turning
rule: a closed cell's parent never changes, so every bend on the returned path was
checked when its last cell was opened.

Choices the paper leaves open, and what this module does:

- **What "added to the list of impassable nodes" blocks.** ``bend="cell"`` (default,
  the literal reading): the child cell joins the impassable list for the rest of the
  search; it is never opened or improved again, from any parent. An entry it already has
  in the open list (reached earlier with an allowed bend) stays there and is expanded as
  usual, as in the common open/closed-list implementation where impassable nodes are put
  on the closed list and the open list is not searched for them. ``bend="move"``: only
  that parent -> child move is refused; the child can still be reached from another
  parent. The slope sentence of §2.3.2 ("also regarded as an impassable node") is applied
  to moves only: a move over the slope limits, into an impassable cell or off the raster
  is an ``inf`` in the lattice and is skipped, as for every planner of the package.
- **The start's heading.** The start has no parent, so its first move has no bend to
  check: every first move is allowed by the turning rule. With the slope constraints on,
  the first move must also be one the vehicle can stand at the start facing
  (``start_allowed``, the same stance check as EnergyAStar's). The goal is reached in any
  heading.
- **Termination.** When the goal cell is selected for expansion (taken from the open
  list), not when it is first generated.
- **Tie-breaking.** The open list is ordered by ``F = G + H``; among equal ``F`` the entry
  whose key was set first is taken first (first in, first out; a cell whose ``G``
  improves gets a new key and a new place in that order). A cell's ``G`` and parent are
  replaced only by a strictly smaller ``G``. Neighbours are generated in heading order E,
  NE, N, NW, W, SW, S, SE.
- **H of eq. 5 for the start** is never needed (the start is expanded first). ``Cost`` of
  eq. 5 is the cost of the move into ``n`` divided by its planar length, so ``H`` changes
  when a cell's parent changes.
- **Traditional A* in the 3-D model** (Fig. 10a) keeps ``H`` of eq. 3, the planar
  straight distance (admissible for the surface distance, as for the planar one).

Grid rules: ``cost[k, r, c]`` is the cost of the move from cell (r, c) in heading k (``inf``
= not allowed), headings 0..7 = E, NE, N, NW, W, SW, S, SE, row 0 north; the turn table is
``allowed[arrival heading, next heading]`` (:meth:`ompl_field.Vehicle.allowed_turns`).
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any, Callable, Optional

import numpy as np
from numba import njit

from .lattice import DC, DR, STEP
from .search_result import SearchResult, timed_out

if TYPE_CHECKING:
    from .physics import Physics

__all__ = ["CELL_HEURISTICS", "BENDS", "paper_search", "field_cell_search"]

#: ``paper``: eq. 5; ``distance``: eq. 3 (metres, for the distance objectives);
#: ``admissible``: ``max(0, h_a * octile + h_b * (z_goal - z))`` as EnergyAStar's; ``none``.
CELL_HEURISTICS = ("paper", "distance", "admissible", "none")
#: What a forbidden bend blocks: the child ``cell`` (literal) or only that ``move``.
BENDS = ("cell", "move")

_H = {"none": 0, "admissible": 1, "paper": 2, "distance": 3}
_RUNNING, _DONE, _EXHAUSTED = 0, 1, 2


# binary min-heap on (f, seq): f first, then the order keys were set (first in, first out)
@njit(cache=True, nogil=True)
def _less(f1: float, q1: int, f2: float, q2: int) -> bool:
    return f1 < f2 or (f1 == f2 and q1 < q2)


@njit(cache=True, nogil=True, inline="always")
def _put(hf: np.ndarray, hq: np.ndarray, hs: np.ndarray, i: int, f: float, q: int, s: int) -> None:
    hf[i] = f
    hq[i] = q
    hs[i] = s


@njit(cache=True, nogil=True)
def _push(hf: np.ndarray, hq: np.ndarray, hs: np.ndarray, n: int, f: float, q: int, s: int) -> int:
    i = n
    while i > 0:
        p = (i - 1) >> 1
        if not _less(f, q, hf[p], hq[p]):
            break
        _put(hf, hq, hs, i, hf[p], hq[p], hs[p])
        i = p
    _put(hf, hq, hs, i, f, q, s)
    return n + 1


@njit(cache=True, nogil=True)
def _pop(hf: np.ndarray, hq: np.ndarray, hs: np.ndarray, n: int) -> tuple[int, int, int]:
    s = hs[0]
    q0 = hq[0]
    n -= 1
    if n > 0:
        f = hf[n]
        q = hq[n]
        x = hs[n]
        i = 0
        while True:
            c = 2 * i + 1
            if c >= n:
                break
            if c + 1 < n and _less(hf[c + 1], hq[c + 1], hf[c], hq[c]):
                c += 1
            if not _less(hf[c], hq[c], f, q):
                break
            _put(hf, hq, hs, i, hf[c], hq[c], hs[c])
            i = c
        _put(hf, hq, hs, i, f, q, x)
    return s, q0, n


@njit(cache=True, nogil=True)
def _heuristic(hmode: int, h_a: float, h_b: float, z: np.ndarray, r: int, c: int, gr: int, gc: int,
               cell_size: float, ce: float, k: int) -> float:
    if hmode == 1:
        dr = abs(r - gr)
        dc = abs(c - gc)
        oct_ = dr + (math.sqrt(2.0) - 1.0) * dc if dr > dc else dc + (math.sqrt(2.0) - 1.0) * dr
        v = h_a * oct_ * cell_size + h_b * (z[gr, gc] - z[r, c])
        return v if v > 0.0 else 0.0
    if hmode == 2:  # eq. 5: Cost (per metre of the arrival move) * D
        return ce / (STEP[k] * cell_size) * (math.hypot(r - gr, c - gc) * cell_size)
    if hmode == 3:  # eq. 3: D
        return math.hypot(r - gr, c - gc) * cell_size
    return 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def _search_chunk(cost: np.ndarray, allowed: np.ndarray, turns: bool, block_cell: bool, hmode: int, h_a: float,
                  h_b: float, z: np.ndarray, goal: int, cell_size: float, start_allowed: np.ndarray,
                  g: np.ndarray, parent: np.ndarray, head: np.ndarray, closed: np.ndarray, blocked: np.ndarray,
                  key: np.ndarray, hf: np.ndarray, hq: np.ndarray, hs: np.ndarray, counters: np.ndarray,
                  max_expansions: int) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """Advance the cell search by at most ``max_expansions`` expansions.

    ``cost`` cell-major (rows, cols, 8). Per cell: ``g``, ``parent`` (-1: none), ``head``
    (arrival heading, -1 at the start), ``closed``, ``blocked`` (on the impassable list
    by a forbidden bend) and ``key`` (the sequence number of its live open-list entry).
    ``counters`` = [heap size, next sequence number, expansions]. Returns
    ``(status, hf, hq, hs)`` (the heap arrays may have grown).
    """
    rows = cost.shape[0]
    cols = cost.shape[1]
    gr = goal // cols
    gc = goal - gr * cols
    n = counters[0]
    seq = counters[1]
    done = 0
    status = _RUNNING
    while done < max_expansions:
        if n == 0:
            status = _EXHAUSTED
            break
        s, q, n = _pop(hf, hq, hs, n)
        if closed[s] or q != key[s]:  # already expanded, or an entry whose key was replaced
            continue
        closed[s] = 1
        done += 1
        if s == goal:
            status = _DONE
            break
        r = s // cols
        c = s - r * cols
        a = head[s]
        gs = g[s]
        for k in range(8):
            ce = cost[r, c, k]
            if not (ce < np.inf):
                continue  # impassable cell, slope over the limits, off the raster
            t = (r + DR[k]) * cols + (c + DC[k])
            if closed[t]:
                continue
            if a < 0:
                if not start_allowed[k]:
                    continue  # the vehicle cannot stand at the start facing k
            elif turns and not allowed[a, k]:
                if block_cell:
                    blocked[t] = 1  # "added to the list of impassable nodes"
                continue
            if blocked[t]:
                continue
            ng = gs + ce
            if ng < g[t]:
                g[t] = ng
                parent[t] = s
                head[t] = k
                hv = _heuristic(hmode, h_a, h_b, z, r + DR[k], c + DC[k], gr, gc, cell_size, ce, k)
                key[t] = seq
                if n >= hf.shape[0]:
                    m = hf.shape[0] * 2
                    hf2 = np.empty(m, dtype=hf.dtype)
                    hq2 = np.empty(m, dtype=hq.dtype)
                    hs2 = np.empty(m, dtype=hs.dtype)
                    hf2[:n] = hf[:n]
                    hq2[:n] = hq[:n]
                    hs2[:n] = hs[:n]
                    hf, hq, hs = hf2, hq2, hs2
                n = _push(hf, hq, hs, n, ng + hv, seq, t)
                seq += 1
    counters[0] = n
    counters[1] = seq
    counters[2] += done
    return status, hf, hq, hs


def paper_search(cost: np.ndarray, start: tuple[int, int], goal: tuple[int, int], *, cell_size: float,
                 allowed: Optional[np.ndarray] = None, bend: str = "cell", heuristic: str = "paper",
                 z: Optional[np.ndarray] = None, h_a: float = 0.0, h_b: float = 0.0,
                 start_allowed: Optional[np.ndarray] = None,
                 should_stop: Optional[Callable[[], bool]] = None, chunk: int = 200_000) -> SearchResult:
    """The paper's cell A* from ``start`` to ``goal`` (``(row, col)`` cells).

    Parameters
    ----------
    cost : (8, rows, cols) move costs, ``inf`` = not allowed (no copy when it is a view of
        a cell-major (rows, cols, 8) array, as :meth:`ompl_field.Physics.lattice` builds).
    cell_size : metres.
    allowed : (8, 8) bool turn table ``[arrival, next]``, checked against each cell's
        parent; None: no turning rule.
    bend : ``"cell"`` (a forbidden bend puts the child cell on the impassable list) or
        ``"move"`` (only that move is refused); see the module docstring.
    heuristic : one of :data:`CELL_HEURISTICS`; ``z``, ``h_a``, ``h_b`` are used by
        ``"admissible"`` only.
    start_allowed : (8,) bool, headings the first move may take (default all).
    should_stop : called before the search and between chunks of ``chunk`` expansions;
        True stops it with status ``"timeout"``.

    Returns a :class:`ompl_field.search.SearchResult` for the one goal: ``costs[0]``
    (``inf`` when not reached), ``paths[0]`` = (rows, cols, arrival headings; the start
    takes its first move's heading) or None; ``extra``: ``search="cell"``, ``bend``,
    ``blocked_cells`` (cells put on the impassable list by a bend).
    """
    t0 = time.perf_counter()
    cost = np.asarray(cost)
    if cost.ndim != 3 or cost.shape[0] != 8:
        raise ValueError(f"cost must have shape (8, rows, cols), got {cost.shape}")
    if heuristic not in CELL_HEURISTICS:
        raise ValueError(f"heuristic must be one of {', '.join(CELL_HEURISTICS)}, got {heuristic!r}")
    if bend not in BENDS:
        raise ValueError(f"bend must be one of {', '.join(BENDS)}, got {bend!r}")
    if not (math.isfinite(cell_size) and cell_size > 0):
        raise ValueError(f"cell_size must be a positive number of metres, got {cell_size}")
    _, rows, cols = cost.shape
    start = (int(start[0]), int(start[1]))
    goal = (int(goal[0]), int(goal[1]))
    for what, (r, c) in (("start", start), ("goal", goal)):
        if not (0 <= r < rows and 0 <= c < cols):
            raise ValueError(f"{what} cell ({r}, {c}) is outside the {rows}x{cols} grid")
    turns = allowed is not None
    allowed = (np.ones((8, 8), dtype=np.bool_) if allowed is None
               else np.ascontiguousarray(allowed, dtype=np.bool_))
    if allowed.shape != (8, 8):
        raise ValueError(f"allowed must be an 8x8 table, got {allowed.shape}")
    start_allowed = (np.ones(8, dtype=np.bool_) if start_allowed is None
                     else np.ascontiguousarray(start_allowed, dtype=np.bool_))
    if start_allowed.shape != (8,):
        raise ValueError(f"start_allowed must have 8 entries, got shape {start_allowed.shape}")
    zz = np.zeros((rows, cols)) if z is None else np.ascontiguousarray(z, dtype=np.float64)
    extra = {"search": "cell", "bend": bend, "blocked_cells": 0}
    if start == goal:
        return SearchResult("done", np.zeros(1), [(np.array([start[0]]), np.array([start[1]]), np.zeros(1, np.int64))],
                            0, time.perf_counter() - t0, extra)
    if should_stop is not None and should_stop():
        return timed_out(1, time.perf_counter() - t0, 0, extra)
    cm = np.ascontiguousarray(cost.transpose(1, 2, 0), dtype=np.float64)
    n = rows * cols
    s0 = start[0] * cols + start[1]
    gi = goal[0] * cols + goal[1]
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    head = np.full(n, -1, dtype=np.int8)
    closed = np.zeros(n, dtype=np.uint8)
    blocked = np.zeros(n, dtype=np.uint8)
    key = np.full(n, -1, dtype=np.int64)
    hf = np.empty(1 << 12)
    hq = np.empty(1 << 12, dtype=np.int64)
    hs = np.empty(1 << 12, dtype=np.int64)
    g[s0] = 0.0
    key[s0] = 0
    hf[0], hq[0], hs[0] = 0.0, 0, s0
    counters = np.array([1, 1, 0], dtype=np.int64)
    hmode = _H[heuristic]
    while True:
        code, hf, hq, hs = _search_chunk(cm, allowed, turns, bend == "cell", hmode, float(h_a), float(h_b), zz,
                                         gi, float(cell_size), start_allowed, g, parent, head, closed, blocked,
                                         key, hf, hq, hs, counters, int(chunk))
        if code != _RUNNING:
            break
        if should_stop is not None and should_stop():
            extra["blocked_cells"] = int(blocked.sum())
            return timed_out(1, time.perf_counter() - t0, int(counters[2]), extra)
    extra["blocked_cells"] = int(blocked.sum())
    if code != _DONE:
        return SearchResult("exhausted", np.full(1, np.inf), [None], int(counters[2]), time.perf_counter() - t0,
                            extra)
    back = [gi]
    while back[-1] != s0:
        back.append(int(parent[back[-1]]))
    cells = np.array(back[::-1], dtype=np.int64)
    heads = head[cells].astype(np.int64)
    heads[0] = heads[1]
    return SearchResult("done", np.array([g[gi]]), [(cells // cols, cells % cols, heads)], int(counters[2]),
                        time.perf_counter() - t0, extra)



def field_cell_search(physics: Physics, start: tuple[int, int], goal: tuple[int, int], *,
                      objective: str = "energy", constraints: bool = True, turning: bool = True,
                      table: Optional[np.ndarray] = None, path_width: float = 6.0, heuristic: str = "paper",
                      bend: str = "cell", should_stop: Optional[Callable[[], bool]] = None, chunk: int = 200_000,
                      reuse_lattice: bool = True) -> SearchResult:
    """:func:`paper_search` for ``physics.vehicle`` on ``physics.field``, as
    :func:`ompl_field.search.field_search` is for ours: the move costs of
    :meth:`Physics.lattice` under ``objective`` (``constraints`` False: only impassable
    cells are avoided, and the start's stance is not checked), the turn ``table`` (default
    the vehicle's at the field's cell size and ``path_width``) when ``turning``.

    ``extra`` also has ``lattice_built`` and ``lattice_s``; a lattice build stopped by
    ``should_stop`` gives status ``"timeout"`` and ``extra["stopped_in"] == "lattice"``.
    """
    f = physics.field
    built: list[bool] = []
    t0 = time.perf_counter()

    def build_stop() -> bool:  # called only while a lattice is being built
        built.append(True)
        return should_stop is not None and bool(should_stop())

    lat = physics.lattice(objective, constraints, should_stop=build_stop, cache=reuse_lattice)
    info: dict[str, Any] = dict(lattice_built=bool(built), lattice_s=time.perf_counter() - t0)
    if lat is None:
        return timed_out(1, info["lattice_s"], 0, dict(info, stopped_in="lattice", search="cell", bend=bend))
    allowed = None
    if turning:
        allowed = table if table is not None else physics.vehicle.allowed_turns(f.cell_size, path_width)
    res = paper_search(lat.cost, start, goal, cell_size=f.cell_size, allowed=allowed, bend=bend,
                       heuristic=heuristic, z=f.z_filled, h_a=lat.h_a, h_b=lat.h_b,
                       start_allowed=physics.start_headings(start) if constraints else None,
                       should_stop=should_stop, chunk=chunk)
    res.extra.update(info)
    return res


# numba's cache of this module's functions keyed to every source compiled into them
# (ompl_field._kernel_cache: numba's own key is this file alone)
from . import _kernel_cache, lattice  # noqa: E402
_kernel_cache.key_to_sources(globals(), [__file__, lattice.__file__])
