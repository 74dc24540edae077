"""Motion validity: the cells and slopes along a motion and, on the lattice, the turn."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import ompl.base as ob

from ompl_field.lattice import DUBINS_SAMPLE_CELLS, TurnRule, heading_index, is_lattice_step
from ompl_field.physics import Physics
from ompl_field.turning import leaves_start

__all__ = ["FieldMotionValidator", "motion_points"]


def motion_points(si: ob.SpaceInformation, s1: ob.State, s2: ob.State, physics: Physics,
                  dubins: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices (xs, ys, yaws) of the motion s1 -> s2, sampled at most one diagonal lattice
    step apart: straight for SE2 (:meth:`Physics.subdivide`), along the Dubins curve for
    Dubins spaces (every :data:`ompl_field.lattice.DUBINS_SAMPLE_CELLS` of a cell)."""
    if not dubins:
        xs, ys = physics.subdivide(np.array([s1.getX(), s2.getX()]), np.array([s1.getY(), s2.getY()]))
        yaw = math.atan2(s2.getY() - s1.getY(), s2.getX() - s1.getX())
        return xs, ys, np.full(len(xs), yaw)
    space = si.getStateSpace()
    length = space.distance(s1, s2)
    step = physics.field.cell_size * DUBINS_SAMPLE_CELLS
    n = max(1, math.ceil(length / step))
    tmp = si.allocState()
    px: list[float] = []
    py: list[float] = []
    pyaw: list[float] = []
    for i in range(n + 1):
        space.interpolate(s1, s2, i / n, tmp)
        px.append(tmp.getX())
        py.append(tmp.getY())
        pyaw.append(tmp.getYaw())
    return np.array(px), np.array(py), np.array(pyaw)


class FieldMotionValidator(ob.MotionValidator):
    """Checks a motion's pieces with :class:`Physics` (passable cells, ascent, descent and
    cross slope), every intermediate state's validity, and on the lattice the turn from
    the first state's heading (its arrival heading) into the motion.

    For the SE2 space a motion is a straight drive whose heading is its direction; the
    turn rule applies when both the first state's yaw and the motion are lattice
    headings and the motion is one lattice step (sampling planners on SE2 are not turn
    constrained; use the Dubins space for that). A motion leaving ``start_xy`` (the
    setup's start position) is not turn-checked
    (:func:`ompl_field.turning.leaves_start`): the start has no arrival heading, the
    vehicle may orient itself where it stands, whatever yaw the start state carries; its
    stances are checked as for every motion. (A path that comes back to the start
    position leaves it unchecked again.) Thread-safe: no mutable state.
    """

    def __init__(self, si: ob.SpaceInformation, physics: Physics, turn_rule: TurnRule | None,
                 dubins: bool = False, start_xy: tuple[float, float] | None = None) -> None:
        super().__init__(si)
        self.si_ = si
        self.physics = physics
        self.turn_rule = turn_rule
        self.dubins = dubins
        self.start_xy = None if start_xy is None else (float(start_xy[0]), float(start_xy[1]))

    def _turn_ok(self, s1: ob.State, s2: ob.State) -> bool:
        if self.turn_rule is None or self.dubins:
            return True
        step = self.physics.field.cell_size
        if leaves_start(s1.getX(), s1.getY(), self.start_xy, step):
            return True  # the start has no arrival heading
        dx, dy = s2.getX() - s1.getX(), s2.getY() - s1.getY()
        if not is_lattice_step(math.hypot(dx, dy), step):
            return True
        a = heading_index(s1.getYaw())
        b = heading_index(math.atan2(dy, dx))
        if a is None or b is None:
            return True
        return self.turn_rule.lattice_ok(a, b)

    def valid_points(self, s1: ob.State, s2: ob.State) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The motion's vertices (xs, ys, yaws) and whether each piece between them is valid."""
        xs, ys, yaws = motion_points(self.si_, s1, s2, self.physics, self.dubins)
        ok = self.physics.pieces_valid(xs, ys)
        return xs, ys, yaws, ok

    def checkMotion(self, s1: ob.State, s2: ob.State, *last_valid: Any) -> bool:
        if not self._turn_ok(s1, s2):
            return False
        if not self.dubins:  # a straight motion: one compiled call (Physics.segment) when it is valid
            seg = self.physics.segment(s1.getX(), s1.getY(), s2.getX(), s2.getY())
            if seg is not None and (seg[1] == 0 or not last_valid):
                return seg[1] == 0
        xs, ys, yaws, ok = self.valid_points(s1, s2)
        # the vehicle faces its driving direction along the motion: each vertex after the
        # first must be a valid stance in that direction (on the lattice: the arrival state)
        good = bool(ok.all()) and bool(self.physics.states_ok(xs[1:], ys[1:], yaws[1:]).all())
        if not good and last_valid:
            lv = last_valid[0]
            bad = np.flatnonzero(~ok)
            i = int(bad[0]) if len(bad) else len(xs) - 2
            try:
                lv.second = i / max(1, len(xs) - 1)
                if lv.first is not None:
                    self.si_.getStateSpace().interpolate(s1, s2, lv.second, lv.first)
            except Exception:  # binding without writable pair members: the flag alone is fine
                pass
        return good
