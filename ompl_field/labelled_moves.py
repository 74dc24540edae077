"""Labelled move sets: the search's hook for lattices whose state carries more than the heading.

A labelled move set is a set of ``nd`` moves (a power of two, at most
:data:`MAX_LABELLED_MOVES`) that the heading search runs on as it runs on the 8 lattice
moves: its state is (cell, arrival move), its turn table ``[arrival move, next move]``
says which move may follow which. Each move is one of the 8 single steps with a label (a
counter, a class of the bend behind it): move ``k`` steps in heading :attr:`heading` ``[k]``,
and move ``(k + nd / 2) % nd`` is its step reversed (the kernel's convention), so the
labels of heading ``h`` and of ``h + 4`` are laid out alike (``k = h * labels + j``). A
move costs its single step's cost, so the search without labels over the 8 single steps
is a relaxation of it (a lower bound, and its route is the labelled search's route when
:meth:`LabelledMoves.from_single` can label it).

:class:`LabelledMoves` is what the search needs of such a set;
:func:`single_step_kernel_moves` builds the kernel's move arrays of one.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any, Optional, Protocol

import numpy as np

from .lattice import DC, DR, STEP, UX, UY, move_table

__all__ = ["MAX_LABELLED_MOVES", "LabelledMoves", "single_step_kernel_moves"]

#: The most moves the search kernel holds: its per-cell mask of the moves relaxed
#: (``cover``) is 32 bits wide.
MAX_LABELLED_MOVES = 32


class LabelledMoves(Protocol):
    """What the heading search needs of a labelled move set (see the module docstring)."""

    @property
    def n_moves(self) -> int:
        """``nd``: the number of moves (a power of two, 8 <= nd <= 32)."""

    @property
    def heading(self) -> np.ndarray:
        """(nd,) the lattice heading 0..7 each move steps in."""

    @property
    def kernel_moves(self) -> tuple:
        """The kernel's move arrays, :func:`single_step_kernel_moves`."""

    @property
    def turn_table(self) -> np.ndarray:
        """(nd, nd) bool ``[arrival move, next move]``."""

    @property
    def info(self) -> dict[str, Any]:
        """What the search adds to its result's ``extra``."""

    def start_allowed(self, start_headings: np.ndarray) -> np.ndarray:
        """(nd,) the moves the start allows, from the 8 headings the vehicle may leave in."""

    def cube(self, cube8: np.ndarray) -> np.ndarray:
        """The (rows, cols, nd) move costs from the cell-major (rows, cols, 8) ones of the
        single steps (a stored lattice's)."""

    def from_single(self, path: tuple) -> Optional[tuple]:
        """An 8-move route ``(rows, cols, headings)`` (every cell and its arrival heading,
        the first entry the start's) as ``(rows, cols, moves)`` of the labelled set, or None
        when it is not one of its routes."""

    def expand(self, path: tuple) -> tuple:
        """A labelled route ``(rows, cols, moves)`` as ``(rows, cols, headings)``."""


@lru_cache(maxsize=None)
def _kernel_moves(heading: tuple) -> tuple:
    nd = len(heading)
    if nd < 8 or nd > MAX_LABELLED_MOVES or nd & (nd - 1):
        raise ValueError(f"a labelled move set has a power of two of moves, 8 to {MAX_LABELLED_MOVES}, got {nd}")
    h = np.array(heading, dtype=np.int64)
    half = nd // 2
    if not np.array_equal(h[(np.arange(nd) + half) % nd], (h + 4) % 8):
        raise ValueError("move k + nd/2 must step in the heading opposite to move k's")
    tab = move_table(8)
    arrs = (DR[h], DC[h], UX[h], UY[h], STEP[h])
    out = tuple(np.ascontiguousarray(a) for a in arrs) + (nd.bit_length() - 1,) + tuple(
        np.ascontiguousarray(np.asarray(a)[h]) for a in (tab.pieces, tab.cross, tab.n_cross))
    for a in out:
        if isinstance(a, np.ndarray):
            a.flags.writeable = False
    return out


def single_step_kernel_moves(heading: np.ndarray) -> tuple:
    """``(dr, dc, ux, uy, step, shift, pieces, cross, n_cross)`` (the layout of the search's
    move sets; ``nd = 1 << shift``) of moves that are each the single step in ``heading[k]``;
    ValueError unless ``nd`` is a power of two within the kernel's limits and move
    ``k + nd / 2`` steps against move ``k``."""
    return _kernel_moves(tuple(int(v) for v in np.asarray(heading).ravel()))
