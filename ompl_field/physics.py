"""One physics for a straight segment p -> q, used by the lattice, validators and objectives.

For a segment of horizontal length ``d`` (m) and elevation change ``dz = z(q) - z(p)``
(the field's elevations are float32; ``dz`` is their difference taken in float64, exact,
as the compiled search takes it from ``z_filled``):

- driving-direction slope ``alpha = atan(dz / d)`` (ascent when dz > 0);
- cross slope ``theta``: the terrain slope perpendicular to the driving direction, from
  Horn's gradient, the larger of the values at the segment's two end cells;
- friction ``mu``: the mean of the two end cells' landcover coefficients;
- ``V_theta`` = 1 for theta < 15 deg, 2 for theta < 30 deg, 3 above (eq. 9);
- energy ``E = V_theta * m * g * max(0, mu * d + dz)`` joules (eq. 6-8 times the 3-D
  length; nothing is recovered downhill);
- passable iff both end cells are passable, ``alpha <= max_ascent`` when climbing,
  ``-alpha <= max_descent`` when descending and ``theta < max_cross_slope``.

The objectives (what a piece costs, its heuristic) are the records of
:mod:`ompl_field.objective_kinds`. Longer segments (sampling planners) are cut into pieces
no longer than one diagonal lattice step ``s * sqrt(2)``; a lattice move is exactly one
piece, so its energy is the same number whichever component asks. Points between cell
centres take bilinear elevation (exact at centres) and the friction, gradient and
passability of their cell.

Headings, move offsets ``DR``, ``DC``, unit vectors ``UX``, ``UY`` and move lengths
``STEP`` are those of :mod:`ompl_field.lattice` (importable from here too).
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Callable, NamedTuple, Optional, Union

import numpy as np

from ._physics_kernel import MC_ENERGY, MC_PLANAR, MC_SURFACE, horn_cells, lattice_block, pieces_array, stances_array
from ._segment_kernel import rise, segment_figures
from .lattice import DC, DR, PIECE_CELLS, STEP, UX, UY, move_set, move_table, subdivide
from .objective_kinds import ENERGY_KINDS, OBJECTIVES, objective_kind
from .terrain import FieldModel
from .vehicles import Vehicle

__all__ = ["DR", "DC", "UX", "UY", "STEP", "OBJECTIVES", "ENERGY_KINDS", "LATTICE_CACHE_BYTES",
           "LATTICE_BLOCK_CELLS", "clear_lattice_cache", "lattice_cache_info", "LatticeCacheInfo", "v_theta",
           "Physics", "Pieces", "PieceFigures", "LatticeArrays", "physics_move_costs", "move_cost_grid"]

ArrayLike = Union[np.ndarray, float]


#: Lattices are shared between Physics objects of the same field content and vehicle
#: (setups, tour legs, worker processes), least recently used first out, up to this many
#: bytes of move costs in all.
LATTICE_CACHE_BYTES = 1 << 30
_LATTICE_CACHE: "OrderedDict[tuple, LatticeArrays]" = OrderedDict()
_CACHE_LOCK = threading.Lock()
#: Cells per block of a lattice build (one heading, whole rows): bounds the temporaries
#: and the time between two termination checks.
LATTICE_BLOCK_CELLS = 1 << 16


class LatticeCacheInfo(NamedTuple):
    """What the shared lattice cache holds: how many lattices, how many bytes of move costs."""

    lattices: int
    nbytes: int


def clear_lattice_cache() -> None:
    """Forget the shared lattices (Physics objects keep the ones they hold)."""
    with _CACHE_LOCK:
        _LATTICE_CACHE.clear()


def lattice_cache_info() -> LatticeCacheInfo:
    """The shared lattice cache's size (see :data:`LATTICE_CACHE_BYTES`)."""
    with _CACHE_LOCK:
        return LatticeCacheInfo(len(_LATTICE_CACHE), sum(v.cost.nbytes for v in _LATTICE_CACHE.values()))


def field_fingerprint(field: FieldModel) -> str:
    """The content digest a lattice depends on: :attr:`FieldModel.fingerprint`."""
    return field.fingerprint


def v_theta(theta_deg: ArrayLike) -> np.ndarray:
    """Cross-slope factor of eq. 9: 1 below 15 deg, 2 below 30 deg, 3 from 30 deg on."""
    t = np.asarray(theta_deg)
    return np.where(t < 15.0, 1.0, np.where(t < 30.0, 2.0, 3.0))


@dataclass
class Pieces:
    """Per-piece figures of a polyline (arrays of equal length)."""

    d: np.ndarray          # horizontal length, m
    dz: np.ndarray         # elevation change, m
    alpha_deg: np.ndarray  # driving-direction slope
    theta_deg: np.ndarray  # cross slope
    mu: np.ndarray         # mean friction of the end cells (NaN if impassable)
    energy: np.ndarray     # J
    passable: np.ndarray   # bool: cells passable (landcover, nodata, inside)
    slope_ok: np.ndarray   # bool: ascent, descent and cross slope within limits
    class_mid: np.ndarray  # landcover code at the piece's midpoint

    @property
    def valid(self) -> np.ndarray:
        return self.passable & self.slope_ok


class PieceFigures(NamedTuple):
    """What the core formula gives for pieces (arrays of equal shape)."""

    cost: np.ndarray       # under the objective: J or m
    energy: np.ndarray     # J, the objective's energy model (the full one for distances)
    passable: np.ndarray   # bool: both end cells passable
    slope_ok: np.ndarray   # bool: ascent, descent and cross slope within limits
    ok: np.ndarray         # passable and (with constraints) slope_ok
    alpha_deg: np.ndarray  # driving-direction slope
    theta_deg: np.ndarray  # cross slope
    mu: np.ndarray         # mean friction of the end cells


@dataclass
class LatticeArrays:
    """Edge costs of the 8-connected lattice: ``cost[k, r, c]`` for the move from (r, c)
    in heading k (``inf`` = not allowed), and the parameters of the admissible
    heuristic ``h = max(0, h_a * D + h_b * (z_goal - z))``."""

    cost: np.ndarray
    h_a: float
    h_b: float
    kind: str
    constraints: bool


class Physics:
    """Segment physics of one vehicle on one field (read-only after construction)."""

    def __init__(self, field: FieldModel, vehicle: Vehicle, uniform_mu: Optional[float] = None) -> None:
        self.field = field
        self.vehicle = vehicle
        self.weight = vehicle.weight_n
        if uniform_mu is None:
            vals = sorted(v for v in field.friction_table.values() if v is not None)
            uniform_mu = float(np.median(vals))
        self.uniform_mu = float(uniform_mu)
        self.tan_asc = math.tan(math.radians(vehicle.max_ascent_deg))
        self.tan_desc = math.tan(math.radians(vehicle.max_descent_deg))
        self.max_cross = vehicle.max_cross_slope_deg
        # the cross-slope limit's tangent (the compiled physics decides on tangents away from it)
        self.tan_cross = math.tan(math.radians(self.max_cross)) if self.max_cross < 90.0 else math.inf
        self._lattice: dict = {}
        self._move_lattices: dict = {}  # move_lattice's, by (moves, kind, constraints)
        self._segment_args: dict = {}  # the compiled one-motion and one-point calls' arguments, read once

    # -------------------------------------------------------------- core formula
    def _objective_codes(self, kind: str) -> tuple[bool, bool, int]:
        """``(uniform, terrain, move_cost)`` of objective ``kind`` for the compiled physics."""
        spec = objective_kind(kind)
        mc = {"energy": MC_ENERGY, "planar": MC_PLANAR}.get(spec.move_cost, MC_SURFACE)
        return spec.friction == "uniform", bool(spec.terrain), mc

    def kernel_params(self, kind: str = "energy", constraints: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """``(prm, flg)``: the float parameters and integer flags the compiled search reads to
        compute a move's cost on the fly under objective ``kind`` (the order of
        :data:`ompl_field._astar_kernel.P_CELL` ... and ``F_UNIFORM`` ...), the same values
        :meth:`_core` and :meth:`lattice` hand the compiled physics."""
        uniform, terrain, mc = self._objective_codes(kind)
        prm = np.array([self.field.cell_size, self.weight, self.uniform_mu, self.tan_asc, self.tan_desc,
                        self.tan_cross, float(self.max_cross)], dtype=np.float64)
        flg = np.array([int(uniform), int(terrain), mc, int(bool(constraints))], dtype=np.int64)
        return prm, flg

    def _core(self, d: np.ndarray, dz: np.ndarray, mu_p: np.ndarray, mu_q: np.ndarray, tcross_p: np.ndarray,
              tcross_q: np.ndarray, pass_p: np.ndarray, pass_q: np.ndarray, kind: str = "energy",
              constraints: bool = True) -> PieceFigures:
        """Cost, energy and validity of pieces from end-cell values (arrays of one shape,
        or broadcastable): the compiled :func:`ompl_field._physics_kernel.piece` per piece,
        the same code the lattice build runs."""
        uniform, terrain, mc = self._objective_codes(kind)
        arrs = np.broadcast_arrays(d, dz, mu_p, mu_q, tcross_p, tcross_q, pass_p, pass_q)
        shape = arrs[0].shape
        fl = [np.ascontiguousarray(a, dtype=np.float64).reshape(-1) for a in arrs[:6]]
        pb = [np.ascontiguousarray(a, dtype=np.bool_).reshape(-1) for a in arrs[6:]]
        n = fl[0].shape[0]
        out_f = [np.empty(n) for _ in range(2)]
        out_b = [np.empty(n, dtype=np.bool_) for _ in range(3)]
        out_a = [np.empty(n) for _ in range(3)]
        d_, dz_, mp, mq, tp, tq = fl
        pp, pq = pb
        pieces_array(d_, dz_, mp, mq, tp, tq, pp, pq, self.weight, self.uniform_mu, self.tan_asc, self.tan_desc,
                         self.tan_cross, float(self.max_cross), uniform, terrain, mc, bool(constraints),
                         out_f[0], out_f[1], out_b[0], out_b[1], out_b[2], out_a[0], out_a[1], out_a[2])
        cost, energy, passable, slope_ok, ok, alpha, theta, mu = (a.reshape(shape) for a in out_f + out_b + out_a)
        return PieceFigures(cost, energy, passable, slope_ok, ok, alpha, theta, mu)

    # -------------------------------------------------------------- polylines
    def subdivide(self, xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cut a polyline into pieces no longer than one diagonal lattice step
        (:func:`ompl_field.lattice.subdivide` at this field's cell size)."""
        return subdivide(xs, ys, self.field.cell_size)

    def pieces(self, xs: np.ndarray, ys: np.ndarray, kind: str = "energy") -> Pieces:
        """Figures of the consecutive pieces of a polyline given by its vertices (no subdivision)."""
        fig, d, dz = self._polyline(xs, ys, kind)
        f = self.field
        xs = np.asarray(xs, dtype=np.float64)
        ys = np.asarray(ys, dtype=np.float64)
        mr, mc, _ = f.cells_of(0.5 * (xs[:-1] + xs[1:]), 0.5 * (ys[:-1] + ys[1:]))
        mu_mean = np.where(fig.passable, fig.mu, np.nan)
        codes = np.asarray(f.landcover_at(mr, mc))
        # a diagonal piece's midpoint is a cell corner, whose cell may be neither end's (and
        # nodata): such a piece takes the class of the cell it starts in, else ends in
        for ends in ((xs[:-1], ys[:-1]), (xs[1:], ys[1:])):
            no_class = ~np.isin(codes, list(f.friction_table)) | (codes == f.landcover_nodata)
            if not no_class.any():
                break
            er, ec, _ = f.cells_of(*ends)
            codes = np.where(no_class, np.asarray(f.landcover_at(er, ec)), codes)
        return Pieces(d, dz, fig.alpha_deg, fig.theta_deg, mu_mean, fig.energy, fig.passable, fig.slope_ok, codes)

    def pieces_valid(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """``pieces(xs, ys).valid`` (passable and slopes within limits, per piece) without
        the figures validity does not need (the midpoints' landcover classes)."""
        return self._polyline(xs, ys, "energy")[0].ok

    def _polyline(self, xs: np.ndarray, ys: np.ndarray, kind: str) -> tuple[PieceFigures, np.ndarray, np.ndarray]:
        """The core figures of a polyline's consecutive pieces, their lengths ``d`` and rises ``dz``."""
        f = self.field
        xs = np.asarray(xs, dtype=np.float64)
        ys = np.asarray(ys, dtype=np.float64)
        row, col, inside = f.cells_of(xs, ys)
        z = f.elevation_at(xs, ys)
        dx, dy = np.diff(xs), np.diff(ys)
        d = np.hypot(dx, dy)
        with np.errstate(invalid="ignore", divide="ignore"):
            ux = np.where(d > 0, dx / np.where(d > 0, d, 1.0), 1.0)
            uy = np.where(d > 0, dy / np.where(d > 0, d, 1.0), 0.0)
        k = f.class_index[row, col]  # per-cell lookups: friction and passability by class
        p_ok = inside & f.pass_lut[k]
        mu = np.where(p_ok, f.mu_lut[k], np.nan)
        mu_filled = np.where(np.isfinite(mu), mu, self.uniform_mu)
        gx, gy = f.gradient_at(row, col)  # at the vertices' cells only
        tp = np.abs(-gx[:-1] * uy + gy[:-1] * ux)
        tq = np.abs(-gx[1:] * uy + gy[1:] * ux)
        # the rise in float64 (elevation_at is exact at cell centres: the float32 values in
        # float64), as the compiled search takes it from the field's float32 ``z_filled``
        dz = np.diff(z)
        return self._core(d, dz, mu_filled[:-1], mu_filled[1:], tp, tq, p_ok[:-1], p_ok[1:], kind=kind), d, dz

    def cost(self, xs: np.ndarray, ys: np.ndarray, kind: str = "energy", subdivide: bool = True) -> float:
        """Total cost of a polyline under an objective (J for energy, m for distances)."""
        if subdivide:
            xs, ys = self.subdivide(xs, ys)
        return float(self._polyline(xs, ys, kind)[0].cost.sum())

    def segment(self, x0: float, y0: float, x1: float, y1: float, kind: str = "energy",
                constraints: bool = True) -> Optional[tuple[float, int]]:
        """``(cost, faults)`` of the straight motion (x0, y0) -> (x1, y1) cut as
        :meth:`subdivide` cuts it, in one compiled call
        (:func:`ompl_field._segment_kernel.segment_figures`): its :meth:`cost` under
        ``kind`` (the same pieces summed in order), and how many of its pieces are not
        valid (:meth:`pieces_valid`; with ``constraints``) plus the points after the first
        where the vehicle may not stand facing the motion (:meth:`states_ok`): 0 for a
        valid motion. What a sampling planner asks of every straight motion on the SE2
        space. None for a subclass with its own polyline or stance physics (the caller
        then uses those)."""
        args = self._segment_args.get((kind, constraints))
        if args is None:
            if not _compiled_segments(type(self)):
                return None
            f = self.field
            left, bottom, right, top = (float(v) for v in f.bounds)
            cell = float(f.cell_size)
            uniform, terrain, mc = self._objective_codes(kind)
            args = self._segment_args[(kind, constraints)] = (
                (f.z_filled, f.class_index, f.mu_lut, f.pass_lut, left, bottom, right, top, cell),
                (cell * PIECE_CELLS, self.weight, self.uniform_mu, self.tan_asc, self.tan_desc, self.tan_cross,
                 float(self.max_cross), uniform, terrain, mc, bool(constraints)))
        compiled: Any = segment_figures  # (numba's dispatcher: mypy cannot see its signature)
        return compiled(*args[0], float(x0), float(y0), float(x1), float(y1), *args[1])

    def rise(self, x0: float, y0: float, x1: float, y1: float) -> float:
        """``field.elevation_at(x1, y1) - field.elevation_at(x0, y0)`` as a float, in one
        compiled call (a sampler's cost-to-go bound asks it of every pair of states)."""
        z, left, top, cell = self._point_args()
        compiled: Any = rise
        return float(compiled(z, float(x0), float(y0), float(x1), float(y1), left, top, cell))

    def _point_args(self) -> tuple[np.ndarray, float, float, float]:
        args = self._segment_args.get("point")
        if args is None:
            f = self.field
            left, _, _, top = f.bounds
            args = self._segment_args["point"] = (f.z_filled, float(left), float(top), float(f.cell_size))
        return args

    def segment_valid(self, xs: np.ndarray, ys: np.ndarray, subdivide: bool = True) -> bool:
        if subdivide:
            xs, ys = self.subdivide(xs, ys)
        return bool(self.pieces(xs, ys).valid.all())

    # -------------------------------------------------------------- states
    def state_ok(self, x: float, y: float, yaw: float) -> bool:
        """A vehicle may stand at (x, y) facing ``yaw``: passable cell, slope along yaw and
        cross slope (from the cell's gradient) within the vehicle's limits.

        :meth:`states_ok` of one point, without its array work (OMPL asks this of every
        sampled state): the same cell, passability and compiled stance test."""
        if type(self)._state_ok_cells is not Physics._state_ok_cells:  # a subclass's own stance test
            return bool(self.states_ok(np.array([x]), np.array([y]), np.array([yaw]))[0])
        f = self.field
        left, bottom, right, top = f.bounds
        x, y = float(x), float(y)
        if not (left <= x < right and bottom < y <= top):  # (NaN too) as cells_of's ``inside``
            return False
        rows, cols = f.shape
        row = min(max(math.floor((top - y) / f.cell_size), 0), rows - 1)
        col = min(max(math.floor((x - left) / f.cell_size), 0), cols - 1)
        if not f.passable_at(row, col):
            return False
        gx, gy = np.empty(1), np.empty(1)
        horn_cells(f.z_filled, np.array([row], dtype=np.int64), np.array([col], dtype=np.int64), f.cell_size, gx, gy)
        yaws = np.array([yaw], dtype=np.float64)
        out = np.empty(1, dtype=np.bool_)
        stances_array(gx, gy, np.cos(yaws), np.sin(yaws), self.tan_asc, self.tan_desc, self.tan_cross,
                      float(self.max_cross), out)
        return bool(out[0])

    def states_ok(self, xs: ArrayLike, ys: ArrayLike, yaws: ArrayLike) -> np.ndarray:
        """Vectorised :meth:`state_ok` over arrays of points and yaws (the one definition:
        state validity and the motion validator's stances both use it)."""
        f = self.field
        yaws = np.asarray(yaws, dtype=np.float64)
        row, col, inside = f.cells_of(np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64))
        ok = inside & f.passable_at(row, col)
        return ok & self._state_ok_cells(row, col, np.cos(yaws), np.sin(yaws))

    def start_headings(self, cell: tuple[int, int], moves: int = 8) -> np.ndarray:
        """(moves,) bool: the lattice headings the vehicle may stand in on ``cell`` (row,
        col), that is the first moves it may take from there (the start has no arrival
        heading, docs/architecture.md, "The turning model"): the cell is passable and the slope along heading k and
        across it are within the vehicle's limits. Headings as in :mod:`ompl_field.lattice`
        (``moves`` 16 or 32: the moves of :func:`ompl_field.lattice.move_set`)."""
        r, c = int(cell[0]), int(cell[1])
        ux, uy = (UX, UY) if moves == 8 else move_set(moves)[2:4]
        rows, cols = np.full(moves, r), np.full(moves, c)
        return self.field.passable_at(rows, cols) & self._state_ok_cells(rows, cols, ux, uy)

    def start_headings_grid(self, moves: int = 8) -> np.ndarray:
        """(rows, cols, moves) bool: :meth:`start_headings` of every cell (the same test)."""
        rows, cols = self.field.shape
        ux, uy = (UX, UY) if moves == 8 else move_set(moves)[2:4]
        r, c = np.divmod(np.arange(rows * cols), cols)
        ok = self.field.passable_at(r, c)
        out = np.empty((rows * cols, moves), dtype=bool)
        for k in range(moves):
            out[:, k] = ok & self._state_ok_cells(r, c, np.full(rows * cols, ux[k]), np.full(rows * cols, uy[k]))
        return out.reshape(rows, cols, moves)

    def move_lattice(self, moves: int, kind: str = "energy", constraints: bool = True) -> np.ndarray:
        """Cell-major ``(rows, cols, moves)`` costs of every move of the ``moves``-move set
        (:func:`ompl_field.lattice.move_set`) from every cell (``inf``: not allowed), by the
        compiled segment physics of :mod:`ompl_field._segment_kernel` (a long move costs
        what :meth:`cost` gives its motion); built once per object and objective (8 bytes
        per move per cell), read-only."""
        key = (moves, kind, constraints)
        held = self._move_lattices
        if key not in held:

            cm = np.ascontiguousarray(move_cost_grid(self, moves, kind, constraints).transpose(1, 2, 0))
            cm.flags.writeable = False
            held[key] = cm
        return held[key]

    def _state_ok_cells(self, row: Any, col: Any, ux: ArrayLike, uy: ArrayLike) -> np.ndarray:
        """Slopes along (ux, uy) and across within limits at cells (row, col) (no
        passability): the compiled :func:`ompl_field._physics_kernel.stance_ok` per cell,
        the same code the lattice build runs. The gradient is computed at those cells only."""
        gx, gy = self.field.gradient_at(row, col)
        arrs = np.broadcast_arrays(gx, gy, ux, uy)
        shape = arrs[0].shape
        fl = [np.ascontiguousarray(a, dtype=np.float64).reshape(-1) for a in arrs]
        out = np.empty(fl[0].shape[0], dtype=np.bool_)
        stances_array(fl[0], fl[1], fl[2], fl[3], self.tan_asc, self.tan_desc, self.tan_cross,
                          float(self.max_cross), out)
        return out.reshape(shape)

    # -------------------------------------------------------------- lattice
    def heuristic_params(self, kind: str) -> tuple[float, float]:
        """``(h_a, h_b)`` of the admissible heuristic ``max(0, h_a * D + h_b * (z_goal - z))``
        under objective ``kind`` (:class:`ompl_field.objective_kinds.ObjectiveKind`)."""
        spec = objective_kind(kind)
        if spec.heuristic_mu is None:
            h_a = 1.0
        else:
            h_a = self.weight * (self.field.mu_min if spec.heuristic_mu == "min" else self.uniform_mu)
        return h_a, (self.weight if spec.heuristic_climb else 0.0)

    @property
    def held_lattices(self) -> tuple[tuple[str, bool], ...]:
        """``(kind, constraints)`` of the lattices this object holds (built or taken from
        the shared cache by :meth:`lattice`)."""
        return tuple(self._lattice)

    def lattice(self, kind: str = "energy", constraints: bool = True,
                should_stop: Optional[Callable[[], bool]] = None, cache: bool = True) -> Optional[LatticeArrays]:
        """Per-(heading, cell) move costs; cached. With ``constraints`` off only impassable
        cells are avoided (the paper's traditional A*).

        ``should_stop`` is called before each block of a build (whole rows of one heading,
        :data:`LATTICE_BLOCK_CELLS` cells or one row); when it returns True the build stops
        and None is returned, with nothing cached or kept. A lattice already held (by this
        object, :attr:`held_lattices`, or the shared cache) is returned without calling it.
        ``cache=False`` neither reads nor fills the caches: a fresh build, as a timed
        benchmark run needs.
        """
        key = (kind, constraints)
        shared: tuple = ()
        if cache:
            if key in self._lattice:
                return self._lattice[key]
            shared = (field_fingerprint(self.field), self.vehicle, self.uniform_mu, kind, constraints)
            with _CACHE_LOCK:
                hit = _LATTICE_CACHE.get(shared)
                if hit is not None:
                    _LATTICE_CACHE.move_to_end(shared)
            if hit is not None:
                self._lattice[key] = hit
                return hit
        out = self._build_lattice(kind, constraints, should_stop)
        if out is None or not cache:
            return out
        self._lattice[key] = out
        with _CACHE_LOCK:
            _LATTICE_CACHE[shared] = out
            total = sum(v.cost.nbytes for v in _LATTICE_CACHE.values())
            while len(_LATTICE_CACHE) > 1 and total > LATTICE_CACHE_BYTES:
                _, old = _LATTICE_CACHE.popitem(last=False)
                total -= old.cost.nbytes
        return out

    def _build_lattice(self, kind: str, constraints: bool,
                       should_stop: Optional[Callable[[], bool]] = None) -> Optional[LatticeArrays]:
        """A new lattice (no caches), or None when ``should_stop()`` said stop before a block."""
        f = self.field
        rows, cols = f.shape
        # stored cell-major, (rows, cols, 8): a cell's eight moves share one cache line in the
        # kernel; ``cost`` is the (8, rows, cols) view of it. Every element is written once,
        # block by block, by the compiled physics (np.empty: the memory is first touched there)
        cm = np.empty((rows, cols, 8))
        cost = cm.transpose(2, 0, 1)
        # blocks of rows bound the time between two termination checks
        block = max(1, LATTICE_BLOCK_CELLS // max(cols, 1))
        prm, flg = self.kernel_params(kind, constraints)
        args = (f.z_filled, f.class_index, f.mu_lut, f.pass_lut, prm, flg)  # the field's own arrays, no views
        for k in range(8):
            for b0 in range(0, rows, block):
                if should_stop is not None and should_stop():
                    return None
                lattice_block(cm, k, b0, min(rows, b0 + block), *args)
        h_a, h_b = self.heuristic_params(kind)
        cost.flags.writeable = False  # shared: nobody may edit it
        return LatticeArrays(cost, h_a, h_b, kind, constraints)


_COMPILED_SEGMENTS: dict[type, bool] = {}


def _compiled_segments(cls: type) -> bool:
    """Whether :meth:`Physics.segment` may run the compiled segment for objects of ``cls``:
    the class keeps Physics' own polyline and stance physics (a subclass that changes them
    is asked through them)."""
    known = _COMPILED_SEGMENTS.get(cls)
    if known is None:
        names = ("subdivide", "_polyline", "_core", "pieces", "pieces_valid", "cost", "states_ok",
                 "_state_ok_cells", "_objective_codes")
        known = _COMPILED_SEGMENTS[cls] = all(getattr(cls, n) is getattr(Physics, n) for n in names)
    return known


def physics_move_costs(physics: "Physics", rows: Any, cols: Any, moves: Any, n: int = 16, kind: str = "energy",
                       constraints: bool = True) -> np.ndarray:
    """:func:`ompl_field._segment_kernel.move_cost` for a :class:`Physics` (its field, vehicle and
    objective ``kind``) of the moves with indices ``moves`` of ``move_set(n)`` from the
    cells ``(rows, cols)`` (broadcast arrays); ``inf`` where not allowed."""
    from ._segment_kernel import field_layout, move_costs

    tab = move_table(n)
    r, c, m = (np.ascontiguousarray(a, dtype=np.int64) for a in np.broadcast_arrays(rows, cols, moves))
    shape = r.shape
    r, c, m = r.reshape(-1), c.reshape(-1), m.reshape(-1)
    if len(m) and (m.min() < 0 or m.max() >= n):
        raise ValueError(f"move indices must be in 0..{n - 1}")
    out = np.empty(r.shape[0])
    f = physics.field
    uniform, terrain, mc = physics._objective_codes(kind)
    ci, mu_lut, pass_lut = field_layout(f, physics.uniform_mu)
    left, _, _, top = f.bounds
    move_costs(f.z_filled, ci, mu_lut, pass_lut, r, c, m, tab.dr, tab.dc, tab.ux, tab.uy, tab.step, tab.pieces, tab.cross,
               tab.n_cross, float(f.cell_size), float(left), float(top), physics.weight, physics.uniform_mu,
               physics.tan_asc, physics.tan_desc, physics.tan_cross, float(physics.max_cross), uniform, terrain, mc,
               bool(constraints), out)
    return out.reshape(shape)


def move_cost_grid(physics: "Physics", n: int = 16, kind: str = "energy", constraints: bool = True) -> np.ndarray:
    """``(n, rows, cols)`` costs of every move of ``move_set(n)`` from every cell (for n = 8
    the lattice of :meth:`ompl_field.physics.Physics.lattice`, bit for bit)."""
    rows, cols = physics.field.shape
    m, r, c = np.meshgrid(np.arange(n), np.arange(rows), np.arange(cols), indexing="ij")
    return physics_move_costs(physics, r, c, m, n, kind, constraints)
