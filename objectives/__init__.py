"""OMPL optimization objectives on a field: energy (J) and planar / surface distance (m).

Installed as ``ompl_field.objectives``.
"""

from .distance import PlanarDistanceObjective, SurfaceDistanceObjective
from .energy import EnergyNoLandcoverObjective, EnergyNoTerrainObjective, EnergyObjective

__all__ = ["EnergyObjective", "EnergyNoLandcoverObjective", "EnergyNoTerrainObjective", "PlanarDistanceObjective",
           "SurfaceDistanceObjective"]
