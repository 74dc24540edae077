"""``ompl-field tour``: visit several targets with the least energy."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._common import EXIT_OK, InputError, add_field_args, check_point, load_field, print_json, quiet_ompl


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ..tours import SOLVERS

    p = sub.add_parser("tour", help="visit several targets with the least energy")
    add_field_args(p)
    p.add_argument("--targets", required=True, type=Path, help="CSV name,x,y or GeoJSON points")
    p.add_argument("--start", default=None, help="name of the first target (default: free)")
    p.add_argument("--end", default=None, help="name of the last target (default: free)")
    p.add_argument("--closed", action="store_true", help="return to the start")
    p.add_argument("--solver", default="auto", choices=SOLVERS, help="auto (exact up to 12 targets) | pso | exact")
    p.add_argument("--seed", type=int, default=0, help="seed of the swarm (default 0)")
    p.add_argument("--out", type=Path, default=None, help="tour.geojson (CSV and PNG beside it)")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..outputs import check_writable
    from ..export import route_set_paths
    from ..tours import plan_tour, read_targets
    from ..vehicles import vehicle

    if args.out:
        check_writable(route_set_paths(args.out), "--out")  # before anything is loaded or planned
    quiet_ompl()
    # the targets file and the names that refer to it are checked before the rasters are read
    targets = read_targets(args.targets)
    if len(targets) < 2:
        raise InputError(f"{args.targets}: a tour needs at least two targets, got {len(targets)}")
    for flag, n in (("--start", args.start), ("--end", args.end)):
        if n is not None and n not in targets:
            raise InputError(f"{flag} {n!r} is not a target in {args.targets} (targets: {', '.join(targets)})")
    vehicle(args.vehicle)
    field = load_field(args)
    for n, xy in targets.items():
        check_point(field, xy, f"{args.targets}: target {n}")
    t = plan_tour(field, args.vehicle, targets, start=args.start, end=args.end, closed=args.closed,
                  solver=args.solver, seed=args.seed, progress=sys.stderr.isatty())
    out = t.summary()
    if args.out:
        out["files"] = t.write(args.out)
    if args.json:
        print_json(out)
    else:
        print(f"order  : {' -> '.join(t.order)}")
        print(f"energy : {t.energy_j:.6g} J ({t.solver}; gap to optimum {t.gap_text})")
        for leg in t.legs:
            print(f"  {leg['from']} -> {leg['to']}: {leg['energy_j']:.6g} J, {leg['route'].length_m:.0f} m")
        for f in out.get("files", []):
            print(f"wrote {f}")
    return EXIT_OK
