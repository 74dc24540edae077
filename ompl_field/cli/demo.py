"""``ompl-field demo``: the main job on the embedded demo terrain."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._common import (EXIT_OK, check_positive, demo_field, mute_planner_status, print_json, quiet_ompl,
                      write_route_outputs)


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("demo", help="the main job on the embedded demo terrain")
    p.add_argument("--out", default="ompl-field-demo", help="output folder (default ./ompl-field-demo/)")
    p.add_argument("--vehicle", default="medium", help="vehicle preset or profile file (default medium)")
    p.add_argument("--cell-size", type=float, default=None, help="resample to this cell size in metres (default 90)")
    p.add_argument("--time", type=float, default=60.0, help="time limit per route, s")
    p.add_argument("--seed", type=int, default=0, help="seed of the tour's swarm (default 0)")
    p.add_argument("--no-tour", action="store_true", help="skip the 9-target tours")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from .. import datasets
    from ..outputs import check_writable, output_set
    from ..export import route_set_paths, write_json
    from ..planner import plan_configs
    from ..route import route_table
    from ..vehicles import vehicle

    outdir = Path(args.out)
    sets = ["route_A_B"] + ([] if args.no_tour else ["tour_medium", "tour_large"])
    check_writable([*(p for n in sets for p in route_set_paths(outdir / f"{n}.geojson")), outdir / "summary.json"],
                   "--out")
    quiet_ompl()
    mute_planner_status()
    check_positive(args.time, "--time", "seconds", inf=True)  # inf: no limit
    veh = vehicle(args.vehicle)
    field = demo_field(args.cell_size)
    pts = datasets.demo_points(field)
    configs = ["traditional-astar", "paper-astar-no-landcover", "paper-astar", "energy-astar"]
    print(f"ompl-field demo: {field!r}; landcover is synthetic (derived from the terrain)", file=sys.stderr)
    routes = plan_configs(field, veh, pts["A"], pts["B"], configs, args.time)
    result = {"field": field.name, "vehicle": veh.name, "A": pts["A"], "B": pts["B"],
              "routes": {n: r.stats() for n, r, _ in routes}}
    tour_text = None
    tours = {}
    if not args.no_tour:
        from ..tours import plan_tour

        for vname in ("medium", "large"):
            tours[vname] = plan_tour(field, vname, targets=pts, start="C", end="E", solver="auto", seed=args.seed)
        result["tours"] = {v: t.summary() for v, t in tours.items()}
        tour_text = "\n".join(f"tour {v:<7}: {' -> '.join(t.order)}  energy {t.energy_j:.4g} J  gap {t.gap_text}"
                              for v, t in tours.items())
    with output_set():  # the folder's files are replaced together or not at all
        files = write_route_outputs(field, routes, outdir / "route_A_B.geojson", f"Jacksboro demo A->B, {veh.name}")
        for v, t in tours.items():
            files += t.write(outdir / f"tour_{v}.geojson")
        write_json(result, outdir / "summary.json")
    files.append(str(outdir / "summary.json"))
    if args.json:
        print_json({**result, "files": files})
    else:
        print(f"A -> B on the Jacksboro demo terrain ({field.cell_size:g} m cells), vehicle {veh.name}")
        print(route_table(routes, "traditional-astar"))
        if tour_text:
            print(tour_text)
        for f in files:
            print(f"wrote {f}")
    return EXIT_OK
