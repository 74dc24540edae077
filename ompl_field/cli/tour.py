"""``ompl-field tour``: visit several targets with the least energy."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import (EXIT_OK, InputError, add_field_args, announce_compiling, check_positive, check_route_out,
                      field_info, field_line, load_field, mute_planner_status,
                      points_crs, print_json, progress_bar, quiet_ompl, stage)


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ..tsp import SOLVERS  # (not from tours, whose imports every command would pay for)

    p = sub.add_parser("tour", help="visit several targets with the least energy")
    add_field_args(p)
    p.add_argument("--targets", default=None,
                   help="CSV name,x,y (in the DEM's CRS or --crs) or GeoJSON points (RFC 7946 lon/lat unless the "
                        "file names a crs); with --demo: demo point names, e.g. A,C,E (default all nine, A..I)")
    p.add_argument("--start", default=None, help="name of the first target (default: free)")
    p.add_argument("--end", default=None, help="name of the last target (default: free)")
    p.add_argument("--closed", action="store_true", help="return to the start")
    p.add_argument("--solver", default="auto", choices=SOLVERS, help="auto (exact up to 12 targets) | pso | exact")
    p.add_argument("--seed", type=int, default=0, help="seed of the swarm (default 0)")
    p.add_argument("--refine", action=argparse.BooleanOptionalAction, default=True,
                   help="plan each leg of the order as plan does (EnergyAStar, refined in continuous space; "
                        "default on; --no-refine: the lattice legs)")
    p.add_argument("--refine-time", type=float, default=0.25,
                   help="seconds each leg's refinement may spend at most (default 0.25, as plan's)")
    p.add_argument("--out", type=Path, default=None, help="tour.geojson (CSV, GPX, map and elevation profile PNGs beside it)")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..tours import check_target_count, plan_tour
    from ..vehicles import vehicle

    check_route_out(args)
    quiet_ompl()
    mute_planner_status()
    check_positive(args.refine_time, "--refine-time", "seconds", inf=True)
    # the targets file and the names that refer to it are checked before the rasters are read
    targets, tcrs = _targets(args)
    if len(targets) < 2:
        raise InputError(f"{args.targets}: a tour needs at least two targets, got {len(targets)}")
    check_target_count(len(targets), str(args.targets))  # before the rasters are read or any leg searched
    for flag, n in (("--start", args.start), ("--end", args.end)):
        if n is not None and n not in targets:
            raise InputError(f"{flag} {n!r} is not a target in {args.targets} (targets: {', '.join(targets)})")
    vehicle(args.vehicle)
    announce_compiling()
    with progress_bar(args):  # cleared before the result lines
        with stage("reading rasters"):
            field = load_field(args)
        from ..problem import place_point

        if args.demo and tcrs == "demo":  # demo point names
            from .. import datasets

            pts = datasets.demo_points(field)
            targets, tcrs = {n: pts[n] for n in targets}, field.crs
        pcrs = tcrs if tcrs is not None else points_crs(args, field)
        targets = {n: tuple(place_point(field, xy, f"{args.targets}: target {n}", pcrs)[:2])
                   for n, xy in targets.items()}
        from ..memory import tour_searches_that_fit
        from ..tours import leg_costs

        # one leg search at least must fit beside the field (the tour runs as many at once as fit)
        tour_searches_that_fit(*field.shape, field.cell_size, field.name, 1, leg_costs(field) == "lattice",
                               "--cell-size")
        with stage("planning"):  # the tour reports each leg search inside it
            t = plan_tour(field, args.vehicle, targets, start=args.start, end=args.end, closed=args.closed,
                          solver=args.solver, seed=args.seed, refine=args.refine, refine_time=args.refine_time)
        out = {"command": "tour", "field": field_info(field, pcrs), **t.summary()}
        if args.out:
            with stage("writing"):
                out["files"] = t.write(args.out)
    if args.json:
        print_json(out)
    else:
        print(field_line(field, pcrs))
        print(f"order  : {' -> '.join(t.stops)}")
        print(f"energy : {t.energy_j:.6g} J ({'legs refined; ' if args.refine else ''}lattice legs "
              f"{t.lattice_energy_j:.6g} J, {t.solver}; gap to the lattice optimum {t.gap_text})")
        for leg in t.legs:
            r = leg["route"]
            print(f"  {leg['from']} -> {leg['to']}: {leg['energy_j']:.6g} J, {r.length_m:.0f} m, "
                  f"elevation +{r.elevation_gain_m:.0f} m / -{r.elevation_loss_m:.0f} m")
        for f in out.get("files", []):
            print(f"wrote {f}")
    return EXIT_OK


def _targets(args: argparse.Namespace) -> tuple[dict, object]:
    """``{name: (x, y)}`` and their CRS (None: the command's, see ``points_crs``); with
    ``--demo`` and no file, demo point names (CRS ``"demo"``: placed once the field exists)."""
    from .. import datasets
    from ..tours import read_targets_crs

    if args.demo and (args.targets is None or not Path(args.targets).exists()):
        names = list(datasets.DEMO_POINTS) if args.targets is None else [
            n.strip().upper() for n in args.targets.split(",") if n.strip()]
        bad = [n for n in names if n not in datasets.DEMO_POINTS]
        if bad:
            raise InputError(f"--targets: {', '.join(bad)} not a demo point (demo points: "
                             f"{', '.join(datasets.DEMO_POINTS)}; or give a CSV/GeoJSON file)")
        if len(set(names)) != len(names):
            raise InputError(f"--targets: a demo point is named twice in {args.targets!r}")
        for flag in ("start", "end"):
            v = getattr(args, flag)
            if v is not None:
                setattr(args, flag, v.strip().upper())
        args.targets = ",".join(names)
        return {n: None for n in names}, "demo"
    if args.targets is None:
        raise InputError("--targets FILE is required with --dem (CSV name,x,y or GeoJSON points)")
    return read_targets_crs(Path(args.targets))
