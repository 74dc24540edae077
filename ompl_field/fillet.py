"""The turn measure and the regime rule of the turning model (:mod:`ompl_field.turning`),
plain geometry on numpy alone (so :mod:`ompl_field.lattice` can use it).

A vehicle of minimum turning radius ``r`` can drive a polyline whose corners turn by
``phi_i`` iff arcs of radius ``r`` tangent to both segments of every corner (fillets) fit:
the fillet of corner i takes ``r * tan(phi_i / 2)`` of each of its two segments. The first
and the last segment are free (see :mod:`ompl_field.turning`). :func:`fillet_radii` gives,
per corner, the largest radius with which the polyline can be driven so;
:func:`tightest_turn_m` their least; :func:`bend_runs` the run of cells a 45 degree bend
needs after it and :func:`uses_primitives` where the search runs on bend primitives;
:func:`bend_pair_run_m` the straight run two bends need between them and
:func:`counters_bind` where the paper's ring rule needs the run counters of
:mod:`ompl_field.run_counters` to keep its routes drivable.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["BEND_RUN_FACTOR", "RING_RULE_MIN_CELL_M", "bend_runs", "uses_primitives", "bend_pair_run_m",
           "ring_pairs_bind", "drivable_ring_table",
           "counters_bind", "fillet_radii", "tightest_turn_m"]

#: The straight run two 45 degree bends need between them, per metre of turning radius.
BEND_RUN_FACTOR = 2.0 * math.tan(math.pi / 8.0)


def bend_runs(min_radius_m: float, cell_size: float) -> tuple[int, int]:
    """``(n_s, n_d)``: the cells of the straight run a 45 degree bend into a straight
    (resp. diagonal) heading needs after it, ``ceil(BEND_RUN_FACTOR * r / step)``, at
    least 1."""
    need = BEND_RUN_FACTOR * float(min_radius_m)
    out = []
    for step in (1.0, math.sqrt(2.0)):
        out.append(max(1, math.ceil(need / (step * float(cell_size)) - 1e-9)))
    return out[0], out[1]


#: The paper's ring rule applies from this cell size on (its resolutions), where a bend's
#: run is one cell.
RING_RULE_MIN_CELL_M = 6.0


def uses_primitives(min_radius_m: float, cell_size: float, moves: int = 8) -> bool:
    """Whether the search runs on bend primitives (on every move set, ``moves`` 8, 16 or
    32 alike): cells finer than :data:`RING_RULE_MIN_CELL_M` or a 45 degree bend that
    needs a run longer than one straight cell (``BEND_RUN_FACTOR * r > cell_size``). Else
    the paper's ring rule: on cells of 6 m and more where two 45 degree bends on
    successive cells fillet at radius ``r`` or more (the ring rule checks each bend on its
    own; on finer cells its 90 degree turns would compound with their neighbours even
    where its 45 degree bends do not)."""
    return float(cell_size) < RING_RULE_MIN_CELL_M or bend_runs(min_radius_m, cell_size)[0] > 1


def bend_pair_run_m(min_radius_m: float, phi1_deg: float, phi2_deg: float) -> float:
    """The straight run (metres) two corners turning by ``phi1_deg`` and ``phi2_deg``
    need between them: ``r * (tan(phi1 / 2) + tan(phi2 / 2))``, their fillets' share of it."""
    return float(min_radius_m) * (math.tan(math.radians(float(phi1_deg)) / 2.0)
                                  + math.tan(math.radians(float(phi2_deg)) / 2.0))


def counters_bind(table: ArrayLike, min_radius_m: float, cell_size: float) -> bool:
    """Whether two bends the 8-heading ring table ``table`` allows on successive cells can
    fillet below ``min_radius_m``: some h0 -> h -> h' with both bends allowed whose
    :func:`bend_pair_run_m` exceeds one step in h (``cell_size``, or its sqrt(2) on a
    diagonal). Where none does, every route of the table is drivable by the fillet
    measure (the first and last segments bound nothing) and the ring rule's search needs
    no run counters."""
    ang = np.arange(8) * (math.pi / 4.0)  # the lattice headings E, NE, N, ... (ompl_field.lattice's)
    length = float(cell_size) * np.where(np.arange(8) % 2 == 1, math.sqrt(2.0), 1.0)
    return ring_pairs_bind(table, np.cos(ang), np.sin(ang), length, min_radius_m)


def _half_turn_tans(ux: np.ndarray, uy: np.ndarray) -> np.ndarray:
    """[h0, h]: tan of half the turn from heading h0 to h (unit vectors ``ux, uy``)."""
    cos = np.clip(np.outer(ux, ux) + np.outer(uy, uy), -1.0, 1.0)
    with np.errstate(over="ignore", invalid="ignore"):
        return np.tan(np.arccos(cos) / 2.0)


def ring_pairs_bind(table: ArrayLike, ux: ArrayLike, uy: ArrayLike, lengths_m: ArrayLike,
                    min_radius_m: float) -> bool:
    """:func:`counters_bind` for any move set: whether some h0 -> h -> h1 with both bends
    allowed by the ring ``table`` (n x n) needs more run between them
    (:func:`bend_pair_run_m`) than one move in h (``lengths_m[h]``); ``(ux, uy)`` the
    headings' unit vectors."""
    t = np.asarray(table, dtype=bool)
    ux, uy, length = (np.asarray(a, dtype=np.float64) for a in (ux, uy, lengths_m))
    half_tan = _half_turn_tans(ux, uy)
    bends = t & ~np.eye(len(ux), dtype=bool)  # allowed turns that change the heading
    with np.errstate(invalid="ignore", over="ignore"):
        need = float(min_radius_m) * (half_tan[:, :, None] + half_tan[None, :, :])  # [h0, h, h1]
    pairs = bends[:, :, None] & bends[None, :, :]
    return bool(np.any(pairs & (need > length[None, :, None] * (1 + 1e-9))))


def drivable_ring_table(table: ArrayLike, ux: ArrayLike, uy: ArrayLike, lengths_m: ArrayLike,
                        min_radius_m: float) -> np.ndarray:
    """The ring ``table`` without the bends whose fillet takes more than half of either
    move beside it: a turn by ``phi`` from h to h' stays when ``r tan(phi / 2)`` is at most
    half of ``lengths_m[h]`` and of ``lengths_m[h']``. Two bends on successive moves then
    never need more run than the move between them (:func:`ring_pairs_bind` is False), so
    every route of the table drives with fillets of radius ``r``. The ring rule of the 16-
    and 32-move sets on cells of 6 m and more, which have no run counters."""
    t = np.array(table, dtype=bool)
    ux, uy, length = (np.asarray(a, dtype=np.float64) for a in (ux, uy, lengths_m))
    fillet = float(min_radius_m) * _half_turn_tans(ux, uy)
    room = 0.5 * np.minimum(length[:, None], length[None, :]) * (1 + 1e-9)
    keep = np.eye(len(ux), dtype=bool) | (fillet <= room)
    return t & keep


def _corners(xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The corners' turn angles (radians, > 0) and the lengths of the straight segments
    between them (one more than corners): zero-length pieces dropped, collinear ones merged."""
    dx, dy = np.diff(xs), np.diff(ys)
    lens = np.hypot(dx, dy)
    keep = lens > 1e-9 * max(1.0, float(np.max(lens, initial=0.0)))
    dx, dy, lens = dx[keep], dy[keep], lens[keep]
    if len(lens) == 0:
        return np.zeros(0), np.zeros(0)
    ang = np.arctan2(dy, dx)
    phi = np.abs(np.angle(np.exp(1j * np.diff(ang))))
    seg = [float(lens[0])]
    turns = []
    for i, p in enumerate(phi):
        if p > 1e-9:
            turns.append(float(p))
            seg.append(0.0)
        seg[-1] += float(lens[i + 1])
    return np.array(turns), np.array(seg)


def fillet_radii(xs: ArrayLike, ys: ArrayLike) -> np.ndarray:
    """The largest radius at which each corner of the polyline can be driven (metres;
    see the module docstring): for corner i, ``min`` over its two segments of the
    segment's length over the ``tan(phi / 2)`` of its corners, the first and last
    segments free; 0 for a reversal (180 degrees). One entry per corner (a vertex where
    the direction changes), in order."""
    phi, seg = _corners(np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64))
    m = len(phi)
    out = np.full(m, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        tan = np.where(phi >= math.pi - 1e-9, np.inf, np.tan(phi / 2.0))
        for i in range(m):
            if not np.isfinite(tan[i]):
                out[i] = 0.0
                continue
            if i > 0:  # the segment to the previous corner
                out[i] = min(out[i], seg[i] / (tan[i - 1] + tan[i]))
            if i < m - 1:  # the segment to the next corner
                out[i] = min(out[i], seg[i + 1] / (tan[i] + tan[i + 1]))
    return out


def tightest_turn_m(xs: ArrayLike, ys: ArrayLike) -> float:
    """The polyline's tightest turn: the least of :func:`fillet_radii` (``inf`` when it
    has at most one corner)."""
    r = fillet_radii(xs, ys)
    return float(r.min()) if len(r) else math.inf
