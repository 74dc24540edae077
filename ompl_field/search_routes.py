"""A finished search's routes read back: from the parents where it kept them, else from
its costs (:func:`ompl_field._astar_kernel.descend`,
:func:`~ompl_field._astar_kernel.descend_headings`); and the arrival heading of each cell of
a route of cells (:func:`headings_of`).

Each reader returns None when the reading back failed (flat zero-cost ground can defeat
a walk down the costs); the caller then searches again keeping parents.
"""

from __future__ import annotations

import functools
from typing import Optional

import numpy as np

from . import _astar_kernel as K
from ._kernel_records import SRC_WEIGHTS
from .lattice import move_set
from .search_sources import Source
from .search_store import Store
from .turning import primitive_set

__all__ = ["route_to", "route_from", "route_headings", "headings_of", "offset_moves"]

def _descend(source: Source, g: np.ndarray, start_cell: int, start_allowed: np.ndarray, end_cell: int,
             backward: bool) -> Optional[np.ndarray]:
    """:func:`ompl_field._astar_kernel.descend` on a field or weight-grid source."""
    c, mv = source.cost, source.move_set
    w = c.w if c.kind == SRC_WEIGHTS else None
    cells = K.descend(None, w, c.arrays, c.rows, c.cols, mv, g, start_cell, start_allowed, end_cell, backward)
    return cells if len(cells) else None


def route_to(source: Source, st: Store, start_cell: int, start_allowed: np.ndarray,
             state: int) -> Optional[np.ndarray]:
    """The cells from the start to the cell of ``state`` (a cell, or the start slot) of a
    forward search over cells: read back from the costs on a lean source, else from the
    parents."""
    n_cells = source.rows * source.cols
    if state == n_cells:
        return np.array([start_cell])
    if source.lean:
        return _descend(source, st.g, start_cell, start_allowed, state, backward=False)
    assert st.parent is not None
    return np.concatenate([[start_cell], K.trace(None, st.parent, state, False, n_cells, 1)[1:]])


def route_headings(source: Source, st: Store, allowed: np.ndarray, start_cell: int, start_allowed: np.ndarray,
                   state: int, backward: bool = False) -> Optional[np.ndarray]:
    """The states of the route to ``state`` (the first move's state first; none for the
    start slot) of a search over (cell, heading) states: from the parents where it kept
    them, else read back from its costs (a dense store). ``backward``: of the backward
    side of a bidirectional heading search (no parents; ``allowed`` its reversed table,
    ``start_cell`` the goal)."""
    n_cells = source.rows * source.cols
    nd = source.moves
    if state == n_cells * nd:
        return np.zeros(0, dtype=np.int64)
    if st.parent is not None:
        return K.trace(st.keys, st.parent, state, True, n_cells, nd)[1:]  # (the start slot dropped)
    c, mv = source.cost, source.move_set
    w = c.w if c.kind == SRC_WEIGHTS else None
    states = K.descend_headings(None, w, c.arrays, c.rows, c.cols, mv, st.g,
                                np.ascontiguousarray(allowed, dtype=np.bool_), start_cell, start_allowed, state,
                                backward)
    return states if len(states) else None


def route_from(source: Source, st: Store, cell: int, goal_cell: int,
               start_allowed: np.ndarray) -> Optional[np.ndarray]:
    """The cells from ``cell`` to the goal of a backward search over cells seeded at
    ``goal_cell`` (the first move limited by ``start_allowed``), as :func:`route_to`."""
    if source.lean:
        return _descend(source, st.g, cell, start_allowed, goal_cell, backward=True)
    assert st.parent is not None
    return K.trace(None, st.parent, cell, False, source.rows * source.cols, 1)[::-1].copy()


def headings_of(cells: np.ndarray, cols: int, nd: int, runs: tuple[int, ...] = ()) -> np.ndarray:
    """Arrival heading of each cell of a path (the first takes the first move's heading;
    ``runs``: the moves are the bend primitives')."""
    if len(cells) < 2:
        return np.zeros(len(cells), dtype=np.int64)
    r, c = cells // cols, cells % cols
    dr, dc = np.diff(r), np.diff(c)
    reach, table = offset_moves(nd, runs)
    side = 2 * reach + 1
    ok = (np.abs(dr) <= reach) & (np.abs(dc) <= reach)
    h = np.full(len(dr), -1, dtype=np.int64)
    h[ok] = table[(dr[ok] + reach) * side + dc[ok] + reach]
    if (h < 0).any():
        i = int(np.flatnonzero(h < 0)[0])
        raise ValueError(f"({dr[i]}, {dc[i]}) is not a move of the {nd}-move set")
    return np.concatenate([[h[0]], h])


@functools.lru_cache(maxsize=None)
def offset_moves(nd: int, runs: tuple[int, ...] = ()) -> tuple[int, np.ndarray]:
    """``(reach, table)``: the move index of each offset (dr, dc) within ``reach`` cells at
    ``table[(dr + reach) * (2 reach + 1) + dc + reach]``, -1 for none (where a primitive's
    run is one cell, its offset is the single step's: the single step's index)."""
    mdr, mdc = move_set(nd)[:2] if not runs else primitive_set(*runs)[:2]
    reach = int(max(np.abs(mdr).max(), np.abs(mdc).max()))
    side = 2 * reach + 1
    table = np.full(side * side, -1, dtype=np.int64)
    idx = (np.asarray(mdr) + reach) * side + np.asarray(mdc) + reach
    table[idx[::-1]] = np.arange(nd)[::-1]  # (the last write wins: the lowest index)
    table.flags.writeable = False  # (shared by every call)
    return reach, table
