"""Where a search takes its move costs from (:class:`Source`) and its moves.

A source wraps the kernel's :class:`~ompl_field._kernel_records.CostSource`: the field
itself (the kernel computes each move's physics as it relaxes it), a stored cube of move
costs, or an isotropic weight grid. Every array the kernel reads is handed to it
read-only (a read-only and a writable array are two types to numba: two compiled variants).
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any, NamedTuple, Optional

import numpy as np

from ._kernel_records import SRC_CUBE, SRC_FIELD, SRC_WEIGHTS, CostSource, FieldArrays, MoveSet, empty, read_only
from .fillet import drivable_ring_table
from ._physics_kernel import P_CELL
from .labelled_moves import LabelledMoves
from .lattice import move_set, move_table
from .move_sets import MOVE_SETS, PAPER_MOVES
from .run_counters import turning_counters
from .turning import primitive_headings, primitive_moves, primitive_runs, primitive_set, uses_primitives

if TYPE_CHECKING:
    from .physics import Physics

__all__ = ["Source", "TurningMoves", "turning_moves", "cube_source", "field_source", "weights_source",
           "move_record", "primitive_cube", "NO_ELEVATION"]

#: The elevation of a source that has none (read-only float32, as a field's elevation).
NO_ELEVATION = read_only(np.zeros((1, 1), dtype=np.float32))
_NO_CUBE = read_only(np.zeros((1, 1, 1)))
_NO_W = read_only(np.zeros((1, 1)))
_NO_CI = read_only(np.zeros((1, 1), dtype=np.uint8))
_NO_MU = read_only(np.zeros(1))
_NO_PASS = read_only(np.zeros(1, dtype=np.bool_))
_NO_FLG = read_only(np.zeros(4, dtype=np.int64))
_NO_GEO = read_only(np.zeros(2))


class Source(NamedTuple):
    """A search's cost source: the kernel's record ``cost``, the move set (``moves``, the
    bend primitives' ``runs`` ((n_s, n_d) on 8 headings, one a heading on 16 or 32),
    :mod:`ompl_field.turning`, or a labelled move set
    ``labels``, :mod:`ompl_field.labelled_moves`) and ``parents`` (keep parents even where
    routes are read back from the costs)."""

    cost: CostSource
    moves: int = PAPER_MOVES
    parents: bool = False
    runs: tuple[int, ...] = ()
    labels: Any = None

    @property
    def kind(self) -> int:
        return self.cost.kind

    @property
    def rows(self) -> int:
        return self.cost.rows

    @property
    def cols(self) -> int:
        return self.cost.cols

    @property
    def z(self) -> np.ndarray:
        return self.cost.arrays.z

    @property
    def cell_size(self) -> float:
        return float(self.cost.arrays.prm[P_CELL])

    @property
    def lean(self) -> bool:
        """Whether a search over cells keeps no parents and reads its route back from the
        costs: the field and weight grids, unless ``parents``."""
        return self.kind in (SRC_FIELD, SRC_WEIGHTS) and not self.parents

    @property
    def move_set(self) -> MoveSet:
        """The kernel's record of the source's moves."""
        if self.labels is not None:  # single steps, labelled: the octile distance bounds their routes
            dr, dc, ux, uy, step, shift, pieces, cross, n_cross = self.labels.kernel_moves
            return MoveSet(dr, dc, ux, uy, step, shift, pieces, cross, n_cross, True)
        return move_record(self.moves) if not self.runs else _primitive_record(tuple(self.runs))


def _prm(cell_size: float) -> np.ndarray:
    prm = np.zeros(7)
    prm[P_CELL] = cell_size
    return read_only(prm)


def cube_source(cost_cm: np.ndarray, z: Optional[np.ndarray], cell_size: float) -> Source:
    """A stored cell-major (rows, cols, n) cube of move costs (``z``: the elevation of the
    heuristic's climb term, or None)."""
    rows, cols, n = cost_cm.shape
    zz = NO_ELEVATION if z is None else read_only(z)
    return Source(CostSource(SRC_CUBE, read_only(cost_cm), _NO_W,
                             FieldArrays(zz, _NO_CI, _NO_MU, _NO_PASS, _prm(cell_size), _NO_FLG, _NO_GEO), rows, cols), n)


def field_source(physics: Physics, kind: str, constraints: bool, moves: int = PAPER_MOVES) -> Source:
    """The field's own planning arrays (elevation with nodata filled, class index, friction
    and passability lookup tables; no copies) and the vehicle's parameters: the kernel
    computes each move's physics itself."""
    f = physics.field
    prm, flg = physics.kernel_params(kind, constraints)
    rows, cols = f.z_filled.shape
    left, _, _, top = f.bounds
    arrays = FieldArrays(read_only(f.z_filled), read_only(f.class_index), read_only(f.mu_lut), read_only(f.pass_lut),
                         read_only(prm), read_only(flg), read_only(np.array([left, top], dtype=np.float64)))
    return Source(CostSource(SRC_FIELD, _NO_CUBE, _NO_W, arrays, rows, cols), moves)


def weights_source(w: np.ndarray, cell_size: float) -> Source:
    """An isotropic weight grid (float32 or float64, C-contiguous)."""
    rows, cols = w.shape
    return Source(CostSource(SRC_WEIGHTS, _NO_CUBE, read_only(w),
                             FieldArrays(NO_ELEVATION, _NO_CI, _NO_MU, _NO_PASS, _prm(cell_size), _NO_FLG, _NO_GEO),
                             rows, cols))


@functools.lru_cache(maxsize=None)
def move_record(n: int) -> MoveSet:
    """The kernel's record of the n-move set with its
    :func:`ompl_field.lattice.move_table` (pieces per move, crossed cells)."""
    tab = move_table(n)
    spec = MOVE_SETS[n]
    def ro(a: np.ndarray) -> np.ndarray:
        return read_only(np.ascontiguousarray(a))

    return MoveSet(ro(tab.dr), ro(tab.dc), ro(tab.ux), ro(tab.uy), ro(tab.step), spec.shift, ro(tab.pieces),
                   ro(tab.cross), ro(tab.n_cross), spec.octile)


@functools.lru_cache(maxsize=None)
def _primitive_record(runs: tuple[int, ...]) -> MoveSet:
    """The kernel's record of the bend primitives of :func:`ompl_field.turning.primitive_set`."""
    p = primitive_set(*runs)
    def ro(a: np.ndarray) -> np.ndarray:
        return read_only(np.ascontiguousarray(a))

    return MoveSet(ro(p.dr), ro(p.dc), ro(p.ux), ro(p.uy), ro(p.step), primitive_moves(runs).bit_length() - 1,
                   ro(p.pieces), ro(p.cross), ro(p.n_cross), False)


def primitive_cube(cube: np.ndarray, runs: tuple[int, ...]) -> np.ndarray:
    """The cell-major (rows, cols, 2N) costs of the bend primitives of ``runs`` from an
    N-move one: move ``2 h`` the single move's, ``2 h + 1`` the sum of the run's single
    moves (``inf`` where it leaves the raster or a move is not allowed)."""
    rows, cols, nh = cube.shape
    if nh != primitive_headings(tuple(runs)):
        raise ValueError(f"a cube of {nh} moves for primitives of {primitive_headings(tuple(runs))} headings")
    per = primitive_set(*runs)
    mdr, mdc = move_set(nh)[:2]
    out = np.full((rows, cols, 2 * nh), np.inf)
    for h in range(nh):
        out[:, :, 2 * h] = cube[:, :, h]
        n = int(per.dr[2 * h + 1]) // int(mdr[h]) if mdr[h] != 0 else int(per.dc[2 * h + 1]) // int(mdc[h])
        acc = np.zeros((rows, cols))
        for i in range(n):
            shifted = np.full((rows, cols), np.inf)
            dr, dc = i * int(mdr[h]), i * int(mdc[h])
            r0, r1 = max(0, -dr), min(rows, rows - dr)
            c0, c1 = max(0, -dc), min(cols, cols - dc)
            if r0 < r1 and c0 < c1:
                shifted[r0:r1, c0:c1] = cube[r0 + dr:r1 + dr, c0 + dc:c1 + dc, h]
            acc += shifted
        out[:, :, 2 * h + 1] = acc
    return out


class TurningMoves(NamedTuple):
    """The lattice a field search runs on under the turning model (:func:`turning_moves`):
    the bend primitives' ``runs`` (:func:`ompl_field.turning.primitive_runs`), or the run-counter lattice ``labels``, or
    the turn table ``allowed`` of the ``moves``-move set; all empty: a search over cells."""

    allowed: Optional[np.ndarray] = None
    runs: tuple[int, ...] = ()
    labels: Optional[LabelledMoves] = None


def turning_moves(physics: Physics, moves: int, turning: bool, table: Optional[np.ndarray],
                  path_width: float) -> TurningMoves:
    """Which lattice a field search of ``physics.vehicle`` runs on (the one decision, for
    the searches to goals and the sweeps over every cell alike): without ``turning`` the
    cells alone; with a turn ``table`` given, that table; else on fine cells the bend
    primitives (:func:`ompl_field.turning.uses_primitives`), on the paper's 8 moves the
    run counters where they bind (:func:`ompl_field.run_counters.turning_counters`), else
    the vehicle's turn table for the move set (:meth:`Vehicle.allowed_turns`; on 16 and
    32 moves without the bends whose fillet needs more than half a move,
    :func:`ompl_field.fillet.drivable_ring_table`, as they have no run counters). The bend
    primitives are those of the move set's headings (8, 16 or 32:
    :func:`ompl_field.turning.primitive_runs`), on the same cells for every set."""
    if not turning:
        return TurningMoves()
    f = physics.field
    r_min = physics.vehicle.min_turning_radius_m
    if table is None and uses_primitives(r_min, f.cell_size, moves):
        return TurningMoves(runs=primitive_runs(r_min, f.cell_size, moves))
    if table is None and moves == PAPER_MOVES:  # the ring rule with run counters where they bind
        labelled = turning_counters(physics.vehicle.allowed_turns(f.cell_size, path_width), r_min, f.cell_size)
        if labelled is not None:
            return TurningMoves(labels=labelled)
    allowed = table if table is not None else physics.vehicle.allowed_turns(f.cell_size, path_width, moves=moves)
    if table is None and moves != PAPER_MOVES:  # the larger sets have no run counters: no bend that would need one
        ux, uy, step = move_set(moves)[2:5]
        allowed = drivable_ring_table(allowed, ux, uy, step * f.cell_size, r_min)
    return TurningMoves(allowed=np.asarray(allowed, dtype=np.bool_))
