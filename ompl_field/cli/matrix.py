"""``ompl-field matrix``: the least energy (and the length of that route) between every pair
of N points, one search per source point (the tours' leg matrix), as CSV and JSON."""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any

from ._common import (EXIT_OK, InputError, add_field_args, announce_compiling, check_outputs, field_info, field_line,
                      load_field, points_crs, print_json, progress_bar, quiet_ompl, stage)


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("matrix", help="energy and length matrix between N points")
    add_field_args(p)
    p.add_argument("--points", type=Path, required=True, metavar="FILE",
                   help="CSV name,x,y (in the DEM's CRS or --crs) or GeoJSON points (RFC 7946 lon/lat)")
    p.add_argument("--out", type=Path, default=None, metavar="MATRIX.csv",
                   help="the matrix as CSV (from,to,energy_j,length_m; empty where unreachable) and, beside it, "
                        "MATRIX.json")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..errors import FieldError
    from ..physics import Physics
    from ..problem import place_point
    from ..route import Route
    from ..points_files import read_targets_crs
    from ..tours import check_target_count, leg_matrix
    from ..vehicles import vehicle

    quiet_ompl()
    paths: list[Any] = []
    if args.out is not None:
        if not os.path.lexists(args.out.parent):
            raise InputError(f"--out {args.out}: the folder {args.out.parent} does not exist")
        paths = [args.out, args.out.with_suffix(".json")]
        if paths[0] == paths[1]:
            raise InputError(f"--out {args.out}: the CSV needs a name other than .json")
    check_outputs(args, [(paths, "--out")])
    try:
        targets, tcrs = read_targets_crs(args.points)
    except FieldError as exc:
        raise InputError(str(exc)) from None
    if len(targets) < 2:
        raise InputError(f"--points {args.points}: a matrix needs at least two points, got {len(targets)}")
    check_target_count(len(targets), str(args.points))
    veh = vehicle(args.vehicle)
    announce_compiling()
    with progress_bar(args):
        with stage("reading rasters"):
            field = load_field(args)
        pcrs = tcrs if tcrs is not None else points_crs(args, field)
        pts = {n: tuple(place_point(field, xy, f"{args.points}: point {n}", pcrs)[:2]) for n, xy in targets.items()}
        with stage("planning"):
            m = leg_matrix(field, veh, pts)
        phys = Physics(field, veh)
        names = m.names
        k = len(names)
        length = [[0.0 if i == j else math.inf for j in range(k)] for i in range(k)]
        for (i, j), (rows, cols, _) in m.paths.items():
            xs, ys = field.cell_to_world(rows, cols)
            length[i][j] = Route.from_points(phys, xs, ys).length_m if len(rows) > 1 else 0.0
    energy = [[float(v) for v in row] for row in m.costs]

    def num(v: float) -> Any:
        return v if math.isfinite(v) else None

    obj = {"command": "matrix", "field": field_info(field, pcrs), "vehicle": veh.name, "names": names,
           "points": {n: list(xy) for n, xy in pts.items()},
           "energy_j": [[num(v) for v in row] for row in energy],
           "length_m": [[num(v) for v in row] for row in length],
           "unreachable": [list(p) for p in m.unreachable()]}
    if args.out is not None:
        from ..outputs import atomic_write, output_set

        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["from", "to", "energy_j", "length_m"])
        for i in range(k):
            for j in range(k):
                if i != j:
                    w.writerow([names[i], names[j], *("" if not math.isfinite(v) else f"{v:.6f}"
                                                      for v in (energy[i][j], length[i][j]))])
        with stage("writing"), output_set():
            with atomic_write(paths[0]) as tmp:
                tmp.write_text(buf.getvalue())
            with atomic_write(paths[1]) as tmp:
                tmp.write_text(json.dumps(obj))
        obj["files"] = [str(p) for p in paths]
    if args.json:
        print_json(obj)
    else:
        print(field_line(field, pcrs))
        width = max(len(n) for n in names)
        print(f"{'energy (MJ)':>{width}}  " + "  ".join(f"{n:>10}" for n in names))
        for i, n in enumerate(names):
            print(f"{n:>{width}}  " + "  ".join(f"{energy[i][j] / 1e6:10.4f}" if math.isfinite(energy[i][j])
                                                  else f"{'-':>10}" for j in range(k)))
        for f in obj.get("files", []):
            print(f"wrote {f}")
    return EXIT_OK
