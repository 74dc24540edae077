"""The search kernel's inputs grouped as named records: where the move costs come from
(:class:`CostSource`) and the move set (:class:`MoveSet`), with the kernel's mode
constants.

The searches hand these around. The kernels take the field's arrays (:class:`FieldArrays`,
carried by the :class:`CostSource`), the move set and (``search_chunk``) the query's
scalars (:class:`Query`) as records; each input a search may leave out is an argument of
its own, None when unused: numba compiles one variant per pattern of Nones, each with the
branches of the others pruned (numba prunes a branch on ``x is None`` only where ``x`` is
an argument, not a field of a record). Each
array a kernel only reads is handed read-only (numba compiles a read-only array and a
writable one as two types).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["CostSource", "FieldArrays", "MoveSet", "Query", "read_only", "empty", "SRC_CUBE", "SRC_FIELD", "SRC_WEIGHTS", "H_NONE",
           "H_LINEAR", "H_PAPER", "H_TABLE", "H_EUCLID", "H_BIDIR"]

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


class FieldArrays(NamedTuple):
    """The field's arrays a kernel prices moves with, handed to it as one argument (none
    is ever None): elevation ``z``, class index ``ci``, friction and passability tables
    ``mu_lut``, ``pass_lut``, the vehicle's parameters ``prm`` (``P_*``) and flags ``flg``
    (``F_*``) of :mod:`ompl_field._physics_kernel`, the raster's left and top edges
    ``geo``."""

    z: np.ndarray
    ci: np.ndarray
    mu_lut: np.ndarray
    pass_lut: np.ndarray
    prm: np.ndarray
    flg: np.ndarray
    geo: np.ndarray


class CostSource(NamedTuple):
    """Where a search's move costs come from (``kind``: ``SRC_*``). ``SRC_FIELD``: the
    field's arrays ``arrays`` (:class:`FieldArrays`); ``SRC_CUBE``: ``cube[r, c, k]``
    (cell-major stored costs, ``inf`` = not allowed); ``SRC_WEIGHTS``: the weight grid
    ``w``. The arrays of the other kinds are 1-element placeholders. ``arrays.z`` is also
    the elevation of the heuristics' climb term and ``arrays.prm[P_CELL]`` the cell size
    for every kind."""

    kind: int
    cube: np.ndarray
    w: np.ndarray
    arrays: FieldArrays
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
    """The scalars of one search the kernel takes as one record: the grid's ``rows`` and
    ``cols``; ``n_goals``; the heuristic ``hmode`` (``H_*``) and its coefficients ``h_a``,
    ``h_b``; the goal cell ``goal_r``, ``goal_c`` it aims at; ``stop_key`` (stop once the
    next key exceeds it); ``max_expansions`` per chunk; the ``start_cell``;
    ``single_goal`` (the only goal's cell, or -1); ``reverse`` (the reversed lattice)."""

    rows: int
    cols: int
    n_goals: int
    hmode: int
    h_a: float
    h_b: float
    goal_r: int
    goal_c: int
    stop_key: float
    max_expansions: int
    start_cell: int
    single_goal: int
    reverse: bool
