"""Shared bits of the paper-reproduction scripts (not part of the package)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import ompl.util as ou

import ompl_field as of
from ompl_field.export import _jsonable, write_json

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


def route_table(routes, reference: str | None) -> str:
    """Table 4 rows per route, with the energy saved against ``reference``."""
    ref = next((r for n, r, _ in routes if n == reference), None)
    classes = sorted({c for _, r, _ in routes for c in r.length_by_class_m})
    head = f"{'method':<30}{'length m':>10}" + "".join(f"{c + ' m':>10}" for c in classes) + \
        f"{'ascent m':>10}{'descent m':>10}{'flat m':>10}{'energy J':>12}{'saved':>8}{'viol':>6}{'time s':>8}"
    lines = [head, "-" * len(head)]
    for n, r, dt in routes:
        saved = f"{r.saving_vs(ref):.1f}%" if ref is not None and n != reference else "/"
        lines.append(f"{n:<30}{r.length_m:>10.1f}" + "".join(f"{r.length_by_class_m.get(c, 0.0):>10.1f}" for c in classes)
                     + f"{r.ascent_m:>10.1f}{r.descent_m:>10.1f}{r.flat_m:>10.1f}{r.energy_j:>12.4g}{saved:>8}"
                     f"{r.slope_violations + r.turn_violations:>6}{dt:>8.3f}")
    return "\n".join(lines)


def save_json(obj, path: Path) -> str:
    write_json(obj, path)
    return str(path)


def emit(obj) -> None:
    print(json.dumps(_jsonable(obj)), flush=True)
