"""Energy objectives (joules): the full model and the paper's "excluding landcover" and
"excluding terrain" variants."""

from __future__ import annotations

from .base import FieldObjective

__all__ = ["EnergyObjective", "EnergyNoLandcoverObjective", "EnergyNoTerrainObjective"]


class EnergyObjective(FieldObjective):
    """Energy in joules: ``V_theta m g max(0, mu d + dz)`` per piece (ompl_field.physics)."""

    kind = "energy"


class EnergyNoLandcoverObjective(FieldObjective):
    """Energy in joules with one friction coefficient for every passable class
    (``Physics.uniform_mu``; Table 4 experiment b)."""

    kind = "energy-no-landcover"


class EnergyNoTerrainObjective(FieldObjective):
    """Friction work on the plane in joules, ``m g mu d`` per piece: landcover without the
    terrain factor (no climbing term, no cross-slope factor; Fig. 9b)."""

    kind = "energy-no-terrain"
