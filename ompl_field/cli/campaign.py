"""``ompl-field campaign CONFIG``: a benchmark campaign on a Dask cluster, resumable."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ._common import EXIT_ERROR, EXIT_OK, InputError, check_outputs, print_json, quiet_ompl


def add_parser(sub: Any) -> None:
    p = sub.add_parser("campaign", help="run (or resume) a benchmark campaign from a TOML/YAML file on Dask")
    p.add_argument("config", type=Path, help="campaign file (.toml; .yaml/.yml with PyYAML)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address tcp://host:port (default: a LocalCluster)")
    p.add_argument("--workers", type=int, default=2,
                   help="LocalCluster worker processes, one task each (default 2; 0: one task at a time, no Dask)")
    p.add_argument("--db", type=Path, default=None, help="campaign database (default: the file's 'database', "
                                                         "else CONFIG with .db)")
    p.add_argument("--retry-failed", action="store_true", help="run the failed tasks again")
    p.add_argument("--task", action="append", default=None, metavar="KEY",
                   help="run only this task (repeatable), e.g. to reproduce one run")
    p.add_argument("--list", action="store_true", help="list the tasks (key, seed, done or not) and exit")
    p.add_argument("--plots", type=Path, default=None, help="directory for PNG plots")
    p.add_argument("--report", type=Path, default=None, metavar="HTML",
                   help="write the study's report page (as ompl-field report DB --out HTML)")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..benchmark.campaign import load_config

    if args.workers < 0:
        raise InputError(f"--workers must be 0 or more, got {args.workers}")
    if args.scheduler is not None and not args.scheduler.strip():
        raise InputError("--scheduler must be an address such as tcp://host:8786")
    serial = args.workers == 0 and args.scheduler is None and not args.list
    if serial:  # the fork servers' imports and warm-up overlap reading and checking the config
        from ..benchmark.campaign.runner import SERIAL_SERVERS
        from ..benchmark.campaign.worker import close_server, start_server

        start_server(SERIAL_SERVERS)
        try:
            return _run(args, load_config(args.config, database=args.db))
        finally:
            close_server()
    return _run(args, load_config(args.config, database=args.db))


def _run(args: argparse.Namespace, cfg: Any) -> int:
    from ..benchmark.campaign import CampaignDB, run_campaign

    if args.list:
        done = set()
        if cfg.database.exists():
            store = CampaignDB(cfg.database)
            done = store.finished()
            store.close()
        rows = [{"key": t["key"], "seed": t["seed"], "finished": t["key"] in done} for t in cfg.tasks()]
        try:
            if args.json:
                print_json({"tasks": rows, "db": str(cfg.database)})
            else:
                for r in rows:
                    print(f"{'done' if r['finished'] else '-':<5} {r['seed']:>10}  {r['key']}")
            sys.stdout.flush()
        except BrokenPipeError:  # `--list | head`: the reader has what it wanted
            _stdout_to_devnull()
        return EXIT_OK
    _check_campaign_outputs(args, cfg)  # (--list writes nothing)
    if args.plots is not None:  # before any task runs, not after them all
        from ..outputs import check_writable

        check_writable([args.plots / "campaign-ratio.png"], "--plots")
    if args.report is not None:
        from ..outputs import check_writable

        check_writable([args.report], "--report")
    quiet_ompl()
    res = run_campaign(cfg, scheduler=args.scheduler, workers=args.workers, retry_failed=args.retry_failed,
                       progress=sys.stderr.isatty() and not args.json, only=args.task)
    files = res.plot(args.plots) if args.plots else []
    if args.report is not None and res.rows:
        from ..benchmark.report import write_report

        files.append(write_report(res.db, args.report))
    failures = [{"key": r["key"], "reason": r["reason"]} for r in res.rows if r["status"] == "failed"]
    out = {"db": res.db, "tasks": res.total, "resumed": res.skipped, "ran": res.ran, "failed": res.failed,
           "lost": res.lost, "summary": res.summary(), "files": files,
           "failures": failures}
    if args.json:
        print_json(out)
    else:
        print(res.table())
        for f in failures:
            print(f"failed: {f['key']}: {f['reason']}")
        print(f"{res.db}: {res.total} tasks, {res.skipped} done before, {res.ran} run now ({res.failed} failed)")
        for f in files:
            print(f"wrote {f}")
    if res.lost:
        why = res.why_lost or "workers died or the scheduler was lost"
        print(f"ompl-field: campaign incomplete: {res.lost} tasks not run ({why}); "
              "run the same command again to resume", file=sys.stderr)
        return EXIT_ERROR
    return EXIT_OK


def _stdout_to_devnull() -> None:
    """After a closed pipe: what is left of stdout goes nowhere (no second error at exit)."""
    import os

    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


def _check_campaign_outputs(args: argparse.Namespace, cfg: Any) -> None:
    """The database and the plots' folder are none of the campaign's inputs (the campaign
    file, the rasters and files it names) and neither is a device, a FIFO or a link."""
    from ..errors import FieldError
    from ..output_files import why_not_replaceable

    inputs = [(Path(p.field[k]), f"{args.config}: fields {k}") for p in cfg.problems for k in ("dem", "landcover")
              if k in p.field]
    check_outputs(args, [([cfg.database], "--db" if args.db is not None else f"{args.config}: database")], inputs)
    if args.plots is not None:
        reason = why_not_replaceable(args.plots) if not args.plots.is_dir() else None
        if reason:
            raise FieldError(f"cannot write plots into {args.plots} (--plots): {reason}")
