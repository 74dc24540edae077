"""The turning rule (DESIGN section 4) for lattice turns and for arbitrary polylines."""

from __future__ import annotations

import math

import numpy as np

from ompl_field.vehicles import Vehicle, turn_allowed

__all__ = ["TurnRule", "heading_index"]


def heading_index(yaw: float, tol: float = 1e-6):
    """The lattice heading 0..7 of ``yaw`` (radians), or None when it is not a multiple of 45 deg."""
    q = yaw / (math.pi / 4.0)
    k = round(q)
    if abs(q - k) > tol:
        return None
    return int(k) % 8


class TurnRule:
    """Allowed turns of a vehicle for a cell size and path width.

    ``table[a, b]`` says whether a move in heading ``b`` may follow one in heading ``a``.
    For general polylines the same ring rule applies with the tangent length ``t`` = the
    longer of the two adjacent segments (on the lattice this is the DESIGN rule: the
    diagonal's length when either move is diagonal).
    """

    def __init__(self, vehicle: Vehicle, cell_size: float, path_width: float = 6.0) -> None:
        self.vehicle = vehicle
        self.cell_size = float(cell_size)
        self.path_width = float(path_width)
        self.table = vehicle.allowed_turns(cell_size, path_width)

    def lattice_ok(self, arrival: int, nxt: int) -> bool:
        return bool(self.table[arrival, nxt])

    def turn_angles(self, xs, ys) -> np.ndarray:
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

    def violations(self, xs, ys) -> int:
        """Number of vertices of a polyline whose turn the vehicle cannot make."""
        xs, ys = np.asarray(xs, float), np.asarray(ys, float)
        dx, dy = np.diff(xs), np.diff(ys)
        lens = np.hypot(dx, dy)
        keep = lens > 1e-9
        lens = lens[keep]
        phis = self.turn_angles(xs, ys)
        v = self.vehicle
        bad = 0
        for i, phi in enumerate(phis):
            t = max(lens[i], lens[i + 1])
            if not turn_allowed(round(phi, 6), t, self.path_width, v.inner_ring_m, v.outer_ring_m):
                bad += 1
        return bad
