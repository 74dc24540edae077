"""What every command shares: exit codes, input errors, the field arguments, point parsing."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Optional

__all__ = ["EXIT_OK", "EXIT_ERROR", "EXIT_INPUT", "EXIT_NOROUTE", "EXIT_INTERRUPTED", "InputError",
           "parse_xy", "add_field_args", "load_field", "quiet_ompl", "write_route_outputs", "print_json"]

EXIT_OK, EXIT_ERROR, EXIT_INPUT, EXIT_NOROUTE, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


class InputError(Exception):
    """Bad command-line input (exit 2)."""


def _is_demo(field: Any) -> bool:
    return field is not None and getattr(field, "name", "").startswith("jacksboro-demo")


def parse_xy(text: str, flag: str, field: Any = None) -> tuple[float, float]:
    """X,Y in map units; with the demo field also a demo point name (A..I)."""
    if _is_demo(field):
        from .. import datasets

        if text.strip().upper() in datasets.DEMO_POINTS:
            return datasets.demo_points(field)[text.strip().upper()]
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        names = " or a demo point A..I" if _is_demo(field) else ""
        raise InputError(f"{flag} must be X,Y in map units{names}, got {text!r}") from None
    return x, y


def add_field_args(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--demo", action="store_true", help="use the embedded Jacksboro demo terrain")
    g.add_argument("--dem", type=Path, help="DEM GeoTIFF")
    p.add_argument("--landcover", type=Path, help="landcover GeoTIFF (with --dem)")
    p.add_argument("--friction", default="paper", help="paper | worldcover | a .json/.toml table (default paper)")
    p.add_argument("--cell-size", type=float, default=None,
                   help="resample to this cell size in metres (demo default 90)")
    p.add_argument("--vehicle", default="medium", help="vehicle preset or profile file (default medium)")


def load_field(args: argparse.Namespace):
    from .. import datasets
    from ..terrain import FieldModel

    if args.demo:
        return datasets.demo_field(args.cell_size or 90.0)
    if args.landcover is None:
        raise InputError("--landcover is required with --dem")
    return FieldModel.from_files(args.dem, args.landcover, friction=args.friction, cell_size=args.cell_size)


def quiet_ompl() -> None:
    import ompl.util as ou

    ou.setLogLevel(ou.LogLevel.LOG_ERROR)


def write_route_outputs(field, routes, geojson: Path, title: str) -> list[str]:
    """``geojson`` and the CSV and PNG beside it, for ``[(name, Route, ...)]``; all or none."""
    from ..export import write_route_set

    return write_route_set(field, [(n, r) for n, r, *_ in routes], geojson, title=title)


def print_json(obj: Any, out: Optional[Any] = None) -> None:
    import json
    import sys

    from ..export import _jsonable

    print(json.dumps(_jsonable(obj)), file=out or sys.stdout)
