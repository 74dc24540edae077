"""``ompl-field serve``: the route service (HTTP API and web map) over one field."""

from __future__ import annotations

import argparse
import os
import socket
import sys

from ._common import (EXIT_OK, InputError, add_field_args, announce_compiling, check_positive, load_field,
                      mute_planner_status, quiet_ompl, stage)

#: The line ``serve`` prints on stderr once it listens (tests read the port from it).
LISTENING = "ompl-field: serving {field} on http://{host}:{port}/ (Ctrl-C stops)"


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("serve", help="the route service: an HTTP API (JSON, lon/lat) and a web map of the field")
    add_field_args(p)
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1: this machine only; 0.0.0.0 for every interface)")
    p.add_argument("--port", type=int, default=8000, help="port (default 8000; 0: any free port)")
    p.add_argument("--workers", type=int, default=None,
                   help="routes planned at once (default: the cores, at most 8)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--processes", dest="processes", action="store_true", default=True,
                      help="plan routes in --workers processes forked once the field is loaded (the default: each "
                           "shares the field, and the Python parts of a route run in parallel too)")
    mode.add_argument("--threads", dest="processes", action="store_false",
                      help="plan routes in --workers threads of the server's own process instead")
    p.add_argument("--time-limit", type=float, default=10.0,
                   help="seconds a request may wait and plan at most (default 10); past it 503 or 504")
    p.add_argument("--queue", type=int, default=64,
                   help="requests that may wait for a worker (default 64); past it 503 at once")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        import uvicorn

        from ..serve.app import create_app
    except ImportError as exc:
        raise InputError(f"serve needs the serve extra: pip install \"ompl-field[serve]\" ({exc})") from None
    from ..errors import FieldError
    from ..serve import RouteService
    from ..vehicles import VEHICLES

    check_positive(args.time_limit, "--time-limit", "seconds")
    workers = args.workers if args.workers is not None else min(8, os.cpu_count() or 1)
    if workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    if args.queue < 0:
        raise InputError(f"--queue must be 0 or more, got {args.queue}")
    if not 0 <= args.port <= 65535:
        raise InputError(f"--port must be in 0..65535, got {args.port}")
    if args.vehicle not in VEHICLES:
        raise InputError(f"--vehicle {args.vehicle!r}: serve takes a preset's name "
                         f"({', '.join(VEHICLES)}), the page's default vehicle")
    quiet_ompl()
    mute_planner_status()
    announce_compiling()
    with stage("reading rasters"):
        field = load_field(args)
    try:
        service = RouteService(field, time_limit=args.time_limit, default_vehicle=args.vehicle)
    except FieldError as exc:
        raise InputError(str(exc)) from None
    sock = _bind(args)  # before the workers are forked: a port in use is refused first
    app = create_app(service, workers=workers, queue=args.queue, processes=args.processes,
                     close_in_workers=(sock.fileno(),))
    config = uvicorn.Config(app, host=args.host, port=args.port, log_level="warning", access_log=False,
                            limit_concurrency=workers + args.queue + 64, h11_max_incomplete_event_size=16384,
                            timeout_keep_alive=5)
    server = uvicorn.Server(config)
    host, port = sock.getsockname()[:2]
    print(LISTENING.format(field=field.name, host=host, port=port), file=sys.stderr, flush=True)
    server.run(sockets=[sock])
    return EXIT_OK


def _bind(args: argparse.Namespace) -> socket.socket:
    """The listening socket, bound before the server starts (a port in use is one line, exit 2)."""
    try:
        sock = socket.socket(socket.AF_INET6 if ":" in args.host else socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((args.host, args.port))
        sock.listen(2048)  # connections made once the line is printed wait for the server to start
    except OSError as exc:
        raise InputError(f"--host {args.host} --port {args.port}: cannot listen there ({exc.strerror})") from None
    sock.set_inheritable(True)
    return sock
