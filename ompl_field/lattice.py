"""Lattice conventions, defined once: headings, moves, yaw, motion sampling, turning rule.

Every other module takes these from here (the compiled kernel imports the arrays as
globals), so this module imports numpy and nothing else of the package but
:mod:`ompl_field.fillet` (numpy alone).

- Headings ``k = 0..7`` are E, NE, N, NW, W, SW, S, SE: counter-clockwise, 45 degrees
  apart, heading ``k`` is the yaw ``k * pi / 4`` (0 = east, the driving direction).
- A move in heading ``k`` changes ``(row, col)`` by ``(DR[k], DC[k])`` (row 0 is north,
  so north is ``-1`` rows) and ``(x, y)`` by ``STEP[k] * cell_size * (UX[k], UY[k])``
  (x east, y north). ``STEP[k]`` is the move's length in cells: 1, or sqrt(2) diagonally.
- Yaws are radians in SO2's range ``[-pi, pi)`` (:func:`wrap_yaw`).
- Motions are sampled for the physics in pieces no longer than one diagonal lattice step
  (:data:`PIECE_CELLS` cells; a lattice move is exactly one piece), and Dubins curves at
  :data:`DUBINS_SAMPLE_CELLS` of a cell.
- The turning rule (docs/architecture.md, "The turning model"): a turn by ``phi`` between two consecutive moves
  follows a circle tangent to both, of radius ``r = t * cot(phi / 2)``, ``t`` the diagonal
  move's length ``s * sqrt(2)`` when either move is diagonal, else the cell size ``s``. The
  path's rings are ``r - w/2`` and ``r + w/2`` (135 degree turns: ``r - w/4`` and
  ``r + 3w/4``) for a path of width ``w``; a turn is allowed iff both path rings are at
  least the vehicle's. On the lattice the rule is an 8x8 table ``[arrival, next]``.
- Larger move sets (:func:`move_set`: 8, 16 or 32 moves by angle from east, the 8 paper
  moves at indices 0, n/8, 2n/8, ...): the same rule with the tangent length ``t`` the
  longer of the two moves and the ``w/4``, ``3w/4`` rings for every turn above 90 degrees
  (:func:`move_turn_table`; on the 8 paper moves it is :func:`allowed_turn_table`, and it
  is what :class:`TurnRule` applies to a polyline). :func:`crossed_cells` and
  :func:`move_table` give the compiled segment physics a move's cells and pieces.

Examples
--------
>>> int(DR[2]), int(DC[2])        # north: one row up
(-1, 0)
>>> heading_index(lattice_yaw(4))  # west is yaw -pi in SO2's range
4
>>> allowed_turn_table(2.793, 4.881, cell_size=6.0, path_width=6.0)[0].tolist()
[True, True, True, False, False, False, True, True]
"""

from __future__ import annotations

import math
from fractions import Fraction
from functools import lru_cache
from typing import NamedTuple, Optional, Protocol

import numpy as np

from .move_sets import MOVE_SET_SIZES, MOVE_SETS, PAPER_MOVES

__all__ = ["N_HEADINGS", "HEADING_NAMES", "DR", "DC", "UX", "UY", "STEP", "PIECE_CELLS",
           "DUBINS_SAMPLE_CELLS", "wrap_yaw", "lattice_yaw", "heading_index", "heading_of_offset",
           "is_lattice_step", "subdivide", "turn_angle_deg", "turn_tangent", "path_rings",
           "turn_allowed", "allowed_turn_table", "RingVehicle", "TurnRule", "MOVE_SET_SIZES", "move_set",
           "paper_indices", "move_turn_angle_deg", "move_turn_tangent", "move_turn_table", "crossed_cells",
           "MoveTable", "move_table", "move_of_offset", "move_of_yaw"]

N_HEADINGS = 8
HEADING_NAMES = ("E", "NE", "N", "NW", "W", "SW", "S", "SE")
#: Row and column offsets of a move in heading k (row 0 is north).
DR = np.array([0, -1, -1, -1, 0, 1, 1, 1], dtype=np.int64)
DC = np.array([1, 1, 0, -1, -1, -1, 0, 1], dtype=np.int64)
_ANG = np.arange(N_HEADINGS) * (math.pi / 4.0)
#: Unit vector (x east, y north) of heading k.
UX = np.round(np.cos(_ANG), 15)
UY = np.round(np.sin(_ANG), 15)
#: Length of a move in heading k, in cells.
STEP = np.where(np.arange(N_HEADINGS) % 2 == 1, math.sqrt(2.0), 1.0)
for _a in (DR, DC, UX, UY, STEP):
    _a.flags.writeable = False  # conventions: nobody may edit them
del _a

#: Longest piece a motion is cut into for the physics, in cells: one diagonal step.
PIECE_CELLS = math.sqrt(2.0)
#: Spacing of the points sampled along a Dubins curve, in cells.
DUBINS_SAMPLE_CELLS = 0.5


def wrap_yaw(a: float) -> float:
    """``a`` (radians) as the same direction in SO2's range [-pi, pi) (pi itself, due
    west, is -pi: OMPL rejects states outside the range as "invalid bounds")."""
    a = math.remainder(float(a), 2.0 * math.pi)  # in [-pi, pi]
    return -math.pi if a >= math.pi else a


def lattice_yaw(k: int) -> float:
    """Yaw in [-pi, pi) of lattice heading k (0 = east, counter-clockwise)."""
    return wrap_yaw(k * math.pi / 4.0)


def heading_index(yaw: float, tol: float = 1e-6) -> Optional[int]:
    """The lattice heading 0..7 of ``yaw`` (radians), or None when it is not a multiple of 45 deg."""
    q = yaw / (math.pi / 4.0)
    k = round(q)
    if abs(q - k) > tol:
        return None
    return int(k) % N_HEADINGS


_OFFSET_HEADING = {(int(DR[k]), int(DC[k])): k for k in range(N_HEADINGS)}


def heading_of_offset(dr: int, dc: int) -> int:
    """The heading of a move by ``(dr, dc)`` rows and columns (one of the eight neighbours)."""
    try:
        return _OFFSET_HEADING[(int(dr), int(dc))]
    except KeyError:
        raise ValueError(f"({dr}, {dc}) is not a move to one of the eight neighbours") from None


def is_lattice_step(d: float, cell_size: float) -> bool:
    """Whether a horizontal length ``d`` (m) is one lattice move: one cell or one diagonal."""
    return abs(d - cell_size) < 1e-6 * cell_size or abs(d - cell_size * math.sqrt(2.0)) < 1e-6 * cell_size


def subdivide(xs: np.ndarray, ys: np.ndarray, cell_size: float) -> tuple[np.ndarray, np.ndarray]:
    """A polyline's vertices with points added so that no piece is longer than
    :data:`PIECE_CELLS` cells (each segment cut into equal pieces; a lattice move stays
    one piece)."""
    xs = np.asarray(xs, dtype=np.float64)
    ys = np.asarray(ys, dtype=np.float64)
    step = cell_size * PIECE_CELLS
    out_x, out_y = [xs[:1]], [ys[:1]]
    for i in range(len(xs) - 1):
        d = math.hypot(xs[i + 1] - xs[i], ys[i + 1] - ys[i])
        n = max(1, math.ceil(d / step - 1e-9))
        t = np.arange(1, n + 1) / n
        out_x.append(xs[i] + (xs[i + 1] - xs[i]) * t)
        out_y.append(ys[i] + (ys[i + 1] - ys[i]) * t)
    return np.concatenate(out_x), np.concatenate(out_y)


# ------------------------------------------------------------------ turning rule

def turn_angle_deg(arrival: int, nxt: int) -> float:
    """The turn (degrees, 0..180) from a move in heading ``arrival`` to one in ``nxt``."""
    k = (nxt - arrival) % N_HEADINGS
    return 45.0 * min(k, N_HEADINGS - k)


def turn_tangent(arrival: int, nxt: int, cell_size: float) -> float:
    """Tangent length of the lattice turn ``arrival -> nxt``: the diagonal's length when
    either move is diagonal, else the cell size (metres)."""
    return cell_size * math.sqrt(2.0) if (arrival % 2 or nxt % 2) else cell_size


def path_rings(phi_deg: float, tangent: float, path_width: float) -> tuple[float, float]:
    """Inner and outer ring radii (m) of a path turning by ``phi_deg`` (0 < phi < 180)."""
    phi = math.radians(phi_deg)
    r = tangent / math.tan(phi / 2.0)
    if phi_deg > 90.0 + 1e-9:
        return r - path_width / 4.0, r + 3.0 * path_width / 4.0
    return r - path_width / 2.0, r + path_width / 2.0


def turn_allowed(phi_deg: float, tangent: float, path_width: float, inner: float, outer: float) -> bool:
    """Whether a turn by ``phi_deg`` with tangent length ``tangent`` is allowed for a
    vehicle with ring radii ``inner`` and ``outer`` (metres; docs/architecture.md, "The turning model")."""
    phi_deg = abs(phi_deg)
    if phi_deg < 1e-6:
        return True
    if phi_deg >= 180.0 - 1e-6:
        return False
    rin, rout = path_rings(phi_deg, tangent, path_width)
    return rin >= inner - 1e-12 and rout >= outer - 1e-12


def allowed_turn_table(inner: float, outer: float, cell_size: float, path_width: float = 6.0) -> np.ndarray:
    """8x8 boolean table ``[arrival heading, next heading]`` of the lattice turns a vehicle
    with ring radii ``inner`` and ``outer`` (m) may make, for a cell size and path width (m).

    Raises ValueError for a cell size or path width that is not a positive number."""
    if not (math.isfinite(cell_size) and cell_size > 0):
        raise ValueError(f"cell_size must be positive, got {cell_size}")
    if not (math.isfinite(path_width) and path_width > 0):
        raise ValueError(f"path_width must be positive, got {path_width}")
    table = np.zeros((N_HEADINGS, N_HEADINGS), dtype=bool)
    for a in range(N_HEADINGS):
        for b in range(N_HEADINGS):
            table[a, b] = turn_allowed(turn_angle_deg(a, b), turn_tangent(a, b, cell_size), path_width,
                                       inner, outer)
    return table


class RingVehicle(Protocol):
    """What the turning rule needs of a vehicle (:class:`ompl_field.Vehicle` has it)."""

    @property
    def inner_ring_m(self) -> float: ...

    @property
    def outer_ring_m(self) -> float: ...

    @property
    def min_turning_radius_m(self) -> float: ...


class TurnRule:
    """Allowed turns of a vehicle for a cell size and path width.

    ``table[a, b]`` says whether a move in heading ``b`` may follow one in heading ``a``.
    For general polylines the same ring rule applies with the tangent length ``t`` = the
    longer of the two adjacent segments (on the lattice this is the ring rule of docs/architecture.md: the
    diagonal's length when either move is diagonal).
    """

    def __init__(self, vehicle: RingVehicle, cell_size: float, path_width: float = 6.0) -> None:
        from .fillet import counters_bind, uses_primitives

        self.vehicle = vehicle
        self.cell_size = float(cell_size)
        self.path_width = float(path_width)
        self.table = allowed_turn_table(vehicle.inner_ring_m, vehicle.outer_ring_m, cell_size, path_width)
        #: whether the bend primitives of :mod:`ompl_field.turning` apply at this cell size
        #: (else the ring rule of ``table``)
        self.primitives = uses_primitives(vehicle.min_turning_radius_m, self.cell_size)
        #: whether the ring rule's search needs the run counters of :mod:`ompl_field.run_counters`
        #: (two bends the table allows on successive cells could fillet below the radius):
        #: then a turn counts as a violation where it breaks the ring rule or its fillet
        self.counters = not self.primitives and counters_bind(self.table, vehicle.min_turning_radius_m,
                                                              self.cell_size)

    @property
    def fillets(self) -> bool:
        """Whether a route's fillets are judged on the whole route (bend primitives or run counters)."""
        return self.primitives or self.counters

    def lattice_ok(self, arrival: int, nxt: int) -> bool:
        """Whether a lattice move in heading ``nxt`` may follow one in ``arrival``: the ring
        table, or with bend primitives a bend of at most 45 degrees (the run a bend needs
        behind it is a property of the whole route, :meth:`violations`)."""
        if self.primitives:
            return turn_angle_deg(arrival, nxt) <= 45.0
        return bool(self.table[arrival, nxt])

    def tightest_turn_m(self, xs: np.ndarray, ys: np.ndarray) -> float:
        """The polyline's tightest turn in metres (:func:`ompl_field.fillet.tightest_turn_m`,
        the fillet radius; ``inf`` with at most one corner)."""
        from .fillet import tightest_turn_m

        return tightest_turn_m(xs, ys)

    def turn_angles(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Turn angle (degrees, 0..180) at each interior vertex of a polyline; zero-length
        segments are skipped."""
        xs, ys = np.asarray(xs, float), np.asarray(ys, float)
        dx, dy = np.diff(xs), np.diff(ys)
        keep = np.hypot(dx, dy) > 1e-9
        ang = np.arctan2(dy[keep], dx[keep])
        if len(ang) < 2:
            return np.zeros(0)
        d = np.abs(np.degrees(np.angle(np.exp(1j * np.diff(ang)))))
        return d

    def violations(self, xs: np.ndarray, ys: np.ndarray, tolerance: float = 0.0) -> int:
        """Number of vertices of a polyline whose turn the vehicle cannot make: with bend
        primitives, the corners whose fillet radius (:func:`ompl_field.fillet.fillet_radii`)
        is less than ``(1 - tolerance)`` times the vehicle's minimum turning radius
        (``tolerance`` > 0 for the samples of a curve: points every ``d`` metres on an arc of
        radius r fillet at ``r cos(d / 2r)``); else the vertices that break the ring rule, and
        with run counters (:attr:`counters`) those and the other corners whose fillet radius
        is less than that."""
        xs, ys = np.asarray(xs, float), np.asarray(ys, float)
        if self.fillets:
            from .fillet import fillet_radii

            r_min = float(self.vehicle.min_turning_radius_m)
            short = fillet_radii(xs, ys) < r_min * (1.0 - max(float(tolerance), 1e-9))
            if self.primitives:
                return int(np.sum(short))
            ring = self._ring_violations(xs, ys)
            turned = ring[1] > 1e-9  # the vertices that are corners, in the order of fillet_radii's
            if int(turned.sum()) == len(short):
                return int(np.sum(ring[0][turned] | short))
            return int(ring[0].sum() + short.sum())
        return int(self._ring_violations(xs, ys)[0].sum())

    def _ring_violations(self, xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per vertex (zero-length segments skipped): whether it breaks the ring rule, and its turn (degrees)."""
        dx, dy = np.diff(xs), np.diff(ys)
        lens = np.hypot(dx, dy)
        keep = lens > 1e-9
        lens = lens[keep]
        phis = self.turn_angles(xs, ys)
        v = self.vehicle
        bad = np.zeros(len(phis), dtype=bool)
        for i, phi in enumerate(phis):
            t = max(lens[i], lens[i + 1])
            bad[i] = not turn_allowed(round(phi, 6), t, self.path_width, v.inner_ring_m, v.outer_ring_m)
        return bad, phis


# ------------------------------------------------------------------ larger move sets
#
# Move sets of 8, 16 and 32 primitive moves (issue 12): the moves (dr, dc) of the 3x3, 5x5
# and 7x7 neighbourhoods whose offsets have gcd 1 (a move that is not a multiple of a
# shorter one), ordered counter-clockwise by angle from east. Index k of move_set(8) is
# lattice heading k; the 8 paper moves are indices 0, n/8, 2n/8, ... of every set.

_RADIUS = {n: s.radius for n, s in MOVE_SETS.items()}


@lru_cache(maxsize=None)
def _move_set(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    if n not in _RADIUS:
        raise ValueError(f"a move set has {', '.join(map(str, MOVE_SET_SIZES))} moves, got {n!r}")
    if n == PAPER_MOVES:
        arrs = [a.copy() for a in (DR, DC, UX, UY, STEP)]
    else:
        k = _RADIUS[n]
        offs = [(dr, dc) for dr in range(-k, k + 1) for dc in range(-k, k + 1)
                if (dr, dc) != (0, 0) and math.gcd(dr, dc) == 1]
        # angle of the move (x east = dc, y north = -dr), counter-clockwise from east in [0, 2 pi)
        offs.sort(key=lambda o: math.atan2(-o[0], o[1]) % (2.0 * math.pi))
        assert len(offs) == n
        dr_ = np.array([o[0] for o in offs], dtype=np.int64)
        dc_ = np.array([o[1] for o in offs], dtype=np.int64)
        step = np.sqrt((dr_ * dr_ + dc_ * dc_).astype(np.float64))
        ux = dc_ / step
        uy = -dr_ / step
        # the 8 paper moves keep their 8-set values bit for bit (UX, UY, STEP)
        for j in range(N_HEADINGS):
            i = j * (n // N_HEADINGS)
            assert (dr_[i], dc_[i]) == (DR[j], DC[j])
            ux[i], uy[i], step[i] = UX[j], UY[j], STEP[j]
        arrs = [dr_, dc_, ux, uy, step]
    for a in arrs:
        a.flags.writeable = False
    return arrs[0], arrs[1], arrs[2], arrs[3], arrs[4]


def move_set(n: int = 8) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The ``n`` primitive moves (n = 8, 16 or 32) as read-only arrays ``(dr, dc, ux, uy, step)``.

    Ordered by angle counter-clockwise from east; ``dr``, ``dc`` row and column offsets
    (row 0 is north), ``(ux, uy)`` the unit vector (x east, y north), ``step`` the length
    in cells. 8: the lattice headings (``DR, DC, UX, UY, STEP`` exactly); 16: those and
    the 8 knight moves of the 5x5 neighbourhood (as GRASS ``r.cost -k``); 32: those and
    the 16 moves (1, 3), (2, 3) and their rotations and reflections of the 7x7
    neighbourhood. The heading of move index k is the yaw ``atan2(uy[k], ux[k])``.

    >>> dr, dc, ux, uy, step = move_set(16)
    >>> [(int(a), int(b)) for a, b in zip(dr[:4], dc[:4])]   # E, ENE, NE, NNE
    [(0, 1), (-1, 2), (-1, 1), (-2, 1)]
    >>> round(math.degrees(math.atan2(uy[1], ux[1])), 2), round(float(step[1]), 4)
    (26.57, 2.2361)
    """
    return _move_set(int(n))


def paper_indices(n: int) -> np.ndarray:
    """Indices in ``move_set(n)`` of the 8 lattice headings E, NE, N, ... (0, n/8, 2n/8, ...)."""
    if n not in _RADIUS:
        raise ValueError(f"a move set has {', '.join(map(str, MOVE_SET_SIZES))} moves, got {n!r}")
    return np.arange(N_HEADINGS) * (n // N_HEADINGS)


def move_of_offset(dr: int, dc: int, n: int = 8) -> int:
    """The index in ``move_set(n)`` of the move by ``(dr, dc)`` rows and columns
    (ValueError when it is not one of the set's moves).

    >>> move_of_offset(-1, 2, 16), move_of_offset(-1, 0, 32)
    (1, 8)
    """
    dr_, dc_ = move_set(n)[:2]
    hit = np.flatnonzero((dr_ == int(dr)) & (dc_ == int(dc)))
    if len(hit) != 1:
        raise ValueError(f"({dr}, {dc}) is not a move of the {n}-move set")
    return int(hit[0])


def move_of_yaw(yaw: float, n: int = 8, tol: float = 1e-6) -> Optional[int]:
    """The index in ``move_set(n)`` of the move whose yaw is ``yaw`` (radians, within
    ``tol``), or None (for ``n = 8`` it is :func:`heading_index`)."""
    ux, uy = move_set(n)[2:4]
    d = np.abs(np.angle(np.exp(1j * (np.arctan2(uy, ux) - float(yaw)))))
    k = int(np.argmin(d))
    return k if d[k] <= tol else None


def move_turn_angle_deg(n: int, a: int, b: int) -> float:
    """The turn (degrees, 0..180) from move ``a`` to move ``b`` of ``move_set(n)``, from
    the integer offsets (exact multiples of 45 between the paper moves)."""
    dr, dc = move_set(n)[:2]
    xa, ya, xb, yb = int(dc[a]), -int(dr[a]), int(dc[b]), -int(dr[b])
    return math.degrees(math.atan2(abs(xa * yb - ya * xb), xa * xb + ya * yb))


def move_turn_tangent(n: int, a: int, b: int, cell_size: float) -> float:
    """Tangent length (m) of the turn from move ``a`` to move ``b`` of ``move_set(n)``:
    the longer of the two moves (on the 8 headings, the ring rule of docs/architecture.md: the
    diagonal's length when either move is diagonal, else the cell size)."""
    step = move_set(n)[4]
    return cell_size * float(max(step[a], step[b]))


def move_turn_table(inner: float, outer: float, cell_size: float, path_width: float = 6.0,
                    n: int = 8) -> np.ndarray:
    """``(n, n)`` boolean table ``[arrival move, next move]`` of the turns between moves of
    ``move_set(n)`` a vehicle with ring radii ``inner`` and ``outer`` (m) may make: the
    ring rule of :func:`turn_allowed` with the turn angle :func:`move_turn_angle_deg` and
    the tangent length :func:`move_turn_tangent` (the longer move). For ``n = 8`` it is
    :func:`allowed_turn_table`; restricted to the 8 paper moves (:func:`paper_indices`)
    every set gives that table.

    >>> t16 = move_turn_table(2.793, 4.881, cell_size=6.0, path_width=6.0, n=16)
    >>> p = paper_indices(16)
    >>> bool((t16[np.ix_(p, p)] == allowed_turn_table(2.793, 4.881, 6.0, 6.0)).all())
    True
    """
    if not (math.isfinite(cell_size) and cell_size > 0):
        raise ValueError(f"cell_size must be positive, got {cell_size}")
    if not (math.isfinite(path_width) and path_width > 0):
        raise ValueError(f"path_width must be positive, got {path_width}")
    n = int(n)
    move_set(n)  # validates n
    table = np.zeros((n, n), dtype=bool)
    for a in range(n):
        for b in range(n):
            table[a, b] = turn_allowed(move_turn_angle_deg(n, a, b), move_turn_tangent(n, a, b, cell_size),
                                       path_width, inner, outer)
    return table


def crossed_cells(dr: int, dc: int) -> list[tuple[int, int]]:
    """Offsets (row, col) of the cells whose interior the straight segment between the
    centres of cell (0, 0) and cell (dr, dc) passes through, in driving order (both end
    cells included; a cell touched only at a corner is not crossed, as on the diagonal
    lattice moves). Exact rational arithmetic.

    >>> crossed_cells(-1, 2)            # a knight move crosses four cells
    [(0, 0), (0, 1), (-1, 1), (-1, 2)]
    >>> crossed_cells(-1, 1)            # a diagonal: its two end cells
    [(0, 0), (-1, 1)]
    """
    dr, dc = int(dr), int(dc)
    if (dr, dc) == (0, 0):
        return [(0, 0)]
    # parameters t in (0, 1) where the segment crosses a cell boundary (half-integer row or col)
    ts = {Fraction(0), Fraction(1)}
    for d in (dr, dc):
        if d != 0:
            for k in range(-abs(d), abs(d) + 1):
                t = Fraction(2 * k + 1, 2 * d)
                if 0 < t < 1:
                    ts.add(t)
    bounds = sorted(ts)
    out: list[tuple[int, int]] = []
    for t0, t1 in zip(bounds[:-1], bounds[1:]):
        tm = (t0 + t1) / 2  # inside one cell: round to the nearest centre
        cell = (math.floor(dr * tm + Fraction(1, 2)), math.floor(dc * tm + Fraction(1, 2)))
        if not out or out[-1] != cell:
            out.append(cell)
    return out


class MoveTable(NamedTuple):
    """A move set's per-move arrays for compiled code (:func:`move_table`)."""

    dr: np.ndarray       # (n,) int64 row offsets
    dc: np.ndarray       # (n,) int64 column offsets
    ux: np.ndarray       # (n,) unit vector, x east
    uy: np.ndarray       # (n,) unit vector, y north
    step: np.ndarray     # (n,) length in cells
    pieces: np.ndarray   # (n,) int64: the physics' pieces of the move (``subdivide``)
    cross: np.ndarray    # (n, kmax, 2) int64: offsets of the crossed cells (crossed_cells), padded
    n_cross: np.ndarray  # (n,) int64: how many rows of ``cross`` are the move's


@lru_cache(maxsize=None)
def move_table(n: int = 8) -> MoveTable:
    """Per-move arrays of ``move_set(n)`` for the compiled segment physics: the offsets,
    unit vectors and lengths, the number of equal pieces :func:`subdivide` cuts the move
    into (``ceil(step / PIECE_CELLS)``; 1 for the 8 lattice moves, 2 for knight moves, 3
    for the 7x7 moves; the same for every cell and cell size) and the crossed cells."""
    dr, dc, ux, uy, step = move_set(n)
    pieces = np.array([max(1, math.ceil(float(s) / PIECE_CELLS - 1e-9)) for s in step], dtype=np.int64)
    cells = [crossed_cells(int(a), int(b)) for a, b in zip(dr, dc)]
    kmax = max(len(c) for c in cells)
    cross = np.zeros((len(cells), kmax, 2), dtype=np.int64)
    for i, cs in enumerate(cells):
        cross[i, :len(cs)] = cs
    n_cross = np.array([len(c) for c in cells], dtype=np.int64)
    for a in (pieces, cross, n_cross):
        a.flags.writeable = False
    return MoveTable(dr, dc, ux, uy, step, pieces, cross, n_cross)
