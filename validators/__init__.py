"""OMPL validity checking for ground vehicles on a field: landcover, slopes, turning.

Landcover passability and slopes are :class:`ompl_field.Physics`'s (one definition, used
by the lattice too); the turning rule is :class:`ompl_field.lattice.TurnRule`, importable
from here.

Installed as ``ompl_field.validators``.
"""

from .motion import FieldMotionValidator
from .slope import FieldStateValidityChecker
from .turning import TurnRule

__all__ = ["FieldStateValidityChecker", "FieldMotionValidator", "TurnRule"]
