"""Energy objectives (joules): the full model and the paper's "excluding landcover"."""

from __future__ import annotations

from .base import FieldObjective

__all__ = ["EnergyObjective", "EnergyNoLandcoverObjective"]


class EnergyObjective(FieldObjective):
    """Energy in joules: ``V_theta m g max(0, mu d + dz)`` per piece (ompl_field.physics)."""

    kind = "energy"


class EnergyNoLandcoverObjective(FieldObjective):
    """Energy in joules with one friction coefficient for every passable class
    (``Physics.uniform_mu``; Table 4 experiment b)."""

    kind = "energy-no-landcover"
