"""Exception tree of the Python API.

Inside OMPL ``solve(ptc)`` calls the planners return a ``PlannerStatus`` instead of
raising; everything else raises one of these, with a one-line message that names the
file, parameter or point at fault.
"""

from __future__ import annotations

__all__ = [
    "FieldError",
    "RasterError",
    "GridTooLargeError",
    "FrictionError",
    "OutOfBoundsError",
    "ImpassablePointError",
    "VehicleError",
    "NoRouteError",
    "TourError",
]


class FieldError(ValueError):
    """Base class of every error raised by ompl-field for bad input or no route."""


class RasterError(FieldError):
    """A raster file is missing, unreadable, has no CRS, or does not overlap."""


class GridTooLargeError(RasterError):
    """A query on this grid (raster extent at this cell size) would not fit in memory.

    ``name`` (the raster), ``rows``, ``cols``, ``cell_size``, ``needed`` and ``available``
    (bytes) and ``fitting_cell_size`` (m; inf when no cell size helps) say by how much;
    ``limit`` what bounds the memory (the memory available, or the address-space limit),
    ``ulimit_kib`` the ``ulimit -v`` under which the grid would fit (0 without such a
    limit), ``source_cells`` the cells of the source rasters read."""

    def __init__(self, message: str, *, name: str = "", rows: int = 0, cols: int = 0, cell_size: float = 0.0,
                 needed: int = 0, available: int = 0, fitting_cell_size: float = 0.0,
                 limit: str = "the memory available", ulimit_kib: int = 0, source_cells: int = 0) -> None:
        super().__init__(message)
        self.name, self.rows, self.cols, self.cell_size = name, rows, cols, cell_size
        self.needed, self.available, self.fitting_cell_size = needed, available, fitting_cell_size
        self.limit, self.ulimit_kib, self.source_cells = limit, ulimit_kib, source_cells


class FrictionError(FieldError):
    """A friction table is malformed or lacks a class code present in the landcover."""


class OutOfBoundsError(FieldError):
    """A point lies outside the raster extent."""


class ImpassablePointError(FieldError):
    """A start, goal or target lies on a cell the vehicle cannot stand on."""


class VehicleError(FieldError):
    """A vehicle profile has impossible numbers or an unknown name."""


class NoRouteError(FieldError):
    """No route exists for this vehicle between the given points."""


class TourError(FieldError):
    """A multi-target tour request is malformed (names, counts, start or end)."""
