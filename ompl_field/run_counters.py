"""The run-counter lattice: the paper's ring rule, with bends kept far enough apart to drive.

The paper's ring rule (:func:`ompl_field.lattice.allowed_turn_table`) checks each bend
between two consecutive moves on its own. Bends on successive cells compound: two corners
turning by ``phi1`` and ``phi2`` need a straight run of
``r * (tan(phi1 / 2) + tan(phi2 / 2))`` between them (:func:`ompl_field.fillet.bend_pair_run_m`)
for a vehicle of minimum turning radius ``r`` to drive them (the fillet measure of
:mod:`ompl_field.fillet`). Where some pair of bends the table allows needs more than one
cell (:func:`ompl_field.fillet.counters_bind`: at 6 m a 90 degree corner next to a 45
degree bend needs 7.47 m for the medium class), the search runs on this lattice instead.

Its state is (cell, label) with the label ``(h, phi, n)``: the heading ``h`` of the move
that arrived, the turn ``phi`` of the bend that began the current straight run (``free``
on the first segment, which bounds nothing) and the run's length ``n`` in cells, capped at
``K``, the most any pair needs. Straight on, ``(h, phi, n) -> (h, phi, min(n + 1, K))``;
a bend to ``h'`` turning by ``phi'`` is allowed iff the ring table allows ``h -> h'`` and
``n * step(h) * cell >= r * (tan(phi / 2) + tan(phi' / 2))`` (always from ``free``), and
leads to ``(h', phi', 1)``. The goal is reached in any label (the last segment is free
too). So a route of this lattice is exactly a route of the ring table whose corners all
fillet at ``r`` or more: every drivable route of the paper's rule is kept, each
undrivable one refused.

The labels that allow the same futures are merged (the automaton minimised, Moore's
partition refinement: the same routes), and laid out as moves ``k = h * L + j`` of the
labelled move set (:mod:`ompl_field.labelled_moves`; ``j = 0`` the free label, L a power
of two): 32 moves at 6 m for every preset vehicle (4 labels per heading), 16 at 30 m for
the large class (its 135 degree bends between a diagonal and a straight move).

>>> lat = counter_lattice(_table_of("medium", 6.0), 5.28, 6.0)
>>> lat.n_moves, lat.labels
(32, 4)
"""

from __future__ import annotations

import copy
import logging
import math
from functools import lru_cache
from typing import Any, Optional

import numpy as np
from numpy.typing import ArrayLike

from .fillet import bend_pair_run_m, counters_bind
from .labelled_moves import MAX_LABELLED_MOVES, single_step_kernel_moves

__all__ = ["CounterLattice", "counter_lattice", "turning_counters", "labels_needed", "run_counter_graph_labels"]

logger = logging.getLogger("ompl_field")

#: The label class of the first segment (no bend behind it).
FREE = 0


def _bend(h0: int, h1: int) -> int:
    """The bend from heading h0 to h1 in multiples of 45 degrees (0..4)."""
    d = (int(h1) - int(h0)) % 8
    return min(d, 8 - d)


class _Raw:
    """The unminimised automaton: states ``(h, phi class 0..3, n)``, ``delta(state, h')``."""

    def __init__(self, table: np.ndarray, r: float, s: float) -> None:
        self.table = table
        step = [s * (math.sqrt(2.0) if h % 2 else 1.0) for h in range(8)]
        # need[h][c][c2]: the cells of run in h a bend of class c2 needs after one of class c
        self.need = [[[0 if c == FREE else max(1, math.ceil(bend_pair_run_m(r, 45 * c, 45 * c2) / step[h] - 1e-9))
                       for c2 in range(5)] for c in range(5)] for h in range(8)]
        # K: the longest run any pair of bends the table allows needs
        self.k = max([1] + [self.need[h][_bend(h0, h)][_bend(h, h1)] for h in range(8) for h0 in range(8)
                            for h1 in range(8) if h0 != h != h1 and table[h0, h] and table[h, h1]])

    def delta(self, st: tuple[int, int, int], h1: int) -> Optional[tuple[int, int, int]]:
        h, c, n = st
        if h1 == h:
            return h, c, min(n + 1, self.k)
        b = _bend(h, h1)
        if b == 4 or not self.table[h, h1] or n < self.need[h][c][b]:
            return None
        return h1, b, 1

    def start(self, h: int) -> tuple[int, int, int]:
        return h, FREE, self.k


def run_counter_graph_labels(table: ArrayLike, min_radius_m: float, cell_size: float) -> tuple[list, Any]:
    """The unminimised labels reachable from the start (``(h, phi class, n)``, ``phi`` in
    multiples of 45 degrees, 0 the free class) and their transition function
    ``delta(label, h') -> label or None``: the explicit graph a test's oracle searches."""
    raw = _Raw(np.asarray(table, dtype=bool), float(min_radius_m), float(cell_size))
    seen = {raw.start(h) for h in range(8)}
    todo = list(seen)
    while todo:
        st = todo.pop()
        for h1 in range(8):
            nxt = raw.delta(st, h1)
            if nxt is not None and nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return sorted(seen), raw


class CounterLattice:
    """The run-counter lattice of one ring table, vehicle radius and cell size as a
    labelled move set (:class:`ompl_field.labelled_moves.LabelledMoves`)."""

    def __init__(self, table: np.ndarray, min_radius_m: float, cell_size: float) -> None:
        states, raw = run_counter_graph_labels(table, min_radius_m, cell_size)
        block = _minimise(states, raw)
        labels, per = _layout(states, raw, block)
        nd = 8 * labels
        if nd > MAX_LABELLED_MOVES:
            raise ValueError(f"the run counters of a vehicle of minimum turning radius {min_radius_m:g} m at "
                             f"{cell_size:g} m cells need {nd} moves; the search holds at most {MAX_LABELLED_MOVES}")
        index = {b: h * labels + j for h in range(8) for j, b in enumerate(per[h])}
        move_of = {st: index[block[st]] for st in states}
        nxt = np.full((nd, 8), -1, dtype=np.int64)
        for st in states:
            for h1 in range(8):
                t = raw.delta(st, h1)
                if t is not None:
                    nxt[move_of[st], h1] = move_of[t]
        heading = np.repeat(np.arange(8, dtype=np.int64), labels)
        allowed = np.zeros((nd, nd), dtype=bool)
        for k in range(nd):
            for h1 in range(8):
                if nxt[k, h1] >= 0:
                    allowed[k, nxt[k, h1]] = True
        for a in (nxt, heading, allowed):
            a.flags.writeable = False
        self.labels = labels
        self.run_cap = raw.k
        self.next_move = nxt
        self._heading = heading
        self._allowed = allowed
        self._kernel = single_step_kernel_moves(heading)
        self._info: dict[str, Any] = dict(run_counters=dict(labels=labels, moves=nd, run_cap=raw.k))

    def with_info(self, **more: Any) -> "CounterLattice":
        """A copy whose :attr:`info` has ``more`` too."""
        out = copy.copy(self)
        out._info = dict(self._info, run_counters=dict(self._info["run_counters"], **more))
        return out

    @property
    def n_moves(self) -> int:
        return 8 * self.labels

    @property
    def heading(self) -> np.ndarray:
        return self._heading

    @property
    def kernel_moves(self) -> tuple:
        return self._kernel

    @property
    def turn_table(self) -> np.ndarray:
        return self._allowed

    @property
    def info(self) -> dict[str, Any]:
        return dict(self._info)

    def start_allowed(self, start_headings: np.ndarray) -> np.ndarray:
        """The free label of each heading the vehicle may leave the start in."""
        out = np.zeros(self.n_moves, dtype=bool)
        out[::self.labels] = np.asarray(start_headings, dtype=bool)
        return out

    def cube(self, cube8: np.ndarray) -> np.ndarray:
        """The (rows, cols, nd) move costs from the cell-major (rows, cols, 8) ones: each
        labelled move costs its single step."""
        return np.repeat(np.asarray(cube8), self.labels, axis=2)

    def from_single(self, path: tuple) -> Optional[tuple]:
        rows, cols, heads = (np.asarray(a) for a in path)
        mv = np.zeros(len(rows), dtype=np.int64)
        if len(rows) > 1:
            k = int(heads[1]) * self.labels
            mv[1] = k
            for i in range(2, len(rows)):
                k = int(self.next_move[k, int(heads[i])])
                if k < 0:
                    return None
                mv[i] = k
            mv[0] = mv[1]
        return rows, cols, mv

    def expand(self, path: tuple) -> tuple:
        rows, cols, mv = path
        return rows, cols, (np.asarray(mv, dtype=np.int64) // self.labels).astype(np.int64)


def _minimise(states: list, raw: _Raw) -> dict:
    """Moore's partition refinement of the automaton (every state accepting, a missing
    transition a dead end): states in one block allow the same heading sequences. Blocks
    never mix headings (a state's heading is the move's)."""
    def first(st: tuple) -> tuple:
        return (st[0],) + tuple(raw.delta(st, h1) is not None for h1 in range(8))

    keys = sorted({first(st) for st in states})
    block = {st: keys.index(first(st)) for st in states}
    while True:
        sig = {st: (block[st],) + tuple(-1 if (t := raw.delta(st, h1)) is None else block[t] for h1 in range(8))
               for st in states}
        ks = sorted(set(sig.values()))
        new = {st: ks.index(sig[st]) for st in states}
        if len(ks) == len(set(block.values())):
            return new
        block = new


@lru_cache(maxsize=64)
def _cached(table_bits: bytes, r: float, s: float) -> CounterLattice:
    table = np.frombuffer(table_bits, dtype=bool).reshape(8, 8)
    return CounterLattice(table, r, s)


def counter_lattice(table: ArrayLike, min_radius_m: float, cell_size: float) -> CounterLattice:
    """The :class:`CounterLattice` of the 8-heading ring ``table`` (cached)."""
    t = np.ascontiguousarray(table, dtype=bool)
    if t.shape != (8, 8):
        raise ValueError(f"table must be 8x8, got {t.shape}")
    return _cached(t.tobytes(), float(min_radius_m), float(cell_size))


def turning_counters(table: ArrayLike, min_radius_m: float, cell_size: float) -> Optional[CounterLattice]:
    """The run-counter lattice where the ring ``table`` needs it
    (:func:`ompl_field.fillet.counters_bind`), else None (the ring table's search as it is).

    Where its labels would not fit the search's :data:`MAX_LABELLED_MOVES` moves (cells of
    6.5 to 11.5 m, where the 135 degree bends' long runs make 5 or more labels a heading),
    the widest bends the table allows are left out until they fit (``info["dropped_turn_deg"]``):
    its routes are still drivable and obey the ring rule, but that turn is not made."""
    t = np.array(table, dtype=bool)
    if not counters_bind(t, min_radius_m, cell_size):
        return None
    dropped = []
    for c in (3, 2, 1):
        if labels_needed(t, min_radius_m, cell_size) * 8 <= MAX_LABELLED_MOVES:
            break
        for h in range(8):
            for h1 in range(8):
                if _bend(h, h1) == c:
                    t[h, h1] = False
        dropped.append(45 * c)
        logger.info("run counters at %g m cells: %d degree bends left out (the lattice would need more than %d "
                    "moves)", cell_size, 45 * c, MAX_LABELLED_MOVES)
    lat = counter_lattice(t, min_radius_m, cell_size)
    if dropped:
        lat = lat.with_info(dropped_turn_deg=dropped)
    return lat


def labels_needed(table: ArrayLike, min_radius_m: float, cell_size: float) -> int:
    """Labels a heading the run-counter lattice of ``table`` needs (a power of two)."""
    states, raw = run_counter_graph_labels(table, min_radius_m, cell_size)
    return _layout(states, raw, _minimise(states, raw))[0]


def _layout(states: list, raw: _Raw, block: dict) -> tuple[int, list[list[int]]]:
    """Labels a heading (a power of two) and each heading's blocks, the free label first,
    then the others in the order of their raw labels."""
    per: list[list[int]] = [[] for _ in range(8)]
    for st in [raw.start(h) for h in range(8)] + states:
        if block[st] not in per[st[0]]:
            per[st[0]].append(block[st])
    most = max(len(p) for p in per)
    return 1 << (most - 1).bit_length(), per


def _table_of(name: str, cell_size: float, path_width: float = 6.0) -> np.ndarray:
    """(for the doctest) a preset vehicle's ring table."""
    from .vehicles import vehicle

    return vehicle(name).allowed_turns(cell_size, path_width)
