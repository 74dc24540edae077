"""OMPL optimization objectives on a field: energy (J) and planar / surface distance (m).

Installed as ``ompl_field.objectives``. One class per record of
:data:`ompl_field.objective_kinds.OBJECTIVE_KINDS` (its ``ompl_class``);
:data:`OBJECTIVE_CLASSES` maps the objective names to them.
"""

from ompl_field.objective_kinds import OBJECTIVE_KINDS

from .base import FieldObjective
from .distance import PlanarDistanceObjective, SurfaceDistanceObjective
from .energy import EnergyNoLandcoverObjective, EnergyNoTerrainObjective, EnergyObjective

__all__ = ["FieldObjective", "EnergyObjective", "EnergyNoLandcoverObjective", "EnergyNoTerrainObjective",
           "PlanarDistanceObjective", "SurfaceDistanceObjective", "OBJECTIVE_CLASSES"]

#: The OMPL objective class of each objective, by name.
OBJECTIVE_CLASSES: dict[str, type[FieldObjective]] = {name: globals()[k.ompl_class]
                                                      for name, k in OBJECTIVE_KINDS.items()}
