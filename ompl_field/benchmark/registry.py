"""The planner registry: every planner a study can run, by name (ompl-field's and the
geometric planners the ompl wheel binds), the defaults, the planners that run in the PRM
proxy experiment (:mod:`ompl_field.benchmark.proxy`), and the factory that makes one."""

from __future__ import annotations

from typing import Sequence, Union

import ompl.base as ob
import ompl.geometric as og

from ..errors import FieldError
from ..planner import PAPER_BASELINES, EnergyAStar

__all__ = ["OMPL_PLANNERS", "FIELD_PLANNERS", "PROXY_PLANNERS", "DEFAULT_PLANNERS", "planner_names",
           "check_planners", "make_planner"]

#: Every geometric planner the ompl wheel binds, by class name.
OMPL_PLANNERS = {n: getattr(og, n) for n in sorted(dir(og))
                 if isinstance(getattr(og, n), type) and issubclass(getattr(og, n), ob.Planner)}
#: ompl-field's planners: EnergyAStar and the paper's configurations (PAPER_BASELINES, Fig. 9, Table 4).
FIELD_PLANNERS = ("EnergyAStar",) + tuple(n for n in PAPER_BASELINES if n != "energy-astar")
#: Planners that run in the proxy experiment (see :mod:`ompl_field.benchmark.proxy`), with the reason.
PROXY_PLANNERS = {n: "PRM's solution thread deadlocks with Python objectives on the ompl 2.0.1 wheel; "
                     "planned with OMPL's path-length objective and scored for energy afterwards"
                  for n in ("PRM", "PRMstar") if n in OMPL_PLANNERS}
DEFAULT_PLANNERS = ("EnergyAStar", "RRTstar", "InformedRRTstar", "BITstar", "FMT", "PRMstar")


def planner_names() -> list:
    return list(FIELD_PLANNERS) + list(OMPL_PLANNERS)


def check_planners(names: Union[str, Sequence[str]]) -> list:
    """Validated, de-duplicated planner names (a comma-separated string or a list)."""
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",") if n.strip()]
    names = list(dict.fromkeys(names))
    if not names:
        raise FieldError("no planners given; choose from " + ", ".join(planner_names()))
    bad = [n for n in names if n not in planner_names()]
    if bad:
        raise FieldError(f"unknown planner{'s' if len(bad) > 1 else ''} {', '.join(map(repr, bad))}; "
                         f"valid: {', '.join(planner_names())}")
    return names


def make_planner(name: str, si: ob.SpaceInformation) -> ob.Planner:
    # ompl-field's planners build their lattice inside every timed run (no caches), as
    # OMPL's planners build their roadmaps and trees
    if name == "EnergyAStar":
        return EnergyAStar(si, reuse_lattice=False)
    if name in PAPER_BASELINES:
        return EnergyAStar.baseline(si, name, reuse_lattice=False)
    return OMPL_PLANNERS[name](si)
