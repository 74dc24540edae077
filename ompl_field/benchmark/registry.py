"""The planner registry: every planner a study can run, by name (ompl-field's and the
geometric planners the ompl wheel binds), the defaults, the planners that run in the PRM
proxy experiment (:mod:`ompl_field.benchmark.proxy`), and the factory that makes one."""

from __future__ import annotations

from typing import Optional, Sequence, Union

import ompl.base as ob
import ompl.geometric as og

from ..errors import FieldError
from ..planner import PAPER_BASELINES, EnergyAStar

__all__ = ["OMPL_PLANNERS", "FIELD_PLANNERS", "PROXY_PLANNERS", "DEFAULT_PLANNERS", "PLAN_PLANNERS", "ALIASES",
           "planner_names", "canonical_planner", "planner_rows", "check_planners", "make_planner"]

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


#: The planners ``plan`` (and ``demo``) run: the lattice planners, which return the optimum
#: of their objective on the lattice; ``bench`` runs every planner of :func:`planner_names`.
PLAN_PLANNERS = FIELD_PLANNERS
#: Other names of a planner, accepted by every command: ``energy-astar`` (the name of
#: EnergyAStar's configuration in PAPER_BASELINES); any name in any letter case is accepted too.
ALIASES = {"energy-astar": "EnergyAStar"}


def planner_names() -> list:
    """Every planner's canonical name: ompl-field's, then the ompl wheel's."""
    return list(FIELD_PLANNERS) + list(OMPL_PLANNERS)


def canonical_planner(name: str, valid: Sequence[str] = (), what: str = "planner") -> str:
    """The canonical name of planner ``name`` (an alias, any letter case); FieldError listing
    the valid names when it is none of ``valid`` (default: every planner)."""
    valid = list(valid) or planner_names()
    by_key = {n.lower(): n for n in planner_names()}
    by_key.update({a.lower(): n for a, n in ALIASES.items()})
    n = by_key.get(str(name).strip().lower())
    if n is None or n not in valid:
        raise FieldError(f"{what} must be one of {', '.join(valid)} (or an alias: "
                         f"{', '.join(f'{a}={n}' for a, n in ALIASES.items())}), got {name!r}")
    return n


def planner_rows() -> list:
    """What ``ompl-field planners`` lists: name, aliases, source, the commands that run it, note."""
    rows = []
    for n in planner_names():
        rows.append({"name": n, "aliases": [a for a, c in ALIASES.items() if c == n],
                     "source": "ompl-field" if n in FIELD_PLANNERS else "ompl",
                     "commands": ["plan", "bench"] if n in PLAN_PLANNERS else ["bench"],
                     "note": PROXY_PLANNERS.get(n, "")})
    return rows


def check_planners(names: Union[str, Sequence[str]]) -> list:
    """Validated, de-duplicated planner names (a comma-separated string or a list)."""
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",") if n.strip()]
    names = list(dict.fromkeys(names))
    if not names:
        raise FieldError("no planners given; choose from " + ", ".join(planner_names()))
    canon: list[Optional[str]] = []
    for n in names:
        try:
            canon.append(canonical_planner(n))
        except FieldError:
            canon.append(None)
    bad = [n for n, c in zip(names, canon) if c is None]
    if bad:
        raise FieldError(f"unknown planner{'s' if len(bad) > 1 else ''} {', '.join(map(repr, bad))}; "
                         f"valid: {', '.join(planner_names())}")
    return list(dict.fromkeys(canon))


def make_planner(name: str, si: ob.SpaceInformation) -> ob.Planner:
    # ompl-field's planners build their lattice inside every timed run (no caches), as
    # OMPL's planners build their roadmaps and trees
    if name == "EnergyAStar":
        return EnergyAStar(si, reuse_lattice=False)
    if name in PAPER_BASELINES:
        return EnergyAStar.baseline(si, name, reuse_lattice=False)
    return OMPL_PLANNERS[name](si)
