"""``ompl-field plan``: one route from --start to --goal."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import (EXIT_OK, InputError, add_field_args, check_point, check_positive, load_field,
                      mute_planner_status, parse_xy, print_json, quiet_ompl, write_route_outputs)


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ..physics import OBJECTIVES
    from ..planner import PAPER_BASELINES

    p = sub.add_parser("plan", help="one route from --start to --goal")
    add_field_args(p)
    p.add_argument("--start", required=True, help="X,Y in map units (with --demo also A..I)")
    p.add_argument("--goal", required=True, help="X,Y in map units (with --demo also A..I)")
    p.add_argument("--objective", default=None, help=" | ".join(OBJECTIVES) + " (default: the planner's)")
    p.add_argument("--planner", default="energy-astar", help=" | ".join(PAPER_BASELINES) + " (default energy-astar)")
    p.add_argument("--time", type=float, default=60.0, help="time limit, s")
    p.add_argument("--out", type=Path, default=None, help="route.geojson (CSV and PNG are written beside it)")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..outputs import check_writable
    from ..export import route_set_paths
    from ..planner import PAPER_BASELINES, plan_configs
    from ..route import route_table
    from ..vehicles import vehicle

    if args.out:
        check_writable(route_set_paths(args.out), "--out")  # before anything is loaded or planned
    quiet_ompl()
    mute_planner_status()
    check_positive(args.time, "--time", "seconds", inf=True)  # inf: no limit
    # every flag that needs no raster is checked before the rasters are read
    name = args.planner
    if name not in PAPER_BASELINES:
        raise InputError(f"--planner must be one of {', '.join(PAPER_BASELINES)}, got {name!r}")
    cfg = dict(PAPER_BASELINES[name])
    if args.objective and args.objective != cfg["objective"]:
        from ..physics import OBJECTIVES

        if args.objective not in OBJECTIVES:
            raise InputError(f"--objective must be one of {', '.join(OBJECTIVES)}, got {args.objective!r}")
        cfg["objective"] = args.objective
        name = f"{name}[{args.objective}]"
    veh = vehicle(args.vehicle)
    field = load_field(args)
    start = check_point(field, parse_xy(args.start, "--start", field), "--start")
    goal = check_point(field, parse_xy(args.goal, "--goal", field), "--goal")
    routes = plan_configs(field, veh, start, goal, [(name, cfg)], args.time)
    out = {"field": field.name, "vehicle": veh.name, "start": start, "goal": goal, **routes[0][1].stats(),
           "seconds": routes[0][2]}
    if args.out:
        out["files"] = write_route_outputs(field, routes, args.out, f"{field.name} - {veh.name}")
    if args.json:
        print_json(out)
    else:
        print(route_table(routes))
        for f in out.get("files", []):
            print(f"wrote {f}")
    return EXIT_OK
