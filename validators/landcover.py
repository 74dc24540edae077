"""Landcover passability: a point is passable iff it is inside the raster, its DEM cell
has data and its landcover class has a friction coefficient (not impassable)."""

from __future__ import annotations

import numpy as np

from ompl_field.terrain import FieldModel

__all__ = ["cell_passable"]


def cell_passable(field: FieldModel, x, y) -> np.ndarray:
    """Vectorised passability of map points ``(x, y)``."""
    row, col, inside = field.cells_of(np.atleast_1d(x), np.atleast_1d(y))
    return inside & field.passable[row, col]
