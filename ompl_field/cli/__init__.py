"""Command line: ompl-field compile | demo | plan | tour | reach | matrix | bench | planners | campaign |
report | vehicles | serve | qgis-plugin-path.

One module per command (``add_parser(sub)`` and ``run(args)``); the library modules know
nothing of argparse. Exit codes: 0 success, 2 bad input (one line on stderr), 3 no route
for this vehicle, 130 interrupted (SIGINT, Ctrl-C), 143 terminated (SIGTERM), 1 anything
else (an output set that could not be renamed into place, and was restored, among it).
``--json`` prints one JSON object on stdout.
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

from . import bench, campaign, compiling, demo, matrix, plan, qgis, reach, report, serve, tour, vehicles
from ._common import EXIT_ERROR, EXIT_INPUT, EXIT_INTERRUPTED, EXIT_NOROUTE, EXIT_OK, InputError
from ._common import ArgumentParser, add_verbose, normalise_argv

__all__ = ["main", "entry", "build_parser", "InputError", "EXIT_OK", "EXIT_ERROR", "EXIT_INPUT", "EXIT_NOROUTE",
           "EXIT_INTERRUPTED"]

COMMANDS = (compiling, demo, plan, tour, reach, matrix, bench, campaign, report, vehicles, serve, qgis)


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
    from ..memory import START_ADDRESS_SPACE, address_space_limit, format_bytes, virtual_size_bytes

    limit = address_space_limit()
    if limit is not None and limit - virtual_size_bytes() < START_ADDRESS_SPACE:
        # (below this, OpenBLAS's threads print their own failure and end the process)
        print(_too_small_to_start(f"{format_bytes(limit - virtual_size_bytes())} of it is left"), file=sys.stderr)
        return EXIT_INPUT
    try:
        ap = build_parser()
    except (ImportError, OSError, MemoryError, SystemError) as exc:  # (SystemError: a C import that ran out)
        line = _too_small_to_start(f"loading the planner's modules failed: {_first_sentence(exc)}")
        if line is None:
            raise
        print(line, file=sys.stderr)
        return EXIT_INPUT
    args = ap.parse_args(normalise_argv(argv))
    if parsed is not None:
        parsed()
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="ompl-field: %(message)s", stream=sys.stderr)
    from ..errors import FieldError, NoRouteError
    from ..outputs import OutputError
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
    except OutputError as exc:  # the set could not be renamed into place (and was restored)
        print(f"ompl-field: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except TimeoutError as exc:
        print(f"ompl-field: out of time: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print("ompl-field: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # anything else: one line, exit 1 (with -v after its traceback)
        if args.verbose:
            traceback.print_exc(file=sys.stderr)
        if _out_of_memory(exc):  # an allocation refused, or a module not loaded under ulimit -v: exit 2
            loading = isinstance(exc, ImportError) or (isinstance(exc, OSError) and not _out_of_memory_errno(exc))
            line = _too_small_to_start(f"loading a module failed: {_first_sentence(exc)}") if loading else None
            print(line or _out_of_memory_line(exc), file=sys.stderr)
            return EXIT_INPUT
        print(f"ompl-field: internal error: {type(exc).__name__}: {exc}{folded()}", file=sys.stderr)
        return EXIT_ERROR


def _out_of_memory(exc: BaseException) -> bool:
    """A MemoryError, an OSError ENOMEM (an anonymous mapping refused), or under an
    address-space limit a module whose library could not be mapped."""
    import re

    from ..memory import address_space_limit

    if isinstance(exc, MemoryError) or _out_of_memory_errno(exc):
        return True
    return (isinstance(exc, (ImportError, OSError)) and address_space_limit() is not None
            and re.search(r"shared object|map segment|allocate memory", str(exc)) is not None)


def _out_of_memory_errno(exc: BaseException) -> bool:
    import errno

    return isinstance(exc, OSError) and exc.errno == errno.ENOMEM


def _out_of_memory_line(exc: BaseException) -> str:
    """The line of an allocation refused while the command ran (exit 2: the input does not
    fit, as a grid refused by the memory estimate)."""
    from ..memory import memory_limit_text

    what = str(exc).splitlines()[0] if str(exc).strip() else type(exc).__name__
    return (f"ompl-field: error: out of memory ({what}) under {memory_limit_text()}: use a coarser --cell-size, "
            f"fewer targets or a smaller raster")


def _first_sentence(exc: BaseException) -> str:
    text = (str(exc).strip() or "-").splitlines()[0]
    return f"{type(exc).__name__}: {text.split('. ')[0][:160]}"


def _too_small_to_start(why: str) -> Optional[str]:
    """The line for the command's modules failing to load under an address-space limit
    (numba's LLVM and OMPL map several hundred MiB when they load), None without one."""
    from ..memory import address_space_limit, format_bytes

    limit = address_space_limit()
    if limit is None:
        return None
    return (f"ompl-field: error: the address-space limit (ulimit -v) of {format_bytes(limit)} is too small to start "
            f"({why}); numba, "
            f"LLVM, OMPL and GDAL map about 500 MiB when they load")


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
    from ._interrupt import SIGNALS, flush_std_streams, interrupted_exit, signal_exit

    if threading.current_thread() is threading.main_thread():
        # Ctrl-C or SIGTERM while the package's heavy modules (OMPL, numba) are imported
        # and the arguments parsed is one line and its exit code too (the console script
        # and ``python -m`` have had the same from the package's first line, see
        # ompl_field/__init__.py)
        for sig in SIGNALS:
            signal.signal(sig, signal_exit)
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
        for sig in SIGNALS:  # the command is over: only leaving remains
            signal.signal(sig, signal.SIG_IGN)
    flush_std_streams()
    os._exit(code)
