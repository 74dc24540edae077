"""``ompl-field report``: a study's database as one static HTML page."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import EXIT_OK, print_json


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("report", help="a study's database (bench --db, campaign) as one static HTML page")
    p.add_argument("db", type=Path, help="the study's SQLite database")
    p.add_argument("--out", type=Path, default=Path("report.html"), help="the page (default report.html)")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..benchmark.report import write_report
    from ..outputs import check_writable

    check_writable([args.out], "--out")
    path = write_report(args.db, args.out)
    if args.json:
        print_json({"command": "report", "db": str(args.db), "files": [path]})
    else:
        print(f"wrote {path}")
    return EXIT_OK
