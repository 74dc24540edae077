"""Shared bits of the paper-reproduction scripts (not part of the package)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import ompl.util as ou

import ompl_field as of
from ompl_field.export import to_jsonable, write_json

ou.setLogLevel(ou.LogLevel.LOG_ERROR)


def parser(doc: str, out: str) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=doc.strip().splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("examples-out") / out, help="folder for figures and JSON")
    ap.add_argument("--cell-size", type=float, default=90.0, help="demo terrain cell size, m (default 90)")
    ap.add_argument("--vehicle", default="medium")
    return ap


def demo(cell_size: float):
    field = of.datasets.demo_field(cell_size)
    print(f"# {field!r}; landcover is synthetic (derived from the terrain), so figures are ours, "
          f"not the paper's", file=sys.stderr)
    return field, of.datasets.demo_points(field)


def save_json(obj, path: Path) -> str:
    write_json(obj, path)
    return str(path)


def emit(obj) -> None:
    print(json.dumps(to_jsonable(obj)), flush=True)
