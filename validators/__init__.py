"""OMPL validity checking for ground vehicles on a field: landcover, slopes, turning.

Installed as ``ompl_field.validators``.
"""

from .landcover import cell_passable
from .motion import FieldMotionValidator
from .slope import FieldStateValidityChecker
from .turning import TurnRule

__all__ = ["FieldStateValidityChecker", "FieldMotionValidator", "TurnRule", "cell_passable"]
