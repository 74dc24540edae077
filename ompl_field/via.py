"""Routes through via points: legs planned in order and joined, the turn at each via point
kept within the vehicle's turning model.

Each leg is EnergyAStar's lattice search (:func:`ompl_field.search.field_search`) from one
point to the next. The first leg leaves the start in any heading the vehicle may stand in;
every later leg's first move is limited to what the turning model allows after the heading
the previous leg arrived in: on the paper's single-bend ring rule the turn table's row of
that heading (``allowed[h]``); under the run counters (where bends must be kept apart,
:mod:`ompl_field.run_counters`) the counter lattice's row of the labelled move the route
so far arrived in (so the straight run before the via point counts towards the next bend);
on the bend primitives (fine cells) a single step straight on in it, after which the
primitives' own rule goes on (a bend needs a run behind it, which the arriving leg ends
with or a later step gives). So the joined route is one the lattice
search could itself drive through the via points, with no turn at a via point that the
vehicle cannot make; each leg is the optimum given the heading the previous leg arrived in
(legs are planned one after the other, not jointly, so the whole may cost more than the
best route through the same points). Legs are not refined: a refinement could move a route
off its via points.
"""

from __future__ import annotations

from typing import Optional, Sequence, Union

import numpy as np

from .errors import NoRouteError
from .move_sets import PAPER_MOVES
from .physics import Physics
from .problem import check_point
from .route import Route
from .search import field_search
from .search_sources import turning_moves
from .terrain import FieldModel
from .vehicles import Vehicle, vehicle as get_vehicle

__all__ = ["plan_via"]


def plan_via(field: FieldModel, vehicle: Union[str, Vehicle], points: Sequence[tuple[float, float]], *,
             objective: str = "energy", moves: int = PAPER_MOVES, turning: bool = True, path_width: float = 6.0,
             names: Optional[Sequence[str]] = None) -> Route:
    """The route from ``points[0]`` through each of ``points[1:-1]`` in order to
    ``points[-1]`` (working CRS; see the module docstring), as one :class:`Route` through
    the cells' centres; ``extra["legs_energy_j"]`` the legs' lattice costs. ``names``
    name the points in errors. :class:`ompl_field.NoRouteError` when a leg has none."""
    veh = get_vehicle(vehicle)
    if len(points) < 2:
        raise ValueError("a route needs at least two points")
    labels = list(names) if names is not None else [f"point {i}" for i in range(len(points))]
    cells = [check_point(field, (float(x), float(y)), labels[i]) for i, (x, y) in enumerate(points)]
    phys = Physics(field, veh)
    tm = turning_moves(phys, moves, turning, None, path_width)
    primitives = bool(tm.runs)
    table = tm.allowed
    rows: list[int] = []
    cols: list[int] = []
    heads: list[int] = []
    first: Optional[np.ndarray] = None
    legs: list[float] = []
    for i in range(len(cells) - 1):
        res = field_search(phys, cells[i], [cells[i + 1]], objective=objective, turning=turning, moves=moves,
                           path_width=path_width, first_moves=first)
        if res.paths[0] is None or not np.isfinite(res.costs[0]):
            how = (" leaving it in a heading the turning model allows after the arrival" if first is not None else "")
            raise NoRouteError(f"no route for vehicle {veh.name} from {labels[i]} to {labels[i + 1]}{how}")
        r, c, h = (np.asarray(a) for a in res.paths[0])
        skip = 0 if i == 0 else 1  # the via point is the previous leg's last cell
        rows += [int(v) for v in r[skip:]]
        cols += [int(v) for v in c[skip:]]
        heads += [int(v) for v in h[skip:]]
        legs.append(float(res.costs[0]))
        last = int(h[-1])
        if not turning or len(r) < 2:
            first = None
        elif primitives:  # a single step straight on in the arrival heading (of the move set's headings)
            first = np.zeros(moves, dtype=np.bool_)
            first[last] = True
        elif tm.labels is not None:  # the run counters: the labelled move the route so far arrived in
            labelled = tm.labels.from_single((np.array(rows), np.array(cols), np.array(heads)))
            if labelled is None:  # pragma: no cover - each leg continues the automaton
                raise NoRouteError(f"the route to {labels[i + 1]} is not one of the run-counter lattice's")
            first = np.ascontiguousarray(tm.labels.turn_table[int(labelled[2][-1])], dtype=np.bool_)
        else:
            assert table is not None
            first = np.ascontiguousarray(table[last], dtype=np.bool_)
    xs, ys = field.cell_to_world(np.array(rows), np.array(cols))
    route = Route.from_points(phys, np.atleast_1d(xs), np.atleast_1d(ys), planner="EnergyAStar-via",
                              objective=objective)
    route.extra["legs_energy_j"] = legs
    return route
