"""``ompl-field bench`` and ``ompl-field planners``: planner comparison studies."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ._common import (EXIT_OK, InputError, add_field_args, announce_compiling, check_outputs, check_positive,
                      field_info, field_line, load_field, points_crs, print_json, quiet_ompl, read_point)


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ..benchmark import DEFAULT_PLANNERS
    from ..physics import OBJECTIVES

    p = sub.add_parser("bench", help="compare EnergyAStar with OMPL's planners (OMPL log + SQLite)")
    add_field_args(p)
    p.add_argument("--start", required=True, help="X,Y in the DEM's CRS or --crs (with --demo also A..I)")
    p.add_argument("--goal", required=True, help="X,Y in the DEM's CRS or --crs (with --demo also A..I)")
    p.add_argument("--planners", default=",".join(DEFAULT_PLANNERS),
                   help=f"comma-separated planner configurations NAME or NAME[param=value,...] (names or aliases, "
                        f"any letter case; e.g. RRTstar[range=2000,goal_bias=0.1]; default {','.join(DEFAULT_PLANNERS)}); "
                        "'list' shows all, as 'ompl-field planners' does")
    p.add_argument("--space", default="lattice", choices=("lattice", "dubins"), help="state space (default lattice)")
    p.add_argument("--objective", default="energy", choices=OBJECTIVES,
                   help="the objective every planner minimises (default energy)")
    p.add_argument("--time", type=float, default=5.0, help="time limit per run, s (default 5)")
    p.add_argument("--runs", type=int, default=3, help="runs per planner (default 3)")
    p.add_argument("--seed", type=int, default=0, help="seed of OMPL's random generator (default 0)")
    p.add_argument("--log", type=Path, default=Path("bench.log"), help="OMPL benchmark log (default bench.log)")
    p.add_argument("--db", type=Path, default=None, help="SQLite database (Planner Arena format)")
    p.add_argument("--plots", type=Path, default=None, help="prefix for PNG plots (PREFIX-energy.png, ...)")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=run)

    p = sub.add_parser("planners", help="list every planner: name, aliases, the commands that run it")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=run_planners)


def run_planners(args: argparse.Namespace) -> int:
    from ..benchmark import DEFAULT_PLANNERS, planner_rows

    rows = planner_rows()
    if getattr(args, "json", False):
        print_json({"command": "planners", "planners": rows, "default": list(DEFAULT_PLANNERS)})
    else:
        print(f"{'name':<26} {'aliases':<14} {'source':<11} {'commands':<12} note")
        for r in rows:
            print(f"{r['name']:<26} {','.join(r['aliases']) or '-':<14} {r['source']:<11} {','.join(r['commands']):<12} "
                  f"{r['note']}")
        print("names are accepted in any letter case; bench's default: " + ",".join(DEFAULT_PLANNERS))
        print("a planner takes parameters as NAME[param=value,...], e.g. RRTstar[range=2000,goal_bias=0.1]; "
              "--json lists each planner's")
    return EXIT_OK


def run(args: argparse.Namespace) -> int:
    from ..outputs import output_set
    from ..benchmark import PROXY_PLANNERS, check_planners, check_run, plot_paths, run_benchmark, seed_ompl
    from ..benchmark.registry import parse_config_planner
    from ..problem import make_setup
    from ..vehicles import vehicle

    if args.planners.strip() == "list":
        return run_planners(args)
    names = check_planners(args.planners)
    check_positive(args.time, "--time (the time limit per run)", "seconds")
    if args.runs < 1:
        raise InputError(f"--runs must be a positive integer, got {args.runs}")
    log = check_run(args.time, args.runs, args.log)  # before the field is loaded
    vehicle(args.vehicle)
    proxy = [n for n in names if parse_config_planner(n) in PROXY_PLANNERS]
    check_outputs(args, [  # run_benchmark's second log, when both experiments run
        ([log] + ([log.with_name(log.stem + ".proxy.log")] if proxy and len(proxy) < len(names) else []), "--log"),
        ([args.db], "--db"), (plot_paths(args.plots) if args.plots else [], "--plots")])
    quiet_ompl()
    seed_ompl(args.seed)  # before anything starts OMPL's generator (make_setup does)
    announce_compiling()
    field = load_field(args)
    pcrs = points_crs(args, field)
    start = read_point(args, field, args.start, "--start")
    goal = read_point(args, field, args.goal, "--goal")
    ss = make_setup(field, args.vehicle, start, goal, objective=args.objective, space=args.space)
    t0 = time.perf_counter()
    with output_set():  # the logs, the database and the plots: all replaced or none
        res = run_benchmark(ss, names, time_limit=args.time, runs=args.runs, seed=args.seed, log=args.log,
                            db=args.db, progress=sys.stderr.isatty())
        files = list(res.logs) + ([res.db] if res.db else [])
        if args.plots:
            files += res.plot(args.plots)
    out = {"command": "bench", "field": field_info(field, pcrs), "vehicle": ss.field_problem.vehicle.name,
           "start": start, "goal": goal, "config": res.config, "summary": res.summary(), "files": files,
           "wall_s": time.perf_counter() - t0}
    if args.json:
        print_json(out)
    else:
        print(field_line(field, pcrs))
        print(res.table())
        if res.config.get("proxy_reason"):
            print(f"PRM/PRM*: {res.config['proxy_reason']}")
        for f in files:
            print(f"wrote {f}")
    return EXIT_OK
