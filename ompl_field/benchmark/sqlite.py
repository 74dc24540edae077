"""The files of a study: the OMPL benchmark log, and its SQLite database (the Planner Arena
format, made by the wheel's ``ompl_benchmark_statistics``) with ompl-field's per-run
figures added to its ``runs`` table."""

from __future__ import annotations

import contextlib
import io
import math
import sqlite3
import subprocess
import sys
import types
from pathlib import Path
from typing import Any, Iterator, Mapping, Optional, Sequence, Union

import ompl.base as ob
import ompl.tools as ot

from ..outputs import atomic_write, registered_child, staged_path
from ..errors import FieldError
from ..planner import EnergyAStar

__all__ = ["DB_COLUMNS", "save_log", "name_planners", "to_sqlite", "add_field_columns"]


def save_log(bm: ot.Benchmark, dest: Union[str, Path], configs: Optional[Sequence[str]] = None,
             planners: Sequence[ob.Planner] = ()) -> str:
    """Write ``bm``'s log to ``dest`` (atomically). With ``configs`` (the configuration
    names of the planners, in the order added) each planner is named by its
    configuration. The parameters of ompl-field's planners among ``planners`` (the
    planners added, in the same order) are recorded as OMPL records a C++ planner's:
    among its ``N common properties``, one ``name = value`` line each, and their names in
    the header's ``Aware of the following parameters:`` line. OMPL's Benchmark cannot
    record them itself: it reads the C++ ``Planner::params()``, which a Python planner
    cannot fill on the ompl 2.0.1 wheel (see :mod:`ompl_field.params`); an OMPL script
    running its own ``ompl.tools.Benchmark`` writes its log with this function to have them."""
    dest = Path(dest)
    declared = [p.params().getParams() if isinstance(p, EnergyAStar) else None for p in planners]
    with atomic_write(dest) as tmp:
        if not bm.saveResultsToFile(str(tmp)):
            raise FieldError(f"OMPL could not write the benchmark log {dest}")
        if configs is not None or any(declared):
            tmp.write_text(name_planners(tmp.read_text(), None if configs is None else list(configs), declared))
    return str(dest)


def name_planners(text: str, configs: Optional[list[str]], declared: Sequence[Optional[Mapping[str, str]]] = ()
                  ) -> str:
    """The log ``text`` with its planners named by ``configs`` (in order; None: as the log
    names them) and the declared parameters ``declared[i]`` (name -> value; None for
    OMPL's planners, whose parameters the log has) added to the planner's common
    properties and to its header's parameter names."""
    from .configs import parse_config

    lines = text.split("\n")
    i = next((k for k, ln in enumerate(lines) if ln.endswith(" planners") and ln.split()[0].isdigit()), None)
    count = int(lines[i].split()[0]) if i is not None else -1
    if i is None or (configs is not None and count != len(configs)):
        raise FieldError(f"the benchmark log has not the {len(configs or [])} planners run")
    params = (list(declared) + [None] * count)[:count]
    header, out, k = lines[:i], [], i + 1
    for n, own in enumerate(params):
        prefix, _, logged = lines[k].partition("_") if "_" in lines[k] else ("", "", lines[k])
        name = parse_config(configs[n]).name if configs is not None else logged
        out.append((prefix + "_" if prefix else "") + name)
        if own:  # the header names a planner by getName(), the configuration's name for ompl-field's
            at = next((h for h, ln in enumerate(header) if ln == f"Planner {name} specs:"), None)
            aware = None if at is None else next(
                (h for h in range(at, len(header)) if header[h].startswith("Aware of the following parameters:")), None)
            if aware is not None:
                header[aware] = "Aware of the following parameters: " + " ".join(sorted(own))
        m = int(lines[k + 1].split()[0])
        common = lines[k + 2:k + 2 + m]
        if own:
            common = sorted(common + [f"{p} = {v}" for p, v in own.items()])
        out.append(f"{len(common)} common properties")
        out += common
        k += 2 + m
        # the runs and progress sections, up to the planner's closing "."
        while lines[k] != ".":
            out.append(lines[k])
            k += 1
        out.append(lines[k])
        k += 1
    return "\n".join(header + [lines[i]] + out + lines[k:])


#: ompl-field's per-run columns added to the database's ``runs`` table.
DB_COLUMNS = {"field_energy": ("energy_j", "REAL"), "field_length": ("length_m", "REAL"),
              "slope_violations": ("slope_violations", "INTEGER"), "turn_violations": ("turn_violations", "INTEGER"),
              "invalid_states": ("invalid_states", "INTEGER"), "invalid_motions": ("invalid_motions", "INTEGER"),
              "field_objective": ("objective", "TEXT")}


def to_sqlite(logs: Sequence[Union[str, Path]], db: Union[str, Path], records: Optional[list] = None,
              in_process: bool = False) -> str:
    """Convert OMPL logs to SQLite with the wheel's ``ompl_benchmark_statistics`` (a new
    database, written atomically); with ``records`` (from :func:`run_benchmark`) add
    ompl-field's per-run figures as columns of ``runs``. ``in_process``: with the same
    code in this process (``ompl.tools.readBenchmarkLog`` and ``computeViews``), its
    messages dropped, instead of the script in a child process."""
    db = Path(db)
    with atomic_write(db) as tmp:
        tmp.unlink()  # the statistics script creates the file
        if in_process:
            with contextlib.redirect_stdout(io.StringIO()), _unsynced(ot.readBenchmarkLog, ot.computeViews):
                ot.readBenchmarkLog(str(tmp), [str(staged_path(p)) for p in logs], False)
                ot.computeViews(str(tmp), False)
            if records:
                add_field_columns(tmp, records)
            return str(db)
        # inside an output set the logs may still be temporaries (staged_path)
        # an interrupted CLI kills it before removing tmp
        with registered_child([sys.executable, "-m", "ompl.ompl_benchmark_statistics", "-d", str(tmp),
                               *(str(staged_path(p)) for p in logs)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as proc:
            try:
                _, err = proc.communicate()
            except BaseException:
                proc.kill()
                proc.wait()
                raise
        if proc.returncode != 0 or not tmp.exists():
            last = (err.strip().splitlines() or ["no output"])[-1]
            raise FieldError(f"ompl_benchmark_statistics could not convert {', '.join(map(str, logs))}: {last}")
        if records:
            add_field_columns(tmp, records)
    return str(db)


def _unsynced_connect(*args: Any, **kwargs: Any) -> sqlite3.Connection:
    con = sqlite3.connect(*args, **kwargs)
    con.execute("PRAGMA synchronous = OFF")
    con.execute("PRAGMA journal_mode = MEMORY")
    return con


@contextlib.contextmanager
def _unsynced(*functions: Any) -> Iterator[None]:
    """While the block runs, the ``sqlite3`` that ``functions`` (OMPL's statistics code, one
    module) open databases with opens them without syncs or a journal file: they write a
    temporary that is renamed into place once complete, so a crash loses nothing of the
    user's, and each of the schema's statements would otherwise wait for its own disk sync
    (the bulk of a short campaign task's time)."""
    module_globals = functions[0].__globals__
    assert all(f.__globals__ is module_globals for f in functions)
    original = module_globals["sqlite3"]
    shim = types.SimpleNamespace(**{k: getattr(sqlite3, k) for k in dir(sqlite3) if not k.startswith("__")})
    shim.connect = _unsynced_connect
    module_globals["sqlite3"] = shim
    try:
        yield
    finally:
        module_globals["sqlite3"] = original


def add_field_columns(db: Path, records: list) -> None:
    con = sqlite3.connect(db)
    try:
        # a temporary file, renamed into place once complete: no syncs of its own needed
        con.execute("PRAGMA synchronous = OFF")
        cur = con.cursor()
        for col, (_, typ) in DB_COLUMNS.items():
            cur.execute(f'ALTER TABLE runs ADD COLUMN "{col}" {typ}')
        rows = cur.execute("SELECT runs.id, plannerConfigs.name FROM runs JOIN plannerConfigs "
                           "ON runs.plannerid = plannerConfigs.id ORDER BY runs.id").fetchall()
        # the logs hold the runs planner by planner in the order they ran, as the records
        # do; OMPL may rename a planner after setup (BIT* logs as kBITstar), so match by position
        if len(rows) != len(records):
            raise FieldError(f"{db}: {len(rows)} runs in the database but {len(records)} scored runs")
        for (run_id, _), r in zip(rows, records):
            vals = [None if isinstance(r[k], float) and not math.isfinite(r[k]) else r[k]
                    for k, _ in DB_COLUMNS.values()]
            cur.execute("UPDATE runs SET " + ", ".join(f'"{c}" = ?' for c in DB_COLUMNS) + " WHERE id = ?",
                        (*vals, run_id))
        con.commit()
    finally:
        con.close()
