"""EnergyAStar's settings: one frozen record, validated where it is made, the paper's
configurations as such records, and the OMPL parameters the settings are declared as.

:class:`PlannerSettings` holds what :class:`ompl_field.EnergyAStar` takes besides its space
information; an invalid combination is a FieldError naming the parameter and the value
when the record is made (also by :meth:`PlannerSettings.replace`). :func:`declare_params`
declares the settings as a planner's parameters (:class:`ompl_field.params.ParamSet`), the
names ``planner.params()`` lists and sets and a Benchmark log records.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Optional, Union

from ._paper_search import BENDS
from .errors import FieldError
from .objective_kinds import OBJECTIVES, objective_kind
from .params import Param, ParamSet, Value
from .refine import METHODS
from .move_sets import MOVE_SET_SIZES, PAPER_MOVES, check_moves

__all__ = ["PlannerSettings", "PAPER_BASELINES", "SEARCHES", "COSTS", "HEURISTICS", "declare_params",
           "as_settings"]

#: Searches EnergyAStar can run: ``heading`` (ours, :func:`ompl_field.search.lattice_search`
#: over (cell, arrival heading)) and ``cell`` (the paper's, :func:`ompl_field._paper_search.paper_search`).
SEARCHES = ("heading", "cell")

#: Where the heading search takes its move costs (:func:`ompl_field.search.field_search`):
#: computed in the kernel from the field (``field``) or a stored lattice (``lattice``).
COSTS = ("field", "lattice")

#: The heuristics of each search: eq. 3's ``distance`` only in the paper's cell search.
HEURISTICS = {"heading": ("admissible", "paper"), "cell": ("admissible", "paper", "distance")}


@dataclass(frozen=True)
class PlannerSettings:
    """What EnergyAStar searches and how (the parameters are described on
    :class:`ompl_field.EnergyAStar`). ``objective`` None: the setup's objective."""

    objective: Optional[str] = None
    heuristic: str = "admissible"
    turning: bool = True
    constraints: bool = True
    search: str = "heading"
    bend: str = "cell"
    costs: str = "field"
    moves: int = 8
    relax: bool = True
    reuse_lattice: bool = True
    chunk: int = 100_000
    refine: bool = False
    refine_time: float = 1.0
    refine_method: str = "numpy"

    def __post_init__(self) -> None:
        check_moves(self.moves, FieldError)
        if self.moves != PAPER_MOVES and self.search == "cell":
            raise FieldError("the paper's cell search (search='cell') runs on the 8 paper moves only")
        if self.search not in SEARCHES:
            raise FieldError(f"search must be one of {', '.join(SEARCHES)}, got {self.search!r}")
        if self.costs not in COSTS:
            raise FieldError(f"costs must be one of {', '.join(COSTS)}, got {self.costs!r}")
        if self.bend not in BENDS:
            raise FieldError(f"bend must be one of {', '.join(BENDS)}, got {self.bend!r}")
        heuristics = HEURISTICS[self.search]
        if self.heuristic not in heuristics:
            raise FieldError(f"heuristic must be one of {', '.join(map(repr, heuristics))} with "
                             f"search={self.search!r}, got {self.heuristic!r}")
        if self.objective is not None and self.objective not in OBJECTIVES:
            raise FieldError(f"objective must be one of {', '.join(OBJECTIVES)}, got {self.objective!r}")
        if (self.heuristic == "distance" and self.objective is not None
                and objective_kind(self.objective).unit != "m"):
            raise FieldError(f"heuristic 'distance' (eq. 3, metres) needs the planar or surface objective, "
                             f"got {self.objective!r}")
        if isinstance(self.chunk, bool) or not (isinstance(self.chunk, int) and self.chunk > 0):
            raise FieldError(f"chunk must be a positive integer, got {self.chunk!r}")
        if self.refine_method not in METHODS:
            raise FieldError(f"refine_method must be one of {', '.join(METHODS)}, got {self.refine_method!r}")
        rt = self.refine_time
        if isinstance(rt, bool) or not (isinstance(rt, (int, float)) and rt >= 0 and not math.isnan(rt)):
            raise FieldError(f"refine_time must be a non-negative number of seconds, got {rt!r}")
        for name in ("turning", "constraints", "relax", "reuse_lattice", "refine"):
            object.__setattr__(self, name, bool(getattr(self, name)))
        object.__setattr__(self, "moves", int(self.moves))
        object.__setattr__(self, "refine_time", float(rt))

    def replace(self, **changes: Any) -> PlannerSettings:
        """A copy with ``changes``, validated as a new record is."""
        unknown = sorted(set(changes) - {f.name for f in dataclasses.fields(self)})
        if unknown:
            raise FieldError(f"EnergyAStar has no setting {unknown[0]!r}; settings: "
                             f"{', '.join(f.name for f in dataclasses.fields(self))}")
        return dataclasses.replace(self, **changes)

    def options(self) -> dict[str, Any]:
        """The settings as EnergyAStar keyword arguments."""
        return dataclasses.asdict(self)


def as_settings(cfg: Union[PlannerSettings, Mapping[str, Any], None], **changes: Any) -> PlannerSettings:
    """``cfg`` (settings, a mapping of EnergyAStar keyword arguments, or None: the defaults)
    with ``changes``, as validated settings."""
    base = cfg if isinstance(cfg, PlannerSettings) else PlannerSettings().replace(**dict(cfg or {}))
    return base.replace(**changes) if changes else base


#: The paper's experiments as named configurations of EnergyAStar, and ours: traditional
#: A* in the plane (eq. 1-3, Fig. 9a) and in the 3-D model (Fig. 10a, Table 4a), the
#: improved A* without terrain (Fig. 9b), without landcover (Fig. 10b, Table 4b) and
#: complete (Fig. 9c, 10c, Table 4c). These are the paper's cell search as written
#: (``search="cell"``, :mod:`ompl_field._paper_search`: one G and one parent per cell, the
#: bend checked against the parent, eq. 5's heuristic ``H = Cost * D``; traditional A*:
#: ``H = D``, eq. 3, no turning rule). ``paper-astar-heading`` is eq. 5 on our (cell,
#: heading) lattice, a stronger cousin of the paper's search; ``energy-astar`` is ours
#: (admissible heuristic, optimal). ``constraints=False`` avoids only impassable cells (no
#: slope limits).
PAPER_BASELINES: dict[str, PlannerSettings] = {
    "traditional-astar": PlannerSettings(objective="planar", heuristic="distance", turning=False,
                                         constraints=False, search="cell"),
    "traditional-astar-3d": PlannerSettings(objective="surface", heuristic="distance", turning=False,
                                            constraints=False, search="cell"),
    "paper-astar-no-terrain": PlannerSettings(objective="energy-no-terrain", heuristic="paper", search="cell"),
    "paper-astar-no-landcover": PlannerSettings(objective="energy-no-landcover", heuristic="paper",
                                                search="cell"),
    "paper-astar": PlannerSettings(objective="energy", heuristic="paper", search="cell"),
    "paper-astar-heading": PlannerSettings(objective="energy", heuristic="paper"),
    "energy-astar": PlannerSettings(objective="energy"),
}


def _choices(values: tuple[Any, ...]) -> str:
    return ",".join(map(str, values))


def declare_params(owner: str, get: Callable[[], PlannerSettings],
                   put: Callable[[PlannerSettings], None]) -> ParamSet:
    """The settings as a planner's OMPL parameters: ``get`` reads the planner's settings,
    ``put`` gives it new ones (validated). Each setting is one parameter of its name and
    type, except ``refine`` and ``refine_time``, declared together as ``refine``: seconds
    of continuous refinement after the search, 0 for none (the parameter a configuration
    ``EnergyAStar[refine=0.25]`` sets)."""
    ps = ParamSet(owner)

    def field(name: str) -> tuple[Callable[[], Value], Callable[[Value], None]]:
        return (lambda: getattr(get(), name)), (lambda v: put(get().replace(**{name: v})))

    def refine_get() -> Value:
        s = get()
        return s.refine_time if s.refine else 0.0

    def refine_set(v: Value) -> None:
        t = float(v)
        if not (t >= 0 and not math.isnan(t)):
            raise FieldError(f"parameter refine must be a non-negative number of seconds, got {v!r}")
        put(get().replace(refine=t > 0, refine_time=t if t > 0 else get().refine_time))

    ps.declare(Param("refine", "float", refine_get, refine_set, "0.:0.25:10.",
                     "seconds of continuous refinement after the search (0: none)"))
    rows: list[tuple[str, Any, str, str]] = [
        ("objective", "str", _choices(OBJECTIVES), "the objective the search minimises"),
        ("heuristic", "str", _choices(HEURISTICS["cell"]), "the search's heuristic"),
        ("turning", "bool", "0,1", "apply the vehicle's turning rule"),
        ("constraints", "bool", "0,1", "apply the slope limits"),
        ("search", "str", _choices(SEARCHES), "the search: over (cell, heading) or the paper's over cells"),
        ("bend", "str", _choices(BENDS), "what a forbidden bend blocks in the cell search"),
        ("costs", "str", _choices(COSTS), "where move costs come from"),
        ("moves", "int", _choices(MOVE_SET_SIZES), "move set of the heading search"),
        ("relax", "bool", "0,1", "solve the relaxation without headings first"),
        ("reuse_lattice", "bool", "0,1", "take stored move costs from the shared caches"),
        ("chunk", "int", "1:100000:10000000", "expansions between termination-condition checks"),
        ("refine_method", "str", _choices(METHODS), "the refinement's method"),
    ]
    for name, kind, suggestion, doc in rows:
        g, s = field(name)
        ps.declare(Param(name, kind, g, s, suggestion, doc))
    return ps
