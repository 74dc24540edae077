"""What every command shares: exit codes, input errors, the field arguments, point parsing."""

from __future__ import annotations

import argparse
import logging
import math
import os
import re
import sys
from pathlib import Path
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, Callable, Iterator, NoReturn, Optional, Sequence, overload

if TYPE_CHECKING:
    from ..errors import GridTooLargeError
    from ..terrain import FieldModel

__all__ = ["EXIT_OK", "EXIT_ERROR", "EXIT_INPUT", "EXIT_NOROUTE", "EXIT_INTERRUPTED", "InputError",
           "ArgumentParser", "normalise_argv", "check_positive", "mute_planner_status",
           "parse_xy", "points_crs", "info_points_crs", "read_point", "field_info", "field_line", "add_verbose",
           "planner_arg", "add_field_args", "load_field", "quiet_ompl", "write_route_outputs", "print_json",
           "progress_bar", "stage", "PROGRESS_DELAY_ENV", "check_outputs", "check_route_out", "input_files",
           "announce_compiling", "COMPILING_NOTICE"]

EXIT_OK, EXIT_ERROR, EXIT_INPUT, EXIT_NOROUTE, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


class InputError(Exception):
    """Bad command-line input (exit 2)."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse with a one-line error (exit 2): the usage is one ``-h`` away."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} -h)\n")


#: Flags whose value is a point ``X,Y`` that may start with a minus sign.
POINT_FLAGS = ("--start", "--goal", "--source", "--via")
_NEGATIVE = re.compile(r"^-\s*(\d|\.\d)")


def normalise_argv(argv: Optional[Sequence[str]] = None) -> list:
    """``--start -1,-2`` as ``--start=-1,-2`` (argparse takes a value that starts with a
    minus sign and is not a plain number for a flag); everything else unchanged."""
    argv = list(sys.argv[1:] if argv is None else argv)
    out: list = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a == "--":
            out += argv[i:]
            break
        if a in POINT_FLAGS and i + 1 < len(argv) and _NEGATIVE.match(argv[i + 1]):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


@overload
def check_positive(value: float, flag: str, unit: str, inf: bool = False) -> float: ...


@overload
def check_positive(value: None, flag: str, unit: str, inf: bool = False) -> None: ...


def check_positive(value: Optional[float], flag: str, unit: str, inf: bool = False) -> Optional[float]:
    """A flag's value that must be a positive number, finite unless ``inf`` (None passes)."""
    if value is not None and not (value > 0 and (math.isfinite(value) or (inf and value == math.inf))):
        raise InputError(f"{flag} must be a positive{'' if inf else ' finite'} number of {unit}, got {value:g}")
    return value


class _PlannerStatusFilter(logging.Filter):
    """Drops the planner's own status warning (``EnergyAStar._status``): the command
    reports the same outcome in its last line, so it would be printed twice."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not (record.module == "planner" and record.funcName == "_status")


_STATUS_FILTER = _PlannerStatusFilter()


def mute_planner_status() -> None:
    """For commands that turn a planner failure into their last line (plan, demo): on
    the package's logger and on the handlers (records of a child logger reach those)."""
    for f in [logging.getLogger("ompl_field"), *logging.getLogger().handlers]:
        if _STATUS_FILTER not in f.filters:
            f.addFilter(_STATUS_FILTER)


def _is_demo(field: Any) -> bool:
    return field is not None and getattr(field, "name", "").startswith("jacksboro-demo")


def points_crs(args: argparse.Namespace, field: Any) -> Any:
    """The CRS of the points on the command line and in CSV targets: ``--crs``, else the
    DEM file's own CRS (lon/lat for a geographic DEM; the demo: its working CRS)."""
    from ..crs import as_crs

    if getattr(args, "crs", None):
        return as_crs(args.crs, "--crs")
    return field.source_crs if field.source_crs is not None else field.crs


def read_point(args: argparse.Namespace, field: Any, text: str, flag: str) -> tuple[float, float]:
    """``--start``/``--goal`` as working-CRS coordinates on a passable cell: a demo point
    name, or X,Y in :func:`points_crs` (errors show the point and bounds in that CRS)."""
    from ..problem import check_point, place_point

    if _is_demo(field) and text.strip().upper() in _demo_names():
        xy = parse_xy(text, flag, field)
        check_point(field, xy, flag)  # inside the raster, passable; the error names the flag
        return xy
    xy = parse_xy(text, flag, field)
    x, y = place_point(field, xy, flag, points_crs(args, field))[:2]
    return x, y


def _demo_names() -> dict[str, tuple[float, float]]:
    from .. import datasets

    return datasets.DEMO_POINTS


def field_info(field: Any, pcrs: Any = None) -> dict:
    """The ``field`` member of every command's JSON: name, working CRS (the one the
    outputs' x, y are in), the DEM's own CRS, the CRS points were read in, cell size,
    shape and bounds (working CRS)."""
    from ..crs import crs_label, field_crs_label

    source = field_crs_label(field, "source_crs")
    return {"name": field.name, "crs": field_crs_label(field, "crs"), "source_crs": source,
            "points_crs": crs_label(pcrs) if pcrs is not None else source,
            "cell_size": field.cell_size, "shape": list(field.shape), "bounds": list(field.bounds)}


def info_points_crs(args: argparse.Namespace, field: Any) -> Any:
    """:func:`points_crs` for :func:`field_info`, or None where that is ``field.source_crs``,
    which field_info names from the field's kept label (no CRS made, no rasterio import)."""
    from ..crs import field_crs_label

    if getattr(args, "crs", None) or field_crs_label(field, "source_crs") is None:
        return points_crs(args, field)
    return None


def field_line(field: Any, pcrs: Any = None) -> str:
    """The summary's first line: the field, its working CRS and the CRS of the points."""
    i = field_info(field, pcrs)
    src = f", read from {i['source_crs']}" if i["source_crs"] != i["crs"] else ""
    unit = getattr(field, "vertical_units", None)  # set where the DEM's heights were not in metres
    units = "" if unit is None else (f"; elevations in {unit.replace('foot', 'feet') if 'foot' in unit else unit + 's'},"
                                     f" converted to metres")
    return (f"field {i['name']}: {i['shape'][0]}x{i['shape'][1]} cells of {i['cell_size']:g} m, "
            f"working CRS {i['crs']}{src}; points in {i['points_crs']}{units}")


def parse_xy(text: str, flag: str, field: Any = None) -> tuple[float, float]:
    """X,Y (in the points' CRS); with the demo field also a demo point name (A..I)."""
    if _is_demo(field):
        from .. import datasets

        if text.strip().upper() in datasets.DEMO_POINTS:
            return datasets.demo_points(field)[text.strip().upper()]
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        names = " or a demo point A..I" if _is_demo(field) else ""
        raise InputError(f"{flag} must be X,Y (lon,lat for a geographic DEM, or in --crs){names}, "
                         f"got {text!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputError(f"{flag} must be finite X,Y, got {text!r}")
    return x, y


def add_field_args(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--demo", action="store_true", help="use the embedded Jacksboro demo terrain")
    g.add_argument("--dem", type=Path, help="DEM GeoTIFF (any CRS; a geographic one is planned on in its UTM zone)")
    p.add_argument("--landcover", type=Path, help="landcover GeoTIFF of class codes (with --dem; aligned to the DEM)")
    p.add_argument("--friction", default=None, metavar="TABLE",
                   help="landcover code -> friction: paper | worldcover | nlcd | a .json/.toml table (default paper; "
                        "see the README's class tables)")
    p.add_argument("--cell-size", type=float, default=None,
                   help="resample to this cell size in metres (demo default 90)")
    p.add_argument("--vehicle", default="medium",
                   help="vehicle preset ('ompl-field vehicles' lists them) or profile file (default medium)")
    p.add_argument("--crs", default=None, metavar="CRS",
                   help="CRS of the points given on the command line and in CSV targets, e.g. EPSG:4326 "
                        "(default: the DEM file's own CRS, lon/lat for a geographic DEM; GeoJSON targets "
                        "are RFC 7946 lon/lat unless the file names a crs)")
    p.add_argument("--barriers", type=Path, default=None, metavar="FILE",
                   help="GeoJSON (RFC 7946, lon/lat) of LineString and Polygon barriers: every cell they touch is "
                        "impassable")


def planner_arg(valid: Sequence[str], flag: str) -> Callable[[str], str]:
    """An argparse ``type`` giving the canonical name of a planner configuration
    (``NAME`` or ``NAME[param=value,...]``, the name in any letter case or an alias, see
    ``ompl-field planners``) of one of the planners ``valid``."""

    def convert(text: str) -> str:
        from ..benchmark.configs import parse_config
        from ..errors import FieldError

        try:
            return parse_config(text, valid, flag).name
        except FieldError as exc:  # argparse names the flag first
            msg = str(exc)
            raise argparse.ArgumentTypeError(msg[len(flag) + 2:] if msg.startswith(f"{flag}: ") else msg) from None

    convert.__name__ = "planner"
    return convert


def add_verbose(p: argparse.ArgumentParser, top: bool = False) -> None:
    """``-v`` on the top-level parser and on every subcommand (``ompl-field plan -v``)."""
    p.add_argument("-v", "--verbose", action="store_true", default=False if top else argparse.SUPPRESS,
                   help="log progress to stderr (OMPL's log too)")


def demo_field(cell_size: Optional[float]) -> FieldModel:
    """The demo field at ``--cell-size`` (default 90 m), refused before it is built when
    the value is not a positive number or the grid would not fit in memory."""
    from .. import datasets
    from ..errors import GridTooLargeError
    from ..memory import check_grid_memory

    cs = 90.0 if cell_size is None else check_positive(cell_size, "--cell-size", "metres")
    if cs != 90.0:
        left, bottom, right, top = datasets.demo_field(90.0).bounds  # cached; the extent at any cell size
        rows, cols = math.ceil((top - bottom) / cs), math.ceil((right - left) / cs)
        if rows < 2 or cols < 2:
            from .._rasterio_io import too_few_cells

            raise InputError(f"--cell-size {cs:g}: demo terrain: "
                             f"{too_few_cells(cs, rows, cols, right - left, top - bottom)}")
        try:
            check_grid_memory(rows, cols, cs, "demo terrain")
        except GridTooLargeError as exc:
            raise InputError(_too_large(exc, True)) from None
    return datasets.demo_field(cs)


def _too_large(exc: GridTooLargeError, given: bool) -> str:
    """The memory refusal in the flags' terms."""
    from ..memory import format_bytes, too_large_hint

    fit = too_large_hint(exc.fitting_cell_size, exc.source_cells, exc.ulimit_kib, "--cell-size",
                         "the source raster alone does not fit (crop it)")
    under = f" under {exc.limit}" if exc.ulimit_kib else ""
    return (f"{f'--cell-size {exc.cell_size:g}: ' if given else ''}{exc.name}: a {exc.rows}x{exc.cols} grid of "
            f"{exc.cell_size:g} m cells needs about {format_bytes(exc.needed)} of memory to plan on, but only "
            f"{format_bytes(exc.available)} is available{under}; {fit}")


def load_field(args: argparse.Namespace) -> FieldModel:
    """The field of ``--demo`` or ``--dem``/``--landcover``, with ``--barriers`` burnt in."""
    field = _load_field(args)
    if getattr(args, "barriers", None) is not None:
        from ..barriers import burn_barriers

        field = burn_barriers(field, args.barriers)
    return field


def _load_field(args: argparse.Namespace) -> FieldModel:
    from ..errors import GridTooLargeError
    from ..terrain import FieldModel

    check_positive(args.cell_size, "--cell-size", "metres")
    if args.demo:
        for flag, val in (("--landcover", args.landcover), ("--friction", args.friction)):
            if val is not None:
                raise InputError(f"{flag} applies to --dem; the demo terrain has its own landcover and friction")
        return demo_field(args.cell_size)
    if args.landcover is None:
        raise InputError("--landcover is required with --dem")
    try:
        return FieldModel.from_files(args.dem, args.landcover, friction="paper" if args.friction is None else args.friction,
                                     cell_size=args.cell_size)
    except GridTooLargeError as exc:
        raise InputError(_too_large(exc, args.cell_size is not None)) from None


#: the OMPL output handler of ``-v``, kept alive here (OMPL holds only a raw pointer)
_OMPL_STDERR: list = []


def quiet_ompl() -> None:
    """OMPL's log: errors only, or with ``-v`` (the package's logger at INFO) its info too."""
    import ompl.util as ou

    verbose = logging.getLogger("ompl_field").isEnabledFor(logging.INFO)
    if verbose and not _OMPL_STDERR and Path("/dev/stderr").exists():
        # OMPL's own handler prints its information on stdout, where --json's object goes
        _OMPL_STDERR.append(ou.OutputHandlerFile("/dev/stderr"))
        ou.useOutputHandler(_OMPL_STDERR[0])
    ou.setLogLevel(ou.LogLevel.LOG_INFO if verbose else ou.LogLevel.LOG_ERROR)


#: The line printed before the first compilation of the kernels (a cold numba cache).
COMPILING_NOTICE = ("compiling the planning kernels for this machine: once after an install or upgrade, about "
                    "1-3 minutes in all (later runs load them from numba's cache in under a second)")


def announce_compiling() -> None:
    """Print :data:`COMPILING_NOTICE` on stderr before numba's first compilation in this
    process, if one happens (a command that finds every kernel cached prints nothing)."""
    from ..compiling import on_first_compile

    on_first_compile(lambda: print(COMPILING_NOTICE, file=sys.stderr, flush=True))


#: The flags whose value may name an input file of the command.
INPUT_FLAGS = ("dem", "landcover", "friction", "vehicle", "targets", "config", "barriers", "points")


def input_files(args: argparse.Namespace) -> list[tuple[Path, str]]:
    """The input files named on the command line (those that exist), as ``(path, flag)``."""
    import os

    out = []
    for name in INPUT_FLAGS:
        v = getattr(args, name, None)
        if isinstance(v, (str, Path)) and str(v) and os.path.lexists(v):
            out.append((Path(v), f"--{name}" if name != "config" else "CONFIG"))
    return out


def check_outputs(args: argparse.Namespace, outputs: Sequence[tuple[Sequence[Optional[Path]], str]],
                  inputs: Sequence[tuple[Path, str]] = ()) -> None:
    """Every output the command will write (``[(paths, flag)]``, the derived names too:
    a route's CSV and PNG, bench's proxy log, the plots of a prefix), checked before
    anything is loaded or planned: none is one of the command's inputs (by path or by
    file, so links are caught too; :func:`input_files` and ``inputs``), none is named
    twice, each is nothing yet or a regular file in a folder that takes a new file."""
    from ..errors import FieldError
    from ..output_files import clear_protected, protect_inputs
    from ..outputs import check_writable

    clear_protected()  # this command's inputs only (main() may run several in one process)
    protect_inputs([*input_files(args), *inputs])  # also refused when the set is committed
    seen: dict[str, str] = {}
    for paths, flag in outputs:
        for p in paths:
            if p is None:
                continue
            key = str(Path(p).resolve())
            if key in seen:
                raise FieldError(f"cannot write {p} ({flag}): the command writes another of its outputs to the "
                                 f"same file ({seen[key]})")
            seen[key] = f"{flag} {p}"
            check_writable([p], flag)


def check_route_out(args: argparse.Namespace) -> None:
    """``--out`` (a GeoJSON with its CSV, GPX and PNGs beside it), in a folder that exists: see :func:`check_outputs`."""
    from ..export import route_set_paths

    if args.out and not os.path.lexists(Path(args.out).parent):  # a typo in a folder name must not make it
        raise InputError(f"--out {args.out}: the folder {Path(args.out).parent} does not exist")
    check_outputs(args, [(route_set_paths(args.out) if args.out else [], "--out")])


def write_route_outputs(field: FieldModel, routes: Sequence[tuple[Any, ...]], geojson: Path, title: str,
                        ends: tuple[str, str] = ("start", "goal")) -> list[str]:
    """``geojson`` and the CSV, GPX, map and profile beside it, for ``[(name, Route, ...)]``;
    all or none. ``ends`` names the start and goal on the map and as GPX waypoints."""
    from ..export import write_route_set

    return write_route_set(field, [(n, r) for n, r, *_ in routes], geojson, title=title, ends=ends)


def print_json(obj: Any, out: Optional[Any] = None) -> None:
    import json
    import sys

    from ..export import to_jsonable

    print(json.dumps(to_jsonable(obj)), file=out or sys.stdout)


#: Seconds of work before the progress bar appears (default 2; the tests set 0).
PROGRESS_DELAY_ENV = "OMPL_FIELD_PROGRESS_DELAY"


@contextmanager
def progress_bar(args: argparse.Namespace) -> Iterator[None]:
    """A progress bar on stderr for the ``with`` block, only when stderr is a terminal and
    ``-v`` is off (its log lines are the progress then), drawn once the work has lasted
    2 s (``$OMPL_FIELD_PROGRESS_DELAY``) and cleared when the block ends, so the result
    lines follow on a clean line. Ctrl-C silences it (``_interrupt.interrupted_exit``)."""
    import os

    from ..progress import TerminalBar, reporting

    if getattr(args, "verbose", False) or not sys.stderr.isatty():
        yield
        return
    try:
        delay = float(os.environ.get(PROGRESS_DELAY_ENV, "2"))
    except ValueError:
        delay = 2.0
    with reporting(TerminalBar(sys.stderr, delay=delay)):
        yield


@contextmanager
def stage(name: str) -> Iterator[None]:
    """One stage of a command (``"reading rasters"``, ``"planning"``, ``"writing"``): a
    one-unit stage for the progress bar around the block, and with ``-v`` a log line when
    it starts and one with its seconds when it ends (none when it raises: the error's line
    is the last)."""
    import time

    from ..progress import report

    log = logging.getLogger("ompl_field.cli")
    log.info("%s ...", name)
    t0 = time.perf_counter()
    report(name, 0, 1)
    try:
        yield
    finally:
        report(name, 1, 1)
    log.info("%s: %.3f s", name, time.perf_counter() - t0)
