"""Planner names: every planner a study can run (ompl-field's and the geometric planners
the ompl wheel binds), their aliases, and the canonical name of any spelling of one."""

from __future__ import annotations

from typing import Sequence

import ompl.base as ob
import ompl.geometric as og

from ..errors import FieldError
from ..planner import PAPER_BASELINES

__all__ = ["OMPL_PLANNERS", "FIELD_PLANNERS", "ALIASES", "planner_names", "canonical_planner"]

#: Every geometric planner the ompl wheel binds, by class name.
OMPL_PLANNERS = {n: getattr(og, n) for n in sorted(dir(og))
                 if isinstance(getattr(og, n), type) and issubclass(getattr(og, n), ob.Planner)}
#: ompl-field's planners: EnergyAStar and the paper's configurations (PAPER_BASELINES, Fig. 9, Table 4).
FIELD_PLANNERS = ("EnergyAStar",) + tuple(n for n in PAPER_BASELINES if n != "energy-astar")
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
