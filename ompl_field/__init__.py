"""ompl-field: energy-efficient routes for ground vehicles on DEM + landcover rasters,
as an OMPL plugin (validators, objectives, an optimal lattice A* planner, tours)."""

import logging as _logging
from importlib import metadata as _metadata

from . import datasets
from .errors import (FieldError, FrictionError, ImpassablePointError, NoRouteError, OutOfBoundsError,
                     RasterError, TourError, VehicleError)
from .physics import OBJECTIVES, Physics
from .planner import EnergyAStar, PAPER_BASELINES
from .problem import FieldProblem, make_setup, problem_of
from .route import Route
from .terrain import FieldModel
from .tours import LegMatrix, Tour, leg_matrix, plan_tour
from .vehicles import VEHICLES, Vehicle, vehicle

_logging.getLogger("ompl_field").addHandler(_logging.NullHandler())

try:
    __version__ = _metadata.version("ompl-field")
except _metadata.PackageNotFoundError:  # pragma: no cover - running from a source tree without installing
    __version__ = "0+unknown"

__all__ = [
    "FieldModel", "Vehicle", "vehicle", "VEHICLES", "Physics", "OBJECTIVES", "make_setup", "FieldProblem",
    "problem_of", "EnergyAStar", "PAPER_BASELINES", "Route", "datasets",
    "FieldError", "RasterError", "FrictionError", "OutOfBoundsError", "ImpassablePointError", "VehicleError",
    "NoRouteError", "TourError", "plan_tour", "Tour", "leg_matrix", "LegMatrix",
]
