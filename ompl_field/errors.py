"""Exception tree of the Python API.

Inside OMPL ``solve(ptc)`` calls the planners return a ``PlannerStatus`` instead of
raising; everything else raises one of these, with a one-line message that names the
file, parameter or point at fault.
"""

from __future__ import annotations

__all__ = [
    "FieldError",
    "RasterError",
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
