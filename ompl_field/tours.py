"""Multi-target tours (the paper's section 2.4): leg matrix, visiting order, tour result.

Leg energies come from one multi-goal lattice search per source
(:func:`ompl_field.search.field_search`: Dijkstra over (cell, heading) with the
vehicle's constraints, stopped when every target is settled),
run on a pool of threads of this process by default (the compiled search releases the
GIL, and the legs share one stored lattice) or through any executor with ``submit``
(``concurrent.futures`` pools, a Dask ``distributed.Client``).
"""

from __future__ import annotations

import logging
import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field as dc_field
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np

from .errors import NoRouteError, TourError
from .memory import tour_searches_that_fit
from .physics import Physics
from .points_files import GEOJSON_CRS, read_points_crs, read_targets, read_targets_crs
from .problem import check_point
from .progress import TerminalBar, get_reporter, report, reporting
from .route import Route
from .search import field_search
from .terrain import FieldModel
from .tsp import EXACT_MAX, SOLVERS, held_karp, order_cost, pso
from .vehicles import Vehicle, vehicle as get_vehicle

__all__ = ["LegMatrix", "Tour", "leg_matrix", "plan_tour", "check_target_count", "MAX_TOUR_TARGETS", "read_targets",
           "read_targets_crs", "GEOJSON_CRS", "SOLVERS", "EXACT_MAX"]

log = logging.getLogger("ompl_field")


#: Most targets a tour takes: ``n`` targets cost ``n`` leg searches over the field, keep
#: ``n * (n - 1)`` leg paths, and an order by the swarm is searched from every free start.
MAX_TOUR_TARGETS = 50


def check_target_count(n: int, where: str = "") -> None:
    """TourError (its message led by ``where``) for more than :data:`MAX_TOUR_TARGETS`
    targets, with the work they would take."""
    if n > MAX_TOUR_TARGETS:
        raise TourError(f"{where + ': ' if where else ''}{n} targets would take {n} leg searches over the field "
                        f"and {n * (n - 1)} legs; a tour takes at most {MAX_TOUR_TARGETS} targets (split it into "
                        "smaller tours)")


def _legs_from(field: FieldModel, veh: Vehicle, cells: list[tuple[int, int]], src: int, objective: str,
               path_width: float) -> tuple[int, np.ndarray, list]:
    """Costs and cell paths from target ``src`` to every other target (one search)."""
    goals = [cells[j] for j in range(len(cells)) if j != src]
    res = field_search(Physics(field, veh), cells[src], goals, objective=objective, path_width=path_width,
                       heuristic="none", costs=leg_costs(field))
    return src, res.costs, res.paths


def leg_costs(field: FieldModel) -> str:
    """Where the leg searches take their move costs: every target runs a search over the
    same field, so the stored lattice (built once, shared through
    :func:`ompl_field.physics.lattice_cache_info`'s cache) pays while it fits in that
    cache (:data:`ompl_field.physics.LATTICE_CACHE_BYTES`); a larger grid computes them
    in the kernel (``"field"``)."""
    from .physics import LATTICE_CACHE_BYTES

    rows, cols = field.shape
    return "lattice" if rows * cols * 64 <= LATTICE_CACHE_BYTES else "field"


@dataclass
class LegMatrix:
    names: list
    points: dict
    costs: np.ndarray           # [from, to], J; inf = unreachable
    paths: dict                 # (i, j) -> (rows, cols, headings)

    def unreachable(self) -> list:
        return [(self.names[i], self.names[j]) for i in range(len(self.names)) for j in range(len(self.names))
                if i != j and not np.isfinite(self.costs[i, j])]


def leg_matrix(field: FieldModel, vehicle: Union[str, Vehicle], targets: dict, executor: Any = None,
               objective: str = "energy", path_width: float = 6.0, progress: bool = False) -> LegMatrix:
    """Pairwise leg costs (asymmetric) by one multi-goal search per source target.

    Each finished source is reported as stage ``"legs"`` through
    :func:`ompl_field.progress.report`; ``progress=True`` shows those reports as a bar on
    stderr when no reporter is installed."""
    veh = get_vehicle(vehicle)
    names = list(targets)
    check_target_count(len(names))
    cells = [check_point(field, targets[n], f"target {n}") for n in names]
    k = len(names)
    C = np.full((k, k), np.inf)
    np.fill_diagonal(C, 0.0)
    paths: dict = {}
    if progress and get_reporter() is None:  # a bar of its own; the command line installs one itself
        with reporting(TerminalBar(delay=0.0)):
            return leg_matrix(field, veh, targets, executor, objective, path_width)
    done = 0

    def take(result: tuple[int, np.ndarray, list]) -> None:
        nonlocal done
        src, costs, ps = result
        others = [j for j in range(k) if j != src]
        for j, cst, p in zip(others, costs, ps):
            C[src, j] = cst
            if p is not None:
                paths[(src, j)] = p
        done += 1
        report("legs", done, k)

    report("legs", 0, k)
    if executor is None:
        threads = tour_searches_that_fit(*field.shape, field.cell_size, field.name, min(k, os.cpu_count() or 1),
                                         leg_costs(field) == "lattice")
        if leg_costs(field) == "lattice":
            Physics(field, veh).lattice(objective, True)  # built once, before the threads share it
        if threads > 1:
            with ThreadPoolExecutor(threads) as pool:
                for r in pool.map(lambda i: _legs_from(field, veh, cells, i, objective, path_width), range(k)):
                    take(r)
        else:
            for i in range(k):
                take(_legs_from(field, veh, cells, i, objective, path_width))
    else:
        futs = [executor.submit(_legs_from, field, veh, cells, i, objective, path_width) for i in range(k)]
        for f in futs:
            take(f.result())
    return LegMatrix(names, dict(targets), C, paths)


@dataclass
class Tour:
    order: list
    energy_j: float
    legs: list                  # [{"from", "to", "energy_j", "route": Route}]
    solver: str
    optimum_j: Optional[float]
    matrix: LegMatrix
    vehicle: str
    field: Any = dc_field(repr=False, default=None)
    #: the order's cost over the lattice legs (what the order is optimised on; the gap compares it)
    lattice_energy_j: Optional[float] = None

    @property
    def gap(self) -> Optional[float]:
        """Relative gap of the order's lattice cost to the optimum over the lattice legs (0 =
        optimal), None when the optimum is unknown."""
        if self.optimum_j is None:
            return None
        e = self.energy_j if self.lattice_energy_j is None else self.lattice_energy_j
        return (e - self.optimum_j) / self.optimum_j if self.optimum_j > 0 else 0.0

    @property
    def gap_text(self) -> str:
        return "unknown" if self.gap is None else f"{100 * self.gap:.2f}%"

    @property
    def stops(self) -> list:
        """The targets in the order the legs visit them: :attr:`order`, and for a closed
        tour its start again at the end (the return leg)."""
        return [leg["from"] for leg in self.legs] + [self.legs[-1]["to"]] if self.legs else list(self.order)

    def summary(self) -> dict:
        """The tour's figures; ``order`` is :attr:`stops` (a closed tour's return included)."""
        return {"vehicle": self.vehicle, "order": self.stops, "energy_j": self.energy_j,
                "lattice_energy_j": self.lattice_energy_j, "solver": self.solver,
                "optimum_j": self.optimum_j, "gap": self.gap,
                "legs": [{k: v for k, v in leg.items() if k != "route"} | {
                    "length_m": leg["route"].length_m, "elevation_gain_m": leg["route"].elevation_gain_m,
                    "elevation_loss_m": leg["route"].elevation_loss_m,
                    "slope_violations": leg["route"].slope_violations}
                         for leg in self.legs]}

    def write(self, geojson: Union[str, Path]) -> list:
        """GeoJSON (one LineString per leg, one Point per target with its visit order),
        CSV, GPX, map and elevation profile beside it, all replaced or none; returns the
        paths."""
        from .export import write_route_set

        named = [(f"{leg['from']}->{leg['to']}", leg["route"]) for leg in self.legs]
        points: dict[str, tuple[float, float]] = {}  # the targets where the legs start and end (cell centres)
        for leg in self.legs:
            r = leg["route"]
            points.setdefault(leg["from"], (float(r.xs[0]), float(r.ys[0])))
            points.setdefault(leg["to"], (float(r.xs[-1]), float(r.ys[-1])))
        return write_route_set(self.field, named, geojson, title=f"tour {' -> '.join(self.stops)}", points=points,
                               total_energy=True, stops=self.stops)


def plan_tour(field: FieldModel, vehicle: Union[str, Vehicle], targets: dict, start: Optional[str] = None,
              end: Optional[str] = None, closed: bool = False, solver: str = "auto", seed: int = 0,
              executor: Any = None, progress: bool = False, crs: Any = None, refine: bool = True,
              refine_time: Optional[float] = None) -> Tour:
    """Least-energy visiting order of ``targets`` (name -> (x, y)) and its legs.

    Targets are map coordinates of the field's CRS; each snaps to the centre of its cell
    (OutOfBoundsError / ImpassablePointError as for :func:`ompl_field.make_setup`). Every
    leg is the optimal lattice route between two targets' cells under the vehicle's slope
    limits and turning rule, found by one multi-goal search per source target (through
    ``executor`` when given: anything with ``submit``, e.g. a ``concurrent.futures`` pool
    or a Dask ``distributed.Client``; by default a pool of one thread per core: the
    compiled search releases the GIL). Each leg starts afresh: its first move may leave in
    any heading the vehicle may stand in at its target (it is not turn-checked against
    the previous leg's arrival), as for a single route.

    ``start``/``end`` fix the first/last target of an open path (the paper: C and E);
    ``closed=True`` returns to the start. ``solver``: ``exact`` (Held-Karp), ``pso``
    (the paper's swarm plus polish, seeded by ``seed``) or ``auto`` (exact up to
    :data:`EXACT_MAX` targets). Raises TourError for bad arguments and NoRouteError when
    some target cannot be reached or left. ``crs``: the CRS of the targets' coordinates
    (e.g. ``"EPSG:4326"``, or the second value :func:`read_targets_crs` returns); default
    the field's working CRS ``field.crs``.

    ``refine`` (default): each leg of the order is then planned as ``plan`` plans a route
    between its two targets (EnergyAStar, refined in continuous space for ``refine_time``
    seconds, default ``plan``'s :data:`ompl_field.planner.PLAN_REFINE_TIME`), so
    a leg costs what ``plan`` gives between the same points; the legs join at the targets'
    cell centres. The order is chosen on the lattice legs' costs.

    Returns a :class:`Tour`: ``order`` (target names), ``energy_j`` (joules, the sum of
    the legs' energies), ``lattice_energy_j`` (the sum of their lattice optima), ``legs``
    (``from``, ``to``, ``energy_j``, ``lattice_energy_j``, ``route``: a
    :class:`ompl_field.Route`), ``solver`` and ``gap`` of the order's lattice cost to the
    optimum over the lattice legs (0 = optimal; None when the optimum is unknown).

    >>> import ompl_field as of
    >>> field = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
    >>> targets = {"A": (40.0, 40.0), "B": (320.0, 40.0), "C": (320.0, 320.0), "D": (40.0, 320.0)}
    >>> tour = of.plan_tour(field, "medium", targets, start="A")
    >>> tour.order, tour.solver, tour.gap_text
    (['A', 'B', 'C', 'D'], 'exact', '0.00%')
    >>> [f"{leg['from']}->{leg['to']} {leg['energy_j'] / 1e6:.2f} MJ" for leg in tour.legs]     # refined
    ['A->B 5.13 MJ', 'B->C 5.59 MJ', 'C->D 0.41 MJ']
    >>> [f"{leg['lattice_energy_j'] / 1e6:.2f} MJ" for leg in tour.legs]   # their lattice optima
    ['5.90 MJ', '6.82 MJ', '0.70 MJ']
    >>> float(tour.legs[0]["route"].xs[0]), float(tour.legs[0]["route"].ys[0])   # A's cell centre
    (45.0, 45.0)
    """
    veh = get_vehicle(vehicle)
    if not isinstance(targets, dict):
        raise TourError("targets must be a mapping of name to (x, y)")
    if len(targets) < 2:
        raise TourError(f"a tour needs at least two targets, got {len(targets)}")
    check_target_count(len(targets))
    names = list(targets)
    for role, n in (("start", start), ("end", end)):
        if n is not None and n not in targets:
            raise TourError(f"{role} {n!r} is not a target (targets: {', '.join(names)})")
    if closed and end is not None:
        raise TourError("a closed tour returns to its start: give no end")
    if start is not None and start == end:
        raise TourError(f"start and end are both {start!r}: use closed=True for a round trip")
    if solver not in SOLVERS:
        raise TourError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
    if crs is not None:
        from .problem import place_point

        targets = {n: place_point(field, xy, f"target {n}", crs) for n, xy in targets.items()}
    M = leg_matrix(field, veh, targets, executor=executor, progress=progress)
    for i, n in enumerate(names):
        if not np.isfinite(np.delete(M.costs[:, i], i)).any():
            raise NoRouteError(f"target {n} cannot be reached from any other target by vehicle {veh.name}")
        if not np.isfinite(np.delete(M.costs[i], i)).any():
            raise NoRouteError(f"target {n} cannot be left towards any other target by vehicle {veh.name}")
    s = names.index(start) if start is not None else (0 if closed else None)
    e = names.index(end) if end is not None else None
    k = len(names)
    optimum = None
    if solver == "exact" or (solver == "auto" and k <= EXACT_MAX):
        order, cost = held_karp(M.costs, s, e, closed)
        optimum = cost
        used = "exact"
    else:
        if s is None:
            # free start: try the swarm from every start and keep the best
            best: tuple[Optional[list[int]], float] = (None, math.inf)
            for s0 in range(k):
                if s0 == e:
                    continue
                cand = pso(M.costs, s0, e, closed, seed=seed)
                if cand[1] < best[1]:
                    best = cand
            order, cost = best
        else:
            order, cost = pso(M.costs, s, e, closed, seed=seed)
        used = "pso"
        if k <= EXACT_MAX:
            optimum = held_karp(M.costs, s, e, closed)[1]
    if order is None or not np.isfinite(cost):
        bad = ", ".join(f"{a}->{b}" for a, b in M.unreachable())
        raise NoRouteError(f"no tour for vehicle {veh.name}: unreachable legs {bad}")
    seq = order + ([order[0]] if closed else [])
    phys = Physics(field, veh)
    legs = []
    for a, b in zip(seq[:-1], seq[1:]):
        if refine:
            r = _refined_leg(field, veh, M.points[names[a]], M.points[names[b]], refine_time)
        else:
            rows, cols, _ = M.paths[(a, b)]
            xs, ys = field.cell_to_world(rows, cols)
            r = Route.from_points(phys, xs, ys, planner="EnergyAStar-multigoal", objective="energy")
        legs.append({"from": names[a], "to": names[b], "energy_j": float(r.energy_j) if refine else
                     float(M.costs[a, b]), "lattice_energy_j": float(M.costs[a, b]), "route": r})
    lattice = float(order_cost(M.costs, order, closed))
    return Tour([names[i] for i in order], float(sum(leg["energy_j"] for leg in legs)), legs, used, optimum, M,
                veh.name, field, lattice)


def _refined_leg(field: FieldModel, veh: Vehicle, a: Any, b: Any, refine_time: Optional[float]) -> Route:
    """The leg from ``a`` to ``b`` as ``plan`` plans it (EnergyAStar, refined)."""
    from .planner import PAPER_BASELINES, PLAN_REFINE_TIME, plan_configs

    cfg = PAPER_BASELINES["energy-astar"].replace(
        refine=True, refine_time=PLAN_REFINE_TIME if refine_time is None else float(refine_time))
    try:
        return plan_configs(field, veh, tuple(a)[:2], tuple(b)[:2], [("EnergyAStar+refine", cfg)])[0][1]
    except TimeoutError as exc:
        raise NoRouteError(str(exc)) from None
