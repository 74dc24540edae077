"""ompl-field: energy-efficient routes for ground vehicles on DEM + landcover rasters,
as an OMPL plugin (validators, objectives, an optimal lattice A* planner, tours).

The public names below are imported on first use (PEP 562), so ``import ompl_field``
and the command line start without loading OMPL, numba and rasterio until a command
needs them.
"""

from __future__ import annotations

import os as _os
import signal as _signal
import sys as _sys
from types import FrameType as _FrameType
from typing import Optional as _Optional


def _cli_process() -> bool:
    """Whether this process is the ``ompl-field`` command: its console script, or
    ``python -m ompl_field.cli`` (while ``-m`` locates a module, ``sys.argv[0]`` is "-m")."""
    script = getattr(_sys.modules.get("__main__"), "__file__", None) or ""
    if _os.path.basename(script) == "ompl-field":
        return True
    argv = list(getattr(_sys, "orig_argv", ()))
    if _sys.argv[:1] != ["-m"] or "-m" not in argv:
        return False
    return argv[argv.index("-m") + 1:argv.index("-m") + 2] == ["ompl_field.cli"]


def _leave_on_signal(signum: int, frame: _Optional[_FrameType]) -> None:
    """Ctrl-C or SIGTERM before the command line's own handler is installed: nothing has
    been written yet, so the line and the exit code are all there is to do (the same as
    ``ompl_field.cli._interrupt.SIGNALS``)."""
    term = signum == _signal.SIGTERM
    _os.write(2, b"ompl-field: terminated\n" if term else b"ompl-field: interrupted\n")
    _os._exit(143 if term else 130)


# Only in the command's own process (a script importing ompl_field keeps Python's
# KeyboardInterrupt): from the package's first line, so that a signal while the command
# line's modules are imported is one line and its exit code, never a traceback; the
# command line installs its full handler (which also removes temporaries) in entry().
if _cli_process():
    for _sig in (_signal.SIGINT, _signal.SIGTERM):
        _signal.signal(_sig, _leave_on_signal)

import importlib as _importlib  # noqa: E402
import logging as _logging  # noqa: E402
from typing import TYPE_CHECKING, Any  # noqa: E402

from .errors import (FieldError, FrictionError, ImpassablePointError, NoRouteError, OutOfBoundsError,  # noqa: E402
                     RasterError, TourError, VehicleError)

_logging.getLogger("ompl_field").addHandler(_logging.NullHandler())

#: public name -> the module that defines it ("" : the name is a submodule)
_LAZY = {
    "datasets": "", "progress": "",
    "OBJECTIVES": ".physics", "Physics": ".physics",
    "EnergyAStar": ".planner", "PAPER_BASELINES": ".planner", "PlannerSettings": ".planner",
    "FieldProblem": ".problem", "make_setup": ".problem", "problem_of": ".problem", "release_setup": ".problem",
    "Route": ".route",
    "FieldModel": ".terrain",
    "LegMatrix": ".tours", "Tour": ".tours", "leg_matrix": ".tours", "plan_tour": ".tours",
    "VEHICLES": ".vehicles", "Vehicle": ".vehicles", "vehicle": ".vehicles",
    "BarrierError": ".barriers", "read_barriers": ".barriers", "with_barriers": ".barriers",
    "burn_barriers": ".barriers",
    "CostSurface": ".surface", "cost_surface": ".surface",
}

__all__ = [
    "FieldModel", "Vehicle", "vehicle", "VEHICLES", "Physics", "OBJECTIVES", "make_setup", "FieldProblem",
    "problem_of", "release_setup", "EnergyAStar", "PlannerSettings", "PAPER_BASELINES", "Route", "datasets", "progress",
    "FieldError", "RasterError", "FrictionError", "OutOfBoundsError", "ImpassablePointError", "VehicleError",
    "NoRouteError", "TourError", "plan_tour", "Tour", "leg_matrix", "LegMatrix", "__version__",
    "BarrierError", "read_barriers", "with_barriers", "burn_barriers", "CostSurface", "cost_surface",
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
    from .planner import PAPER_BASELINES, EnergyAStar, PlannerSettings
    from .problem import FieldProblem, make_setup, problem_of, release_setup
    from .route import Route
    from .terrain import FieldModel
    from .tours import LegMatrix, Tour, leg_matrix, plan_tour
    from .vehicles import VEHICLES, Vehicle, vehicle
    from .barriers import BarrierError, burn_barriers, read_barriers, with_barriers
    from .surface import CostSurface, cost_surface
