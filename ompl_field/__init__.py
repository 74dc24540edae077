"""ompl-field: energy-efficient routes for ground vehicles on DEM + landcover rasters,
as an OMPL plugin (validators, objectives, an optimal lattice A* planner, tours).

The public names below are imported on first use (PEP 562), so ``import ompl_field``
and the command line start without loading OMPL, numba and rasterio until a command
needs them.
"""

from __future__ import annotations

import importlib as _importlib
import logging as _logging
from typing import TYPE_CHECKING, Any

from .errors import (FieldError, FrictionError, ImpassablePointError, NoRouteError, OutOfBoundsError,
                     RasterError, TourError, VehicleError)

_logging.getLogger("ompl_field").addHandler(_logging.NullHandler())

#: public name -> the module that defines it ("" : the name is a submodule)
_LAZY = {
    "datasets": "", "progress": "",
    "OBJECTIVES": ".physics", "Physics": ".physics",
    "EnergyAStar": ".planner", "PAPER_BASELINES": ".planner",
    "FieldProblem": ".problem", "make_setup": ".problem", "problem_of": ".problem",
    "Route": ".route",
    "FieldModel": ".terrain",
    "LegMatrix": ".tours", "Tour": ".tours", "leg_matrix": ".tours", "plan_tour": ".tours",
    "VEHICLES": ".vehicles", "Vehicle": ".vehicles", "vehicle": ".vehicles",
}

__all__ = [
    "FieldModel", "Vehicle", "vehicle", "VEHICLES", "Physics", "OBJECTIVES", "make_setup", "FieldProblem",
    "problem_of", "EnergyAStar", "PAPER_BASELINES", "Route", "datasets", "progress",
    "FieldError", "RasterError", "FrictionError", "OutOfBoundsError", "ImpassablePointError", "VehicleError",
    "NoRouteError", "TourError", "plan_tour", "Tour", "leg_matrix", "LegMatrix", "__version__",
]


def _version() -> str:
    # importlib.metadata costs more to import than the rest of this module: on first use only
    from importlib import metadata

    try:
        return metadata.version("ompl-field")
    except metadata.PackageNotFoundError:  # pragma: no cover - a source tree without installing
        return "0+unknown"


def __getattr__(name: str) -> Any:
    if name == "__version__":
        globals()[name] = version = _version()
        return version
    where = _LAZY.get(name)
    if where is None:
        raise AttributeError(f"module 'ompl_field' has no attribute {name!r}")
    value = (_importlib.import_module(f".{name}", __name__) if where == ""
             else getattr(_importlib.import_module(where, __name__), name))
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # what the lazy names are, for type checkers and IDEs
    __version__: str
    from . import datasets, progress
    from .physics import OBJECTIVES, Physics
    from .planner import PAPER_BASELINES, EnergyAStar
    from .problem import FieldProblem, make_setup, problem_of
    from .route import Route
    from .terrain import FieldModel
    from .tours import LegMatrix, Tour, leg_matrix, plan_tour
    from .vehicles import VEHICLES, Vehicle, vehicle
