"""The move sets the searches run on: one registry of their sizes and properties.

A move set is the moves (dr, dc) of a square neighbourhood whose offsets have gcd 1,
ordered counter-clockwise by angle from east (:func:`ompl_field.lattice.move_set` builds
their arrays). Every size is a power of two (a search state packs ``cell << shift |
heading``), every set holds the 8 paper moves at indices ``0, n/8, 2n/8, ...``, and move
``k`` reversed is move ``(k + n/2) % n``. The CLI's ``--moves`` choices, the validation of
every ``moves`` argument and the properties the searches need are answered here.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["MoveSetSpec", "MOVE_SETS", "MOVE_SET_SIZES", "PAPER_MOVES", "check_moves", "spec"]


class MoveSetSpec(NamedTuple):
    """One move set: ``size`` moves of the ``(2 radius + 1)²`` neighbourhood; ``shift`` =
    log2(size); ``octile``: whether the octile distance bounds its routes' lengths (only
    the 8 moves: longer moves cut an octile's corners, and the straight line bounds them)."""

    size: int
    radius: int
    shift: int
    octile: bool
    label: str


#: The move sets by size.
MOVE_SETS: dict[int, MoveSetSpec] = {
    8: MoveSetSpec(8, 1, 3, True, "the paper's 8 moves (3x3 neighbourhood)"),
    16: MoveSetSpec(16, 2, 4, False, "16 moves: the 8 and the knight moves of the 5x5 neighbourhood"),
    32: MoveSetSpec(32, 3, 5, False, "32 moves of the 7x7 neighbourhood"),
}
#: Their sizes, smallest first (the CLI's ``--moves`` choices).
MOVE_SET_SIZES: tuple[int, ...] = tuple(sorted(MOVE_SETS))
#: The size of the paper's own move set (the 8 lattice headings).
PAPER_MOVES = 8

assert all(s.size == 1 << s.shift for s in MOVE_SETS.values())  # the state packing needs powers of two


def check_moves(moves: object, error: type[Exception] = ValueError) -> int:
    """``moves`` as an int when it equals a move set's size, else ``error`` saying which
    there are."""
    if moves not in MOVE_SET_SIZES:
        raise error(f"moves must be one of {', '.join(map(str, MOVE_SET_SIZES))}, got {moves!r}")
    return int(moves)


def spec(moves: int) -> MoveSetSpec:
    """The :class:`MoveSetSpec` of a move-set size (ValueError for none)."""
    return MOVE_SETS[check_moves(moves)]
