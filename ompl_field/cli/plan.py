"""``ompl-field plan``: one route from --start to --goal."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ._common import (EXIT_OK, InputError, add_field_args, announce_compiling, check_positive, check_route_out,
                      field_info, field_line, info_points_crs, load_field, mute_planner_status, planner_arg, print_json, progress_bar,
                      quiet_ompl, read_point, stage, write_route_outputs)
from ..move_sets import MOVE_SET_SIZES, PAPER_MOVES

if TYPE_CHECKING:
    from ..planner_settings import PlannerSettings


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ..benchmark.registry import PLAN_PLANNERS
    from ..objective_kinds import OBJECTIVES

    p = sub.add_parser("plan", help="one route from --start to --goal")
    add_field_args(p)
    p.add_argument("--start", required=True, help="X,Y in the DEM's CRS or --crs (with --demo also A..I)")
    p.add_argument("--goal", required=True, help="X,Y in the DEM's CRS or --crs (with --demo also A..I)")
    p.add_argument("--via", action="append", default=None, metavar="X,Y",
                   help="a point to pass through on the way, in order (repeat for several; EnergyAStar's lattice "
                        "legs, joined, unrefined; each leg leaves a via point in a heading the turning model allows "
                        "after the previous leg's arrival)")
    p.add_argument("--objective", default=None, choices=OBJECTIVES,
                   help="what the route minimises (default: the planner's; EnergyAStar: energy)")
    p.add_argument("--planner", default="EnergyAStar", type=planner_arg(PLAN_PLANNERS, "--planner"),
                   metavar="NAME",
                   help=f"{' | '.join(PLAN_PLANNERS)} (default EnergyAStar, alias energy-astar; "
                        "'ompl-field planners' lists them), optionally configured: NAME[param=value,...], "
                        "e.g. EnergyAStar[moves=16,refine=0.5]")
    p.add_argument("--time", type=float, default=60.0, help="time limit, s (default 60; inf: none)")
    p.add_argument("--moves", type=int, default=PAPER_MOVES, choices=MOVE_SET_SIZES,
                   help="EnergyAStar's move set: 8 (the paper's, default), 16 (with knight moves) or 32 (7x7)")
    p.add_argument("--refine", action=argparse.BooleanOptionalAction, default=None,
                   help="after the lattice search, refine the route in continuous space (shortcuts, vertex "
                        "sliding; never dearer, every rule kept); default on for EnergyAStar, off for the "
                        "paper's searches (as written)")
    p.add_argument("--refine-time", type=float, default=0.25,
                   help="seconds the refinement may spend at most (default 0.25; it stops sooner once its passes "
                        "no longer lower the cost)")
    p.add_argument("--out", type=Path, default=None, help="route.geojson (CSV, GPX, map and elevation profile PNGs are written beside it)")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..benchmark.configs import field_settings, parse_config
    from ..benchmark.registry import PLAN_PLANNERS
    from ..planner import PAPER_BASELINES, plan_configs
    from ..vehicles import vehicle

    check_route_out(args)
    quiet_ompl()
    mute_planner_status()
    check_positive(args.time, "--time", "seconds", inf=True)  # inf: no limit
    check_positive(args.refine_time, "--refine-time", "seconds", inf=True)
    # every flag that needs no raster is checked before the rasters are read
    pc = parse_config(args.planner, PLAN_PLANNERS, "--planner")
    args.planner = pc.planner
    key = name = "energy-astar" if args.planner == "EnergyAStar" else args.planner  # its PAPER_BASELINES entry
    cfg = PAPER_BASELINES[key]
    if args.objective and args.objective != cfg.objective:
        cfg = cfg.replace(objective=args.objective)
        name = f"{name}[{args.objective}]"
    if args.moves != 8:
        if cfg.search == "cell":
            raise InputError(f"--moves {args.moves}: the paper's cell search ({args.planner}) runs on the 8 paper "
                             f"moves only")
        cfg = cfg.replace(moves=args.moves)
        name = f"{name}[{args.moves} moves]"
    if args.via:
        if args.planner != "EnergyAStar" or pc.params:
            raise InputError(f"--via: routes through via points are planned with EnergyAStar (its lattice legs), "
                             f"not {pc.name}")
        if args.refine:
            raise InputError("--via: the legs through via points are not refined (a refinement could move the "
                             "route off them); drop --refine")
        args.refine = False
    if args.refine is None:  # the default: ours refined, the paper's searches as written
        args.refine = cfg.search == "heading" and name.startswith("energy-astar")
    if args.refine:
        cfg = cfg.replace(refine=True, refine_time=args.refine_time)
        name = f"{name}+refine"
    if pc.params:  # the configuration's parameters, over the flags'
        cfg = field_settings(pc, cfg)
        args.refine = cfg.refine
        args.moves = cfg.moves
        name = pc.name if cfg.objective == PAPER_BASELINES[key].objective else f"{pc.name}[{cfg.objective}]"
    veh = vehicle(args.vehicle)
    announce_compiling()
    with progress_bar(args):  # cleared before the result lines
        with stage("reading rasters"):
            field = load_field(args)
        pcrs = info_points_crs(args, field)  # for the summary's CRS names only
        start = read_point(args, field, args.start, "--start")
        goal = read_point(args, field, args.goal, "--goal")
        vias = [read_point(args, field, v, "--via") for v in args.via or []]
        if start == goal and not vias:
            raise InputError(f"--start {args.start} and --goal {args.goal} are the same point "
                             f"({start[0]:.3f},{start[1]:.3f}): there is no route to plan")
        with stage("planning"):
            if vias:
                routes = [_via_route(args, cfg, field, veh, [start, *vias, goal])]
            else:
                routes = plan_configs(field, veh, start, goal, [(name, cfg)], args.time)
        out = {"command": "plan", "field": field_info(field, pcrs), "vehicle": veh.name, "start": start,
               "goal": goal, **({"via": vias, "legs_energy_j": routes[0][1].extra["legs_energy_j"]} if vias else {}),
               **routes[0][1].stats(), "seconds": routes[0][2]}
        text = _summary(args, key, veh.name, field, pcrs, routes)  # before anything is written: nothing fails after
        if args.out:
            with stage("writing"):  # the map adds the vehicle and energy
                out["files"] = write_route_outputs(field, routes, args.out, field.name, ends=_end_names(args))
    if args.json:
        print_json(out)
    else:
        print(text)
        for f in out.get("files", []):
            print(f"wrote {f}")
    return EXIT_OK


def _via_route(args: argparse.Namespace, cfg: PlannerSettings, field: Any, veh: Any,
               points: list) -> tuple[str, Any, float]:
    """EnergyAStar's lattice legs through the via points, joined (:func:`ompl_field.via.plan_via`)."""
    import time

    from ..via import plan_via

    t0 = time.perf_counter()
    names = ["--start", *[f"--via {v}" for v in args.via], "--goal"]
    route = plan_via(field, veh, points, objective=cfg.objective or "energy", moves=cfg.moves, turning=cfg.turning,
                     names=names)
    return f"energy-astar+via[{len(args.via)}]", route, time.perf_counter() - t0


def _summary(args: argparse.Namespace, key: str, vehicle_name: str, field: Any, pcrs: Any, routes: list) -> str:
    """The result lines of the text output (without the files written)."""
    from ..route import route_table

    stops = " -> ".join([args.start, *(args.via or []), args.goal])
    lines = [field_line(field, pcrs), f"{stops}, vehicle {vehicle_name} ({args.planner})",
             route_table(routes)]
    ex = routes[0][1].extra
    if "lattice_energy_j" in ex and key == "energy-astar":
        lat, ref = ex["lattice_energy_j"], ex["refined_energy_j"]
        change = f" ({100.0 * (ref - lat) / lat:+.2f} %)" if lat else ""
        what = (f"refined {ref:.6g} J{change}, an upper bound of the continuous optimum" if args.refine
                else "not refined (--refine)")
        lines.append(f"lattice optimum (over the {args.moves}-direction move set) {lat:.6g} J; {what}")
    return "\n".join(lines)


def _end_names(args: argparse.Namespace) -> tuple[str, str]:
    """The start's and goal's names on the map and as GPX waypoints: a demo point's name
    (``--start A``), else ``start`` and ``goal``."""
    from ..datasets import DEMO_POINTS

    def name(v: str, default: str) -> str:
        v = v.strip().upper()
        return v if args.demo and v in DEMO_POINTS else default

    return name(args.start, "start"), name(args.goal, "goal")
