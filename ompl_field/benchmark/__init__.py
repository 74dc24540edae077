"""Planner comparison studies: EnergyAStar beside OMPL's own planners on one field problem,
through ``ompl.tools.Benchmark``, with results in the formats OMPL's tools read.

:func:`run_benchmark` takes a setup from :func:`ompl_field.make_setup`, runs every chosen
planner ``runs`` times for ``time_limit`` seconds each, writes the OMPL benchmark
``.log`` and converts it to SQLite (the Planner Arena format) with the
``ompl_benchmark_statistics`` that ships in the ompl wheel. Every solution, whoever
planned it, is scored after the run by the same validators and the same energy model
(:class:`ompl_field.Route`), so the figures compare; the per-run figures are also added
to the database's ``runs`` table (``field_energy``, ``slope_violations``, ...).

PRM and PRM* (``PROXY_PLANNERS``) cannot run with a Python objective or with more than
one goal state on the ompl 2.0.1 wheel: PRM's solution thread calls Python (the
objective, or the motion validator for extra goal states) while ``solve()`` holds the
GIL and the thread holds the roadmap mutex, a deadlock. They run in a second experiment
of the same log set with OMPL's C++ path-length objective and a single goal state (the
first heading the vehicle may stand in at the goal); their paths are then scored for
energy like every other. The summary marks them ``objective = path-length (proxy)``.

One concept per module: :mod:`~ompl_field.benchmark.registry` (planner names, the
factory), :mod:`~ompl_field.benchmark.results` (:class:`BenchResult`, summary, table),
:mod:`~ompl_field.benchmark.plots`, :mod:`~ompl_field.benchmark.scoring`,
:mod:`~ompl_field.benchmark.proxy` (the PRM proxy experiment),
:mod:`~ompl_field.benchmark.runner` (:func:`run_benchmark`, :func:`seed_ompl`) and
:mod:`~ompl_field.benchmark.sqlite` (the log and the database); campaigns of many problems on a
Dask cluster are :mod:`~ompl_field.benchmark.campaign` (:func:`run_campaign`). Import the names below
from ``ompl_field.benchmark``.
"""

from __future__ import annotations

import importlib as _importlib
from typing import TYPE_CHECKING, Any

#: public name -> the submodule that defines it; imported on first use (PEP 562), so that
#: ``ompl-field plan`` (which needs only the registry's planner names) loads no runner,
#: database, plotting or campaign code
_LAZY = {
    "plot_paths": ".plots", "PROXY_OBJECTIVE": ".proxy",
    "ALIASES": ".registry", "DEFAULT_PLANNERS": ".registry", "FIELD_PLANNERS": ".registry",
    "OMPL_PLANNERS": ".registry", "PLAN_PLANNERS": ".registry", "PROXY_PLANNERS": ".registry",
    "canonical_planner": ".registry", "check_planners": ".registry", "planner_names": ".registry",
    "planner_rows": ".registry", "BenchResult": ".results", "check_run": ".runner", "run_benchmark": ".runner",
    "seed_ompl": ".runner", "DB_COLUMNS": ".sqlite", "save_log": ".sqlite", "to_sqlite": ".sqlite",
    "run_campaign": ".campaign",
}
_SUBMODULES = ("campaign", "plots", "proxy", "registry", "results", "runner", "scoring", "sqlite")

__all__ = ["OMPL_PLANNERS", "FIELD_PLANNERS", "PROXY_PLANNERS", "DEFAULT_PLANNERS", "PLAN_PLANNERS", "ALIASES",
           "canonical_planner", "planner_rows", "planner_names",
           "check_planners", "check_run", "run_benchmark", "BenchResult", "seed_ompl",
           "plot_paths", "save_log", "to_sqlite", "DB_COLUMNS", "PROXY_OBJECTIVE", "run_campaign"]


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        return _importlib.import_module(f".{name}", __name__)
    where = _LAZY.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(_importlib.import_module(where, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # what the lazy names are, for type checkers and IDEs
    from .campaign import run_campaign
    from .plots import plot_paths
    from .proxy import PROXY_OBJECTIVE
    from .registry import (ALIASES, DEFAULT_PLANNERS, FIELD_PLANNERS, OMPL_PLANNERS, PLAN_PLANNERS,
                           PROXY_PLANNERS, canonical_planner, check_planners, planner_names, planner_rows)
    from .results import BenchResult
    from .runner import check_run, run_benchmark, seed_ompl
    from .sqlite import DB_COLUMNS, save_log, to_sqlite
