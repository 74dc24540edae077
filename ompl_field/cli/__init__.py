"""Command line: ompl-field demo | plan | tour | bench | planners | campaign | report | vehicles.

One module per command (``add_parser(sub)`` and ``run(args)``); the library modules know
nothing of argparse. Exit codes: 0 success, 2 bad input (one line on stderr), 3 no route
for this vehicle, 130 interrupted, 1 anything else. ``--json`` prints one JSON object on
stdout.
"""

from __future__ import annotations

import argparse
import gc
import logging
import os
import signal
import sys
import threading
import traceback
from typing import Callable, Optional, Sequence

from . import bench, campaign, demo, plan, report, tour, vehicles
from ._common import EXIT_ERROR, EXIT_INPUT, EXIT_INTERRUPTED, EXIT_NOROUTE, EXIT_OK, InputError
from ._common import ArgumentParser, add_verbose, normalise_argv

__all__ = ["main", "entry", "build_parser", "InputError", "EXIT_OK", "EXIT_ERROR", "EXIT_INPUT", "EXIT_NOROUTE",
           "EXIT_INTERRUPTED"]

COMMANDS = (demo, plan, tour, bench, campaign, report, vehicles)


def build_parser() -> argparse.ArgumentParser:
    ap = ArgumentParser(prog="ompl-field", description=(__doc__ or "").splitlines()[0])
    add_verbose(ap, top=True)
    ap.add_argument("--version", action=_Version, nargs=0, help="show the version and exit")
    sub = ap.add_subparsers(dest="command", required=True)
    for mod in COMMANDS:
        mod.add_parser(sub)
    for p in sub.choices.values():  # -v after the subcommand too
        add_verbose(p)
    return ap


class _Version(argparse.Action):
    """``--version``, the installed package's version looked up only when asked for
    (importlib.metadata is slow to import)."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: object,
                 option_string: Optional[str] = None) -> None:
        from .. import __version__

        print(f"ompl-field {__version__}")  # on stdout, as argparse's own version action
        parser.exit()


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run one command; returns its exit code (for in-process callers; the console script
    is :func:`entry`). Ctrl-C while the command runs ends the process: see ``_interrupt``."""
    return _main(argv)


def _main(argv: Optional[Sequence[str]], parsed: Optional[Callable[[], None]] = None) -> int:
    """:func:`main`, calling ``parsed()`` once the parser is built (the command modules and
    what they import, numba and OMPL, are loaded) and the arguments parsed."""
    ap = build_parser()
    args = ap.parse_args(normalise_argv(argv))
    if parsed is not None:
        parsed()
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="ompl-field: %(message)s", stream=sys.stderr)
    from ..errors import FieldError, NoRouteError
    from ._interrupt import run_interruptibly
    from ._messages import capture_third_party, folded

    capture_third_party(bool(args.verbose))  # GDAL's, PROJ's, rasterio's, Dask's: in our line

    try:
        return int(run_interruptibly(args.func, args) or 0)
    except NoRouteError as exc:
        print(f"ompl-field: no route: {exc}{folded()}", file=sys.stderr)
        return EXIT_NOROUTE
    except (FieldError, InputError) as exc:
        print(f"ompl-field: error: {exc}{folded()}", file=sys.stderr)
        return EXIT_INPUT
    except TimeoutError as exc:
        print(f"ompl-field: out of time: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print("ompl-field: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # anything else: one line, exit 1 (with -v after its traceback)
        if args.verbose:
            traceback.print_exc(file=sys.stderr)
        print(f"ompl-field: internal error: {type(exc).__name__}: {exc}{folded()}", file=sys.stderr)
        return EXIT_ERROR


def _imports_done() -> None:
    """The cyclic garbage collector back on (:func:`entry` holds it while the modules are
    imported), with what the imports made (about 100,000 objects, numba's above all, that
    live until the process leaves) set aside, so that no collection walks them again."""
    gc.freeze()
    gc.enable()


def entry(argv: Optional[Sequence[str]] = None) -> None:
    """The ``ompl-field`` console script and ``python -m ompl_field.cli``: :func:`main`,
    then leave at once, so that nothing (nanobind's "leaked instances" report at
    interpreter exit) is printed after the command's last line. The cyclic garbage
    collector is held while the command's modules are imported: their objects live until
    the process leaves, and its passes over them took ``plan --demo`` 0.085 s of its 0.8 s
    (0.025 s with them held and then frozen, :func:`_imports_done`)."""
    from ._interrupt import flush_std_streams, interrupted_exit

    if threading.current_thread() is threading.main_thread():
        # from the start: Ctrl-C while the package's heavy modules (OMPL, numba) are
        # imported and the arguments parsed is one line and exit 130 too
        signal.signal(signal.SIGINT, lambda *_: interrupted_exit())
    held = gc.isenabled()
    if held:
        gc.disable()
    try:
        code = _main(argv, _imports_done if held else None)
    except SystemExit as exc:  # argparse: --help, usage errors
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else EXIT_INPUT)
        if not isinstance(exc.code, (int, type(None))):
            print(exc.code, file=sys.stderr)
    except KeyboardInterrupt:  # while parsing, before the command's handler is installed
        interrupted_exit()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the command is over: only leaving remains
    flush_std_streams()
    os._exit(code)
