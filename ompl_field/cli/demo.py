"""``ompl-field demo``: the main job on the embedded demo terrain."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Union

if TYPE_CHECKING:
    from ..terrain import FieldModel

from ._common import (EXIT_OK, announce_compiling, check_outputs, check_positive, demo_field, field_info,
                      field_line, mute_planner_status, print_json, quiet_ompl, write_route_outputs)


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("demo", help="the main job on the embedded demo terrain")
    p.add_argument("--out", default="ompl-field-demo", help="output folder (default ./ompl-field-demo/)")
    p.add_argument("--vehicle", default="medium", help="vehicle preset or profile file (default medium)")
    p.add_argument("--cell-size", type=float, default=None, help="resample to this cell size in metres (default 90)")
    p.add_argument("--time", type=float, default=60.0, help="time limit per route, s")
    p.add_argument("--seed", type=int, default=0, help="seed of the tour's swarm (default 0)")
    p.add_argument("--no-tour", action="store_true", help="skip the 9-target tours")
    p.add_argument("--no-turning", action="store_true",
                   help="skip the 6 m window where the turning rule binds (medium vs large, S -> T)")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from .. import datasets
    from ..outputs import output_set
    from ..export import route_set_paths, write_json
    from ..planner import plan_configs
    from ..route import route_table
    from ..vehicles import vehicle

    outdir = Path(args.out)
    sets = ["route_A_B"] + ([] if args.no_tour else ["tour_medium", "tour_large"])
    check_outputs(args, [([*(p for n in sets for p in route_set_paths(outdir / f"{n}.geojson")),
                           outdir / "summary.json"], "--out")])
    quiet_ompl()
    mute_planner_status()
    check_positive(args.time, "--time", "seconds", inf=True)  # inf: no limit
    veh = vehicle(args.vehicle)
    announce_compiling()
    field = demo_field(args.cell_size)
    pts = datasets.demo_points(field)
    from ..planner import PAPER_BASELINES, PLAN_REFINE_TIME, PlannerSettings

    # ours refined as plan refines it (its lattice optimum in the route's stats), the paper's as written
    refined = PAPER_BASELINES["energy-astar"].replace(refine=True, refine_time=PLAN_REFINE_TIME)
    configs: list[Union[str, tuple[str, PlannerSettings]]] = [
        "traditional-astar", "paper-astar-no-landcover", "paper-astar", ("energy-astar+refine", refined)]
    print(f"ompl-field demo: {field!r}; landcover is synthetic (derived from the terrain)", file=sys.stderr)
    routes = plan_configs(field, veh, pts["A"], pts["B"], configs, args.time)
    result = {"command": "demo", "field": field_info(field), "vehicle": veh.name, "A": pts["A"], "B": pts["B"],
              "points": demo_point_table(field, pts), "routes": {n: r.stats() for n, r, _ in routes}}
    tour_text = None
    tours = {}
    if not args.no_tour:
        from ..tours import plan_tour

        for vname in ("medium", "large"):
            tours[vname] = plan_tour(field, vname, targets=pts, start="C", end="E", solver="auto", seed=args.seed)
        result["tours"] = {v: t.summary() for v, t in tours.items()}
        tour_text = "\n".join(f"tour {v:<7}: {' -> '.join(t.stops)}  energy {t.energy_j:.4g} J  gap {t.gap_text}"
                              for v, t in tours.items())
    turning_text = None
    if not args.no_turning:  # the rule forbids only U-turns at 90 m: show it where it binds
        fine, fpts = datasets.demo_turning_window(6.0)
        case = {v: plan_configs(fine, v, fpts["S"], fpts["T"], ["energy-astar"], args.time)[0][1].stats()
                for v in ("medium", "large")}
        result["turning_case"] = {"field": fine.name, "S": fpts["S"], "T": fpts["T"], **case}
        turning_text = "\n".join(
            f"turning S -> T on {fine.name}, {v:<7}: {r['energy_j']:.4g} J, {r['length_m']:.0f} m, "
            f"turns 45/90/135: {r['turn_counts']['45']}/{r['turn_counts']['90']}/{r['turn_counts']['135']}"
            for v, r in case.items())
    with output_set():  # the folder's files are replaced together or not at all
        files = write_route_outputs(field, routes, outdir / "route_A_B.geojson", "Jacksboro demo A->B (synthetic landcover)",
                                    ends=("A", "B"))
        for v, t in tours.items():
            files += t.write(outdir / f"tour_{v}.geojson")
        write_json(result, outdir / "summary.json")
    files.append(str(outdir / "summary.json"))
    if args.json:
        print_json({**result, "files": files})
    else:
        print(field_line(field))
        print(points_text(result["points"], field))
        print(f"A -> B on the Jacksboro demo terrain ({field.cell_size:g} m cells), vehicle {veh.name}")
        print(route_table(routes, "traditional-astar"))
        if tour_text:
            print(tour_text)
        if turning_text:
            print(turning_text)
        for f in files:
            print(f"wrote {f}")
    return EXIT_OK


def demo_point_table(field: "FieldModel", pts: dict) -> dict:
    """``{name: {"x", "y", "lon", "lat"}}`` of the demo points (x, y in the working CRS)."""
    from ..export import to_lonlat

    lon, lat = to_lonlat(field, [p[0] for p in pts.values()], [p[1] for p in pts.values()])
    return {n: {"x": xy[0], "y": xy[1], "lon": float(a), "lat": float(b)}
            for (n, xy), a, b in zip(pts.items(), lon, lat)}


def points_text(points: dict, field: "FieldModel") -> str:
    """The demo points as a table (what ``--start``/``--goal``/``--targets`` A..I mean)."""
    from ..crs import field_crs_label

    lines = [f"demo points (use the names with --demo; x, y in {field_crs_label(field)}):",
             f"  {'name':<5}{'x':>12}{'y':>13}{'lon':>12}{'lat':>11}"]
    lines += [f"  {n:<5}{p['x']:>12.1f}{p['y']:>13.1f}{p['lon']:>12.5f}{p['lat']:>11.5f}" for n, p in points.items()]
    return "\n".join(lines)
