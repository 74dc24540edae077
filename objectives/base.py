"""Shared machinery: a motion's cost is the physics cost of its sampled vertices."""

from __future__ import annotations

import math

import ompl.base as ob

from ompl_field.objective_kinds import ObjectiveKind, objective_kind
from ompl_field.physics import Physics
from ompl_field.validators.motion import motion_points

__all__ = ["FieldObjective"]


class FieldObjective(ob.OptimizationObjective):
    """Base of the field objectives: ``stateCost`` is zero, ``motionCost`` is the cost of
    the motion's pieces (straight for SE2, along the curve for Dubins) under ``kind``, the
    name of a record of :data:`ompl_field.objective_kinds.OBJECTIVE_KINDS` (``spec``)."""

    kind: str = "energy"
    #: The record of ``kind`` and its unit, ``"J"`` or ``"m"`` (set for every subclass).
    spec: ObjectiveKind = objective_kind("energy")
    unit: str = spec.unit

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        cls.spec = objective_kind(cls.kind)
        cls.unit = cls.spec.unit

    def __init__(self, si: ob.SpaceInformation, physics: Physics, dubins: bool = False,
                 goal_xy: tuple[float, float] | None = None) -> None:
        super().__init__(si)
        self.si_ = si
        self.physics = physics
        self.dubins = dubins
        self.goal_xy = goal_xy
        self.h_a, self.h_b = physics.heuristic_params(self.kind)

    def isSymmetric(self) -> bool:
        """Whether a motion costs the same both ways (OMPL's RRT* family then reuses one
        direction's cost for the other): the record's ``symmetric`` on the SE2 space,
        False on the Dubins space (the curve from s2 to s1 is not the curve from s1 to s2).
        False for the energy kinds (climbing costs, going down recovers nothing;
        ``energy-no-terrain`` too: a piece vertex on a cell boundary may fall in different
        cells each way); True for planar and surface distance. (The ompl 2.0.1 binding
        dispatches this override to C++.)"""
        return not self.dubins and self.spec.symmetric

    def stateCost(self, state: ob.State) -> ob.Cost:
        return ob.Cost(0.0)

    def motionCost(self, s1: ob.State, s2: ob.State) -> ob.Cost:
        if not self.dubins:  # a straight motion: one compiled call (Physics.segment)
            seg = self.physics.segment(s1.getX(), s1.getY(), s2.getX(), s2.getY(), self.kind)
            if seg is not None:
                return ob.Cost(seg[0])
        xs, ys, _ = motion_points(self.si_, s1, s2, self.physics, self.dubins)
        return ob.Cost(self.physics.cost(xs, ys, self.kind, subdivide=False))

    def _lower_bound(self, x1: float, y1: float, x2: float, y2: float) -> float:
        d = math.hypot(x2 - x1, y2 - y1)
        if self.h_b == 0.0:
            return self.h_a * d
        dz = self.physics.rise(x1, y1, x2, y2)
        return max(0.0, self.h_a * d + self.h_b * dz)

    def motionCostHeuristic(self, s1: ob.State, s2: ob.State) -> ob.Cost:
        """Admissible lower bound ``m g max(0, mu_min d + dz)`` (distance objectives: ``d``)."""
        return ob.Cost(self._lower_bound(s1.getX(), s1.getY(), s2.getX(), s2.getY()))

    def costToGo(self, state: ob.State, goal: ob.Goal) -> ob.Cost:
        """Admissible cost-to-go to the goal position (any heading)."""
        if self.goal_xy is None:
            return ob.Cost(0.0)
        return ob.Cost(self._lower_bound(state.getX(), state.getY(), *self.goal_xy))
