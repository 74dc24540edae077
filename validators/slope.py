"""State validity: landcover passability plus slope along the yaw and cross slope."""

from __future__ import annotations

import ompl.base as ob

from ompl_field.physics import Physics

__all__ = ["FieldStateValidityChecker"]


class FieldStateValidityChecker(ob.StateValidityChecker):
    """A state (x, y, yaw) is valid iff its cell is passable and the terrain slope along
    the yaw and across it (Horn's gradient of the cell) is within the vehicle's limits.

    Stateless apart from read-only arrays, hence thread-safe as OMPL requires.
    """

    def __init__(self, si: ob.SpaceInformation, physics: Physics) -> None:
        super().__init__(si)
        self.physics = physics

    def isValid(self, state: ob.State) -> bool:
        return self.physics.state_ok(state.getX(), state.getY(), state.getYaw())
