"""The turning model at every cell size: drivable routes, against OMPL on Dubins curves,
and the search's time on fine cells. JSON lines on stdout.

(a) ``turns``: the tightest turn (fillet radius, ``ompl_field.turning.tightest_turn_m``)
    of EnergyAStar's route for every preset vehicle at 1, 2, 3, 4 and 6 m on crafted
    fields (a wall with a gap, a hairpin between two walls, two offset gaps), against the
    vehicle's minimum turning radius; and the same query under the paper's single-bend
    rule alone (``table=Vehicle.allowed_turns``), what the search did before the bend
    primitives and the run counters; with ``--moves 16 32`` also on those move sets (their
    bend primitives on fine cells, against their single-bend rule alone: what they did
    before issue 26).
(b) ``dubins``: energy and time of EnergyAStar (the lattice optimum, and refined as
    ``plan`` refines it) against OMPL's RRT*, InformedRRT* and BIT* on
    ``DubinsStateSpace(r_min)`` (``make_setup(..., space="dubins")``), three
    queries on the demo's 900 m turning window at 1 m and 2 m; every route scored by the
    same validators (``ompl_field.benchmark.scoring``).
(c) ``window``: EnergyAStar's warm solve time on that window at 1 m (810,000 cells), and
    the search without headings (``turning=False``) in turn with it, in the same process.

    python examples/benchmark_turning.py [--parts turns dubins window] [--time 10] [--cells 1 2] [--vehicle medium]
        [--moves 8 16 32]
"""

from __future__ import annotations

import time

import numpy as np
import ompl.geometric as og

from _common import emit, parser
import ompl_field as of
from ompl_field.benchmark.scoring import score_solution
from ompl_field.planner import PLAN_REFINE_TIME
from ompl_field.physics import Physics
from ompl_field.search import field_search
from ompl_field.lattice import TurnRule
from ompl_field.turning import tightest_turn_m

QUERIES = {"ST": ((0.963, 0.963), (0.037, 0.037)), "NS": ((0.5, 0.95), (0.45, 0.05)),
           "WE": ((0.05, 0.4), (0.95, 0.6))}


def crafted(cell: float, n: int = 60):
    """(name, field, start cell, goal cell) of the crafted fields."""
    z = np.zeros((n, n))

    def field(lc):
        return of.FieldModel.from_arrays(z, lc, cell)

    lc = np.full((n, n), 2)
    lc[n // 2, :] = 6
    lc[n // 2, n - 12:n - 9] = 2
    yield "wall-gap", field(lc), (8, 8), (n - 8, 8)
    lc = np.full((n, n), 2)
    lc[n // 3, : n - n // 4] = 6
    lc[2 * n // 3, n // 4:] = 6
    yield "hairpin", field(lc), (5, 5), (n - 5, n - 5)
    lc = np.full((n, n), 2)
    lc[n // 3, :] = 6
    lc[n // 3, 6:10] = 2
    lc[2 * n // 3, :] = 6
    lc[2 * n // 3, n - 10:n - 6] = 2
    yield "two-gaps", field(lc), (5, n // 2), (n - 5, n // 2)


def part_turns(move_sets: tuple[int, ...] = (8,)) -> None:
    for moves in move_sets:
        for cell in (1.0, 2.0, 3.0, 4.0, 6.0):
            for name, veh in of.VEHICLES.items():
                for what, f, s, g in crafted(cell):
                    _turns_record(moves, cell, name, veh, what, f, s, g)


def _turns_record(moves: int, cell: float, name: str, veh: of.Vehicle, what: str, f: of.FieldModel, s: tuple,
                  g: tuple) -> None:
    phys = Physics(f, veh)
    rule = TurnRule(veh, cell, 6.0)
    rec = dict(bench="turns", cell_m=cell, vehicle=name, field=what, r_min_m=veh.min_turning_radius_m,
               moves=moves,
               model="primitives" if rule.primitives else "run-counters" if rule.counters and moves == 8
               else "rings")
    for label, kw in (("now", {}), ("single_bend_rule", dict(table=veh.allowed_turns(cell, 6.0,
                                                                                     moves=moves)))):
        res = field_search(phys, s, [g], moves=moves, **kw)
        if np.isfinite(res.costs[0]):
            xs, ys = f.cell_to_world(*res.paths[0][:2])
            t = tightest_turn_m(xs, ys)
            rec[label] = dict(energy_j=float(res.costs[0]), tightest_turn_m=t if np.isfinite(t) else None,
                              drivable=bool(t >= veh.min_turning_radius_m * (1 - 1e-9)))
        else:
            rec[label] = None
    emit(rec)


def part_dubins(vehicle: str, limit: float, cells: tuple[float, ...] = (1.0, 2.0)) -> None:
    for cell in cells:
        field, _ = of.datasets.demo_turning_window(cell)
        left, bottom, right, top = field.bounds
        for q, ((sx, sy), (gx, gy)) in QUERIES.items():
            a = field.cell_to_world(*field.world_to_cell(left + sx * (right - left), bottom + sy * (top - bottom)))
            b = field.cell_to_world(*field.world_to_cell(left + gx * (right - left), bottom + gy * (top - bottom)))
            for planner in ("EnergyAStar", "EnergyAStar+refine", "RRTstar", "InformedRRTstar", "BITstar"):
                ours = planner.startswith("EnergyAStar")
                ss = of.make_setup(field, vehicle, start=a, goal=b, space="lattice" if ours else "dubins")
                si = ss.getSpaceInformation()
                if planner == "EnergyAStar+refine":  # as plan plans: refined, each fillet >= r_min kept
                    p = of.EnergyAStar(si, of.PAPER_BASELINES["energy-astar"].replace(
                        refine=True, refine_time=PLAN_REFINE_TIME))
                else:
                    p = of.EnergyAStar(si) if ours else getattr(og, planner)(si)
                ss.setPlanner(p)
                t0 = time.perf_counter()
                st = ss.solve(limit)
                dt = time.perf_counter() - t0
                rec = score_solution(ss, planner, "energy")
                route = of.Route.from_setup(ss) if ss.haveSolutionPath() else None
                emit(dict(bench="dubins", cell_m=cell, query=q, planner=planner, status=str(st), seconds=dt,
                          time_limit_s=limit, energy_j=rec["energy_j"], length_m=rec["length_m"],
                          violations=rec["violations"], exact=rec["exact"],
                          tightest_turn_m=None if route is None or not np.isfinite(route.tightest_turn_m)
                          else route.tightest_turn_m))


def part_window(vehicle: str, rounds: int = 6) -> None:
    """EnergyAStar on the window at 1 m with the turning model and without headings
    (``turning=False``), in turn, ``rounds`` times each; the first round of each is cold
    (numba's compile or its on-disk cache), the rest are warm. The ratio is taken round by
    round, so that a drift of the machine's speed does not move it."""
    field, pts = of.datasets.demo_turning_window(1.0)
    times: dict[bool, list[float]] = {True: [], False: []}
    last = {}
    for i in range(rounds):
        for turning in (True, False):
            ss = of.make_setup(field, vehicle, start=pts["S"], goal=pts["T"])
            p = of.EnergyAStar(ss.getSpaceInformation(), turning=turning)
            ss.setPlanner(p)
            t0 = time.perf_counter()
            ss.solve(120.0)
            times[turning].append(time.perf_counter() - t0)
            last[turning] = (ss, p)
    ss, p = last[True]
    route = of.Route.from_setup(ss)
    flat = of.Route.from_setup(last[False][0])
    warm, warm_flat = times[True][1:], times[False][1:]
    ratios = sorted(a / b for a, b in zip(warm, warm_flat))
    emit(dict(bench="window", cell_m=1.0, cells=field.shape[0] * field.shape[1], vehicle=vehicle,
              cold_s=times[True][0], warm_s=sorted(warm), warm_median_s=float(np.median(warm)),
              warm_best_s=min(warm), no_headings_warm_s=sorted(warm_flat),
              no_headings_warm_median_s=float(np.median(warm_flat)), ratio_median=float(np.median(ratios)),
              target_s=1.0, energy_j=route.energy_j, no_headings_energy_j=flat.energy_j,
              length_m=route.length_m, tightest_turn_m=route.tightest_turn_m, turn_violations=route.turn_violations,
              min_turning_radius_m=of.vehicle(vehicle).min_turning_radius_m,
              expansions=p.last_result.expansions, extra={k: v for k, v in p.last_result.extra.items()
                                                         if isinstance(v, (int, float, str, tuple))}))


def main() -> None:
    ap = parser(__doc__, "turning")
    ap.add_argument("--parts", nargs="+", default=["turns", "dubins", "window"], choices=("turns", "dubins", "window"))
    ap.add_argument("--time", type=float, default=10.0, help="OMPL planners' time limit per query, s")
    ap.add_argument("--cells", type=float, nargs="+", default=[1.0, 2.0], help="cell sizes of the dubins part, m")
    ap.add_argument("--moves", type=int, nargs="+", default=[8], choices=(8, 16, 32),
                    help="move sets of the turns part (default 8)")
    args = ap.parse_args()
    if "turns" in args.parts:
        part_turns(tuple(args.moves))
    if "window" in args.parts:
        part_window(args.vehicle)
    if "dubins" in args.parts:
        part_dubins(args.vehicle, args.time, tuple(args.cells))


if __name__ == "__main__":
    main()
