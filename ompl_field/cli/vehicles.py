"""``ompl-field vehicles``: the vehicle presets."""

from __future__ import annotations

import argparse

from ._common import EXIT_OK, print_json


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("vehicles", help="list the vehicle presets")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..vehicles import VEHICLES

    if args.json:
        print_json({n: v.as_dict() for n, v in VEHICLES.items()})
        return EXIT_OK
    print(f"{'name':<28}{'ascent':>8}{'descent':>8}{'cross':>7}{'inner m':>9}{'outer m':>9}{'r_min m':>9}{'mass kg':>9}")
    for n, v in VEHICLES.items():
        print(f"{n:<28}{v.max_ascent_deg:>8g}{v.max_descent_deg:>8g}{v.max_cross_slope_deg:>7g}"
              f"{v.inner_ring_m:>9.3f}{v.outer_ring_m:>9.3f}{v.min_turning_radius_m:>9.3f}{v.mass_kg:>9g}")
    return EXIT_OK
