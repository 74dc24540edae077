"""Command line: ``ompl-field demo | plan | tour | bench | planners | vehicles``.

Exit codes: 0 success, 2 bad input (one line on stderr), 3 no route for this vehicle,
1 anything else. ``--json`` prints one JSON object on stdout.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path
from typing import Optional, Sequence

log = logging.getLogger("ompl_field")

EXIT_OK, EXIT_ERROR, EXIT_INPUT, EXIT_NOROUTE = 0, 1, 2, 3


class InputError(Exception):
    """Bad command-line input (exit 2)."""


def _xy(text: str, flag: str, field=None) -> tuple[float, float]:
    """X,Y in map units; with the demo field also a demo point name (A..I)."""
    if field is not None and getattr(field, "name", "").startswith("jacksboro-demo"):
        from . import datasets

        if text.strip().upper() in datasets.DEMO_POINTS:
            return datasets.demo_points(field)[text.strip().upper()]
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        names = " or a demo point A..I" if field is not None and field.name.startswith("jacksboro-demo") else ""
        raise InputError(f"{flag} must be X,Y in map units{names}, got {text!r}") from None
    return x, y


def _add_field_args(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--demo", action="store_true", help="use the embedded Jacksboro demo terrain")
    g.add_argument("--dem", type=Path, help="DEM GeoTIFF")
    p.add_argument("--landcover", type=Path, help="landcover GeoTIFF (with --dem)")
    p.add_argument("--friction", default="paper", help="paper | worldcover | a .json/.toml table (default paper)")
    p.add_argument("--cell-size", type=float, default=None,
                   help="resample to this cell size in metres (demo default 90)")
    p.add_argument("--vehicle", default="medium", help="vehicle preset or profile file (default medium)")


def _load_field(args):
    from . import datasets
    from .terrain import FieldModel

    if args.demo:
        return datasets.demo_field(args.cell_size or 90.0)
    if args.landcover is None:
        raise InputError("--landcover is required with --dem")
    return FieldModel.from_files(args.dem, args.landcover, friction=args.friction, cell_size=args.cell_size)


def _quiet_ompl() -> None:
    import ompl.util as ou

    ou.setLogLevel(ou.LogLevel.LOG_ERROR)


def _write_outputs(field, routes, geojson: Path, title: str) -> list[str]:
    from .export import write_csv, write_geojson, write_png

    geojson = Path(geojson)
    written = []
    write_geojson(field, [(n, r) for n, r, *_ in routes], geojson)
    written.append(str(geojson))
    csvp = geojson.with_suffix(".csv")
    write_csv(field, [(n, r) for n, r, *_ in routes], csvp)
    written.append(str(csvp))
    png = geojson.with_suffix(".png")
    write_png(field, [(n, r) for n, r, *_ in routes], png, title=title)
    written.append(str(png))
    return written


# ---------------------------------------------------------------------- commands
def cmd_vehicles(args) -> int:
    from .vehicles import VEHICLES

    if args.json:
        print(json.dumps({n: v.as_dict() for n, v in VEHICLES.items()}))
        return EXIT_OK
    print(f"{'name':<28}{'ascent':>8}{'descent':>8}{'cross':>7}{'inner m':>9}{'outer m':>9}{'r_min m':>9}{'mass kg':>9}")
    for n, v in VEHICLES.items():
        print(f"{n:<28}{v.max_ascent_deg:>8g}{v.max_descent_deg:>8g}{v.max_cross_slope_deg:>7g}"
              f"{v.inner_ring_m:>9.3f}{v.outer_ring_m:>9.3f}{v.min_turning_radius_m:>9.3f}{v.mass_kg:>9g}")
    return EXIT_OK


def cmd_plan(args) -> int:
    from .planner import PAPER_BASELINES, plan_configs
    from .route import route_table
    from .vehicles import vehicle

    _quiet_ompl()
    field = _load_field(args)
    veh = vehicle(args.vehicle)
    start, goal = _xy(args.start, "--start", field), _xy(args.goal, "--goal", field)
    name = args.planner
    if name not in PAPER_BASELINES:
        raise InputError(f"--planner must be one of {', '.join(PAPER_BASELINES)}, got {name!r}")
    cfg = dict(PAPER_BASELINES[name])
    if args.objective and args.objective != cfg["objective"]:
        from .physics import OBJECTIVES

        if args.objective not in OBJECTIVES:
            raise InputError(f"--objective must be one of {', '.join(OBJECTIVES)}, got {args.objective!r}")
        cfg["objective"] = args.objective
        name = f"{name}[{args.objective}]"
    routes = plan_configs(field, veh, start, goal, [(name, cfg)], args.time)
    out = {"field": field.name, "vehicle": veh.name, "start": start, "goal": goal, **routes[0][1].stats(),
           "seconds": routes[0][2]}
    if args.out:
        out["files"] = _write_outputs(field, routes, args.out, f"{field.name} - {veh.name}")
    if args.json:
        from .export import _jsonable

        print(json.dumps(_jsonable(out)))
    else:
        print(route_table(routes))
        for f in out.get("files", []):
            print(f"wrote {f}")
    return EXIT_OK


def cmd_demo(args) -> int:
    from . import datasets
    from .planner import plan_configs
    from .route import route_table
    from .vehicles import vehicle

    _quiet_ompl()
    field = datasets.demo_field(args.cell_size or 90.0)
    pts = datasets.demo_points(field)
    veh = vehicle(args.vehicle)
    configs = ["traditional-astar", "paper-astar-no-landcover", "paper-astar", "energy-astar"]
    print(f"ompl-field demo: {field!r}; landcover is synthetic (derived from the terrain)", file=sys.stderr)
    routes = plan_configs(field, veh, pts["A"], pts["B"], configs, args.time)
    outdir = Path(args.out)
    files = _write_outputs(field, routes, outdir / "route_A_B.geojson", f"Jacksboro demo A->B, {veh.name}")
    result = {"field": field.name, "vehicle": veh.name, "A": pts["A"], "B": pts["B"],
              "routes": {n: r.stats() for n, r, _ in routes}}
    tour_text = None
    if not args.no_tour:
        from .tours import plan_tour

        tours = {}
        for vname in ("medium", "large"):
            t = plan_tour(field, vname, targets=pts, start="C", end="E", solver="auto", seed=args.seed)
            tours[vname] = t
        result["tours"] = {v: t.summary() for v, t in tours.items()}
        for v, t in tours.items():
            files += t.write(outdir / f"tour_{v}.geojson")
        tour_text = "\n".join(f"tour {v:<7}: {' -> '.join(t.order)}  energy {t.energy_j:.4g} J  gap {t.gap_text}"
                              for v, t in tours.items())
    from .export import write_json

    write_json(result, outdir / "summary.json")
    files.append(str(outdir / "summary.json"))
    if args.json:
        from .export import _jsonable

        print(json.dumps(_jsonable({**result, "files": files})))
    else:
        print(f"A -> B on the Jacksboro demo terrain ({field.cell_size:g} m cells), vehicle {veh.name}")
        print(route_table(routes, "traditional-astar"))
        if tour_text:
            print(tour_text)
        for f in files:
            print(f"wrote {f}")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="ompl-field", description=__doc__.splitlines()[0])
    ap.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("demo", help="the main job on the embedded demo terrain")
    p.add_argument("--out", default="ompl-field-demo", help="output folder (default ./ompl-field-demo/)")
    p.add_argument("--vehicle", default="medium")
    p.add_argument("--cell-size", type=float, default=None)
    p.add_argument("--time", type=float, default=60.0, help="time limit per route, s")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-tour", action="store_true", help="skip the 9-target tours")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("plan", help="one route from --start to --goal")
    _add_field_args(p)
    p.add_argument("--start", required=True, help="X,Y in map units (with --demo also A..I)")
    p.add_argument("--goal", required=True, help="X,Y in map units (with --demo also A..I)")
    from .physics import OBJECTIVES
    from .planner import PAPER_BASELINES

    p.add_argument("--objective", default=None, help=" | ".join(OBJECTIVES) + " (default: the planner's)")
    p.add_argument("--planner", default="energy-astar", help=" | ".join(PAPER_BASELINES) + " (default energy-astar)")
    p.add_argument("--time", type=float, default=60.0, help="time limit, s")
    p.add_argument("--out", type=Path, default=None, help="route.geojson (CSV and PNG are written beside it)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("vehicles", help="list the vehicle presets")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_vehicles)

    from .benchmark import add_bench_parser
    from .tours import add_tour_parser

    add_tour_parser(sub, _add_field_args)
    add_bench_parser(sub, _add_field_args)
    return ap


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="ompl-field: %(message)s", stream=sys.stderr)
    from .errors import FieldError, NoRouteError

    try:
        return int(args.func(args) or 0)
    except NoRouteError as exc:
        print(f"ompl-field: no route: {exc}", file=sys.stderr)
        return EXIT_NOROUTE
    except (FieldError, InputError) as exc:
        print(f"ompl-field: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except TimeoutError as exc:
        print(f"ompl-field: out of time: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print("ompl-field: interrupted", file=sys.stderr)
        return EXIT_ERROR
    except Exception as exc:  # anything else: one line, exit 1
        print(f"ompl-field: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
