"""``ompl-field reach``: the least energy from one or several sources to every cell (or, with
``--to``, from every cell to them), as a cost GeoTIFF with its direction raster, a PNG map
and, with ``--budget`` or ``--isochrones``, isochrone polygons."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from ._common import (EXIT_OK, InputError, add_field_args, announce_compiling, check_outputs, check_positive,
                      field_info, field_line, info_points_crs, load_field, print_json, progress_bar, quiet_ompl,
                      read_point, stage)


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ..move_sets import MOVE_SET_SIZES, PAPER_MOVES
    from ..objective_kinds import OBJECTIVES

    p = sub.add_parser("reach", help="cost surface: least energy from sources to every cell (or to them)")
    add_field_args(p)
    p.add_argument("--source", action="append", required=True, metavar="X,Y",
                   help="a source point, in the DEM's CRS or --crs (with --demo also A..I); repeat for several")
    p.add_argument("--to", action="store_true",
                   help="the least energy from every cell to the nearest source (default: from the sources)")
    p.add_argument("--budget", type=float, default=None, metavar="J",
                   help="stop at this cost (joules for energy): cells beyond it have no cost")
    p.add_argument("--isochrones", default=None, metavar="J[,J...]",
                   help="isochrone levels (default with --budget: a quarter, half, three quarters and all of it)")
    p.add_argument("--objective", default="energy", choices=OBJECTIVES, help="what is accumulated (default energy)")
    p.add_argument("--moves", type=int, default=PAPER_MOVES, choices=MOVE_SET_SIZES,
                   help=f"the move set (default {PAPER_MOVES})")
    p.add_argument("--turning", action=argparse.BooleanOptionalAction, default=True,
                   help="the vehicle's turning rules (default on; --no-turning: a search over cells)")
    p.add_argument("--out", type=Path, required=True, metavar="SURFACE.tif",
                   help="the cost GeoTIFF (float32, nodata -1); SURFACE_direction.tif, SURFACE.png and, with "
                        "levels, SURFACE_isochrones.geojson are written beside it")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=run)


def surface_paths(out: Path, isochrones: bool) -> tuple[Path, Path, Path, "Path | None"]:
    """The cost GeoTIFF, its direction GeoTIFF, the PNG map and the isochrones' GeoJSON."""
    stem = out.with_suffix("")
    iso = stem.with_name(stem.name + "_isochrones.geojson") if isochrones else None
    return out, stem.with_name(stem.name + "_direction.tif"), stem.with_name(stem.name + ".png"), iso


def _levels(args: argparse.Namespace) -> list[float]:
    if args.isochrones is None:
        return [args.budget * f for f in (0.25, 0.5, 0.75, 1.0)] if args.budget is not None else []
    try:
        levels = [float(v) for v in args.isochrones.split(",") if v.strip()]
    except ValueError:
        raise InputError(f"--isochrones must be numbers J[,J...], got {args.isochrones!r}") from None
    if not levels:
        raise InputError("--isochrones needs at least one level")
    for v in levels:
        check_positive(v, "--isochrones", "joules")
    return sorted(levels)


def run(args: argparse.Namespace) -> int:
    from ..surface import cost_surface
    from ..vehicles import vehicle

    quiet_ompl()
    check_positive(args.budget, "--budget", "joules")
    levels = _levels(args)
    if args.out.suffix.lower() not in (".tif", ".tiff"):
        raise InputError(f"--out {args.out}: the cost surface is a GeoTIFF (.tif)")
    if not os.path.lexists(args.out.parent):
        raise InputError(f"--out {args.out}: the folder {args.out.parent} does not exist")
    paths = surface_paths(args.out, bool(levels))
    check_outputs(args, [(list(paths), "--out")])
    veh = vehicle(args.vehicle)
    announce_compiling()
    with progress_bar(args):
        with stage("reading rasters"):
            field = load_field(args)
        pcrs = info_points_crs(args, field)
        sources = [read_point(args, field, s, "--source") for s in args.source]
        with stage("sweeping"):
            surf = cost_surface(field, veh, sources, to=args.to, objective=args.objective, moves=args.moves,
                                turning=args.turning, budget=args.budget, keep_routes=False)
        reached, cells, largest = surf.reached, int(surf.energy.size), surf.largest()
        with stage("writing"):  # (then the surface's arrays go, before the map is drawn)
            files = surf.write(paths[0], paths[1], paths[3], levels, paths[2], release=True)
    out = {"command": "reach", "field": field_info(field, pcrs), "vehicle": veh.name, "sources": surf.sources,
           "direction": "to" if args.to else "from", "objective": args.objective, "status": surf.status,
           "budget": args.budget, "cells_reached": reached, "cells": cells, "max_cost": largest,
           "isochrones": levels, "expansions": surf.expansions, "seconds": surf.seconds, "files": files}
    if args.json:
        print_json(out)
    else:
        print(field_line(field, pcrs))
        within = f" within {args.budget:g}" if args.budget else ""
        top = f", largest {largest:.6g}" if largest is not None else ""
        print(f"{len(sources)} source(s), vehicle {veh.name}, least {args.objective} "
              f"{'to' if args.to else 'from'} the sources: {reached} of {cells} cells reached"
              f"{within}{top} ({surf.seconds:.2f} s)")
        for f in files:
            print(f"wrote {f}")
    return EXIT_OK
