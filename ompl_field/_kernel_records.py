"""The records the compiled search kernels take (:mod:`ompl_field._astar_kernel`,
:mod:`ompl_field._readback_kernel`): a search's inputs as five named tuples instead of
positional arrays.

No field is ever None: an input a search does not use is an empty (or 1-element) array
of the same dtype and writability as the real one, so every search of a kind (the field,
a stored cube, a weight grid) runs the one compiled machine code, and the kernel tests
what it uses at run time (:func:`ompl_field._astar_kernel.search_chunk`'s flags). The
builders here give the placeholders; each array a kernel only reads is handed read-only
(numba compiles a read-only array and a writable one as two types).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["CostSource", "MoveSet", "Query", "StoreArrays", "Meeting", "read_only", "SRC_CUBE", "SRC_FIELD",
           "SRC_WEIGHTS", "H_NONE", "H_LINEAR", "H_PAPER", "H_TABLE", "H_EUCLID", "H_BIDIR", "NO_MEETING",
           "empty"]

SRC_CUBE, SRC_FIELD, SRC_WEIGHTS = 0, 1, 2
H_NONE, H_LINEAR, H_PAPER, H_TABLE, H_EUCLID, H_BIDIR = 0, 1, 2, 3, 4, 5


def read_only(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a``."""
    v = a.view()
    v.flags.writeable = False
    return v


def empty(dtype: type, ndim: int = 1, writable: bool = False) -> np.ndarray:
    """A placeholder: an empty C-contiguous array of ``dtype`` and ``ndim`` dimensions."""
    a: np.ndarray = np.zeros((0,) * ndim, dtype=dtype)
    return a if writable else read_only(a)


class CostSource(NamedTuple):
    """Where a search's move costs come from (``kind``: ``SRC_*``). ``SRC_FIELD``: the
    field's elevation ``z``, class index ``ci``, friction and passability tables
    ``mu_lut``, ``pass_lut``, the vehicle's parameters ``prm`` (``P_*``) and flags ``flg``
    (``F_*``) of :mod:`ompl_field._physics_kernel`, the raster's left and top edges
    ``geo``; ``SRC_CUBE``: ``cube[r, c, k]`` (cell-major stored costs, ``inf`` = not
    allowed); ``SRC_WEIGHTS``: the weight grid ``w``. ``z`` is also the elevation of the
    heuristics' climb term and ``prm[P_CELL]`` the cell size for every kind."""

    kind: int
    cube: np.ndarray
    w: np.ndarray
    z: np.ndarray
    ci: np.ndarray
    mu_lut: np.ndarray
    pass_lut: np.ndarray
    prm: np.ndarray
    flg: np.ndarray
    geo: np.ndarray
    rows: int
    cols: int


class MoveSet(NamedTuple):
    """A move set's per-move arrays: offsets ``dr, dc`` (cells), unit direction ``ux,
    uy``, length ``step`` (cells), the pieces of its segment physics and the cells it
    crosses (``pieces``, ``cross``, ``n_cross``: :func:`ompl_field.lattice.move_table`);
    ``shift``: log2 of the number of moves (a state is ``cell << shift | heading``);
    ``octile``: whether the octile distance bounds its routes' lengths (else the straight
    line does: longer moves cut an octile's corners)."""

    dr: np.ndarray
    dc: np.ndarray
    ux: np.ndarray
    uy: np.ndarray
    step: np.ndarray
    shift: int
    pieces: np.ndarray
    cross: np.ndarray
    n_cross: np.ndarray
    octile: bool


class Query(NamedTuple):
    """What one search looks for (:func:`ompl_field._astar_kernel.search_chunk`):
    ``heading`` (a search over (cell, heading) with the turn table ``allowed`` and its
    bits ``abits``) or over cells; the start (``start_cell``, the moves it allows
    ``start_allowed``); the goals (``single_goal`` >= 0: the only goal's cell, else
    ``goal_id`` per cell, ``n_goals`` of them; ``goal_r, goal_c`` the heuristic's target);
    the heuristic ``hmode`` (``H_*``, ``h_a``, ``h_b``; ``ht`` the per-cell table of
    ``H_TABLE``); ``stop_key``; ``reverse`` (the reversed lattice)."""

    heading: bool
    allowed: np.ndarray
    abits: np.ndarray
    start_cell: int
    start_allowed: np.ndarray
    single_goal: int
    goal_id: np.ndarray
    n_goals: int
    goal_r: int
    goal_c: int
    hmode: int
    h_a: float
    h_b: float
    ht: np.ndarray
    stop_key: float
    reverse: bool


class StoreArrays(NamedTuple):
    """A search's state store and queue: ``keys`` (the sparse table's, empty: dense),
    costs ``g``, ``parent`` (empty: not kept), the ``heap``, ``counters``, ``cover``
    (empty: none) and the calendar queue ``cal, slab, pool`` (empty: the heap alone)."""

    keys: np.ndarray
    g: np.ndarray
    parent: np.ndarray
    heap: np.ndarray
    counters: np.ndarray
    cover: np.ndarray
    cal: np.ndarray
    slab: np.ndarray
    pool: np.ndarray


class Meeting(NamedTuple):
    """A bidirectional search's shared arrays: the other side's costs ``g_other`` (empty:
    the search runs one way), ``meet`` (``M_*``) and the pages each side wrote ``seen``."""

    g_other: np.ndarray
    meet: np.ndarray
    seen: np.ndarray


#: The :class:`Meeting` of a search that runs one way.
NO_MEETING = Meeting(empty(np.int64), np.zeros(8), np.zeros((0, 0), dtype=np.uint8))
