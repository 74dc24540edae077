"""Distance objectives (metres): planar length (eq. 1-3) and surface (3-D) length."""

from __future__ import annotations

from .base import FieldObjective

__all__ = ["PlanarDistanceObjective", "SurfaceDistanceObjective"]


class PlanarDistanceObjective(FieldObjective):
    """Planar length in metres (the paper's traditional A*, eq. 1-3)."""

    kind = "planar"


class SurfaceDistanceObjective(FieldObjective):
    """3-D length over the DEM surface in metres."""

    kind = "surface"
