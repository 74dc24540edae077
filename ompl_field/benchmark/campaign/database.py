"""The campaign database: one SQLite file in the Planner Arena schema that the wheel's
``ompl_benchmark_statistics`` makes (``experiments``, ``plannerConfigs``, ``enums``,
``runs``, ``progress`` and its two views), plus ompl-field's per-run columns in ``runs``
(``field_energy``, ... and ``campaign_task``, ``campaign_seed``) and two tables of its own:

- ``campaign_tasks``: one row per finished task, keyed by its task key (status ``done``
  with its ``runid``, or ``failed`` with the reason; its seed, host, wall time, spec, and
  ``timing``: the child's ``setup_s`` (start to planning) and ``bench_s`` (planning to end));
- ``campaign_meta``: the base seed, ``campaign_problems`` each problem's definition and
  ``campaign_inputs`` the SHA-256 of each input file (DEM, landcover, points, friction and
  vehicle files), so that resuming with a changed seed, problem or input file is refused
  instead of mixed.

Each task arrives as its own small database (the wheel's script run on its log); its rows
are copied in with new ids in one transaction together with its ``campaign_tasks`` row,
so the database always holds whole tasks: an interrupted campaign loses only the tasks in
flight. One experiment per problem and time limit (Planner Arena keeps one time limit per
experiment), named ``<problem>/<time limit>s``; the PRM proxy runs (another objective) in
``<problem>/<time limit>s/prm-path-length-proxy``.
"""

from __future__ import annotations

import contextlib
import json
import math
import sqlite3
import time
from pathlib import Path
from typing import Optional, Union

from ...errors import FieldError

__all__ = ["CampaignDB", "ARENA_TABLES"]

ARENA_TABLES = ("experiments", "plannerConfigs", "enums", "runs", "progress")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS campaign_meta (key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE IF NOT EXISTS campaign_problems (name TEXT PRIMARY KEY, definition TEXT);
CREATE TABLE IF NOT EXISTS campaign_inputs (path TEXT PRIMARY KEY, sha256 TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS campaign_tasks (
    key TEXT PRIMARY KEY, problem TEXT, planner TEXT, time_limit REAL, run INTEGER, seed INTEGER,
    status TEXT NOT NULL, reason TEXT, experimentid INTEGER, runid INTEGER, host TEXT, wall_s REAL,
    finished TEXT, spec TEXT, timing TEXT);
"""


class CampaignDB:
    """The campaign's database file (see the module docstring)."""

    def __init__(self, path: Union[str, Path]) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise FieldError(f"{self.path} is a directory, not a campaign database; choose a file for --db")
        try:
            self.con = sqlite3.connect(self.path, isolation_level=None, timeout=60)
        except sqlite3.Error as exc:
            raise FieldError(f"cannot open the campaign database {self.path}: {exc}") from None
        try:
            self.con.execute("PRAGMA foreign_keys = ON")
            tables = self._tables()
            if tables & set(ARENA_TABLES) and "campaign_tasks" not in tables:
                raise FieldError(f"{self.path} is a benchmark database but not a campaign's; choose another --db")
            self.con.executescript(_SCHEMA)
        except sqlite3.DatabaseError as exc:
            self.con.close()
            raise FieldError(_db_error(self.path, exc)) from None
        except BaseException:
            self.con.close()
            raise

    def check_writable(self) -> None:
        """Refuse (FieldError) a database this process cannot write, before any task runs:
        its folder must take new files (the rollback journal), the file a write."""
        from ...outputs import check_writable

        check_writable([self.path.parent / f"{self.path.name}-journal"], "--db")
        con = self.con
        try:
            con.execute("BEGIN IMMEDIATE")
            try:
                con.execute("INSERT OR REPLACE INTO campaign_meta VALUES ('probe', '1')")
            finally:
                if con.in_transaction:
                    con.execute("ROLLBACK")
        except sqlite3.DatabaseError as exc:
            raise FieldError(_db_error(self.path, exc)) from None

    def close(self) -> None:
        self.con.close()

    def _tables(self) -> set:
        return {r[0] for r in self.con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}

    # -- the campaign's identity -------------------------------------------------------
    def check_config(self, base_seed: int, problems: list, inputs: Optional[dict] = None) -> None:
        """Record the base seed, the problems and the inputs' content fingerprints
        (``{path: SHA-256}``), or refuse when they differ from the ones the database was
        made with (its finished runs would no longer be the same study); a refusal
        changes nothing in the database."""
        con = self.con
        con.execute("BEGIN IMMEDIATE")
        try:
            row = con.execute("SELECT value FROM campaign_meta WHERE key = 'seed'").fetchone()
            if row is None:
                con.execute("INSERT INTO campaign_meta VALUES ('seed', ?)", (str(base_seed),))
            elif int(row[0]) != int(base_seed):
                raise FieldError(f"{self.path} holds a campaign with seed {row[0]}, not {base_seed}: its runs "
                                 "would not repeat; use the same seed or another database")
            have = dict(con.execute("SELECT name, definition FROM campaign_problems").fetchall())
            for p in problems:
                d = json.dumps({"field": p.field, "vehicle": p.vehicle, "start": list(p.start),
                                "goal": list(p.goal)}, sort_keys=True)
                if p.name not in have:
                    con.execute("INSERT INTO campaign_problems VALUES (?, ?)", (p.name, d))
                elif have[p.name] != d:
                    raise FieldError(f"{self.path}: problem {p.name!r} is defined differently than when the "
                                     f"database was made ({have[p.name]}); rename it or use another database")
            known = dict(con.execute("SELECT path, sha256 FROM campaign_inputs").fetchall())
            for name, digest in sorted((inputs or {}).items()):
                if name not in known:
                    con.execute("INSERT INTO campaign_inputs VALUES (?, ?)", (name, digest))
                elif known[name] != digest:
                    raise FieldError(f"{name} changed since {self.path} was made (SHA-256 {digest[:12]}..., was "
                                     f"{known[name][:12]}...): resuming would mix runs on two inputs; restore the "
                                     "file or use another --db")
            con.execute("COMMIT")
        except BaseException as exc:
            if con.in_transaction:
                con.execute("ROLLBACK")
            if isinstance(exc, sqlite3.DatabaseError):
                raise FieldError(_db_error(self.path, exc)) from None
            raise

    def finished(self, retry_failed: bool = False) -> set:
        """Keys of the tasks that need not run again."""
        q = "SELECT key FROM campaign_tasks" + (" WHERE status = 'done'" if retry_failed else "")
        return {r[0] for r in self.con.execute(q)}

    # -- adding a task -----------------------------------------------------------------
    def add(self, spec: dict, result: dict) -> None:
        """Store one task's result (rows of its database, or its failure) in one transaction."""
        with contextlib.ExitStack() as stack:
            src = None
            if result["status"] == "done":
                src = stack.enter_context(contextlib.closing(_task_db(result["db"], stack)))
                src.row_factory = sqlite3.Row
            try:
                self._add(spec, result, src)
            except sqlite3.DatabaseError as exc:
                raise FieldError(_db_error(self.path, exc)) from None

    def _add(self, spec: dict, result: dict, src: Optional[sqlite3.Connection]) -> None:
        con = self.con
        con.execute("BEGIN IMMEDIATE")
        try:
            if "runs" in self._tables() and "campaign_task" in self._columns("runs"):  # a retried task
                con.execute("DELETE FROM runs WHERE campaign_task = ?", (spec["key"],))
            exp_id = run_id = None
            if src is not None:
                exp_id, run_id = self._copy(src, spec, result)
            con.execute("INSERT OR REPLACE INTO campaign_tasks VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
                        (spec["key"], spec["problem"], spec["planner"], spec["time_limit"], spec["run"],
                         spec["seed"], result["status"], result.get("reason") or None, exp_id, run_id,
                         result.get("host"), result.get("wall_s"), time.strftime("%Y-%m-%d %H:%M:%S"),
                         json.dumps(spec, sort_keys=True), json.dumps(result.get("timing") or {})))
            con.execute("COMMIT")
        except BaseException:
            if con.in_transaction:  # SQLite ends the transaction itself on some errors (a full disk)
                con.execute("ROLLBACK")
            raise

    def _columns(self, table: str) -> dict:
        return {r[1]: r[2] for r in self.con.execute(f'PRAGMA table_info("{table}")')}

    def _copy(self, src: sqlite3.Connection, spec: dict, result: dict) -> tuple:
        con = self.con
        have = {r[0] for r in con.execute("SELECT name FROM sqlite_master")}
        for name, sql in src.execute("SELECT name, sql FROM sqlite_master WHERE type IN ('table', 'view') "
                                     "AND name NOT LIKE 'sqlite_%'"):
            if name not in have:
                con.execute(sql)
        for table in ("experiments", "runs", "progress"):
            mine = self._columns(table)
            for name, typ in ((r[1], r[2]) for r in src.execute(f'PRAGMA table_info("{table}")')):
                if name not in mine:
                    con.execute(f'ALTER TABLE "{table}" ADD COLUMN "{name}" {typ}')
        for col, typ in (("campaign_task", "TEXT"), ("campaign_seed", "INTEGER")):
            if col not in self._columns("runs"):
                con.execute(f'ALTER TABLE runs ADD COLUMN "{col}" {typ}')
        for row in src.execute("SELECT name, value, description FROM enums"):
            con.execute("INSERT OR IGNORE INTO enums VALUES (?, ?, ?)", tuple(row))

        from .. import PROXY_OBJECTIVE

        proxy = any(r.get("objective") == PROXY_OBJECTIVE for r in result["records"])
        exp_name = f"{spec['problem']}/{spec['time_limit']:g}s" + ("/prm-path-length-proxy" if proxy else "")
        srcexp = src.execute("SELECT * FROM experiments").fetchone()
        row = con.execute("SELECT id FROM experiments WHERE name = ?", (exp_name,)).fetchone()
        if row is None:
            vals = {k: srcexp[k] for k in srcexp.keys() if k != "id"}
            vals.update(name=exp_name, runcount=spec["runs"], seed=str(spec["base_seed"]))
            cur = con.execute(f"INSERT INTO experiments ({', '.join(map(_q, vals))}) "
                              f"VALUES ({', '.join('?' * len(vals))})", tuple(vals.values()))
            exp_id = cur.lastrowid
        else:
            exp_id = row[0]
            con.execute("UPDATE experiments SET totaltime = totaltime + ? WHERE id = ?", (srcexp["totaltime"], exp_id))
        pids = {}
        for p in src.execute("SELECT id, name, settings FROM plannerConfigs"):
            row = con.execute("SELECT id FROM plannerConfigs WHERE name = ? AND settings = ?",
                              (p["name"], p["settings"])).fetchone()
            pids[p["id"]] = row[0] if row else con.execute(
                "INSERT INTO plannerConfigs (name, settings) VALUES (?, ?)", (p["name"], p["settings"])).lastrowid
        run_id = None
        for r in src.execute("SELECT * FROM runs ORDER BY id").fetchall():
            vals = {k: r[k] for k in r.keys() if k != "id"}
            vals.update(experimentid=exp_id, plannerid=pids[r["plannerid"]], campaign_task=spec["key"],
                        campaign_seed=spec["seed"])
            cur = con.execute(f"INSERT INTO runs ({', '.join(map(_q, vals))}) VALUES ({', '.join('?' * len(vals))})",
                              tuple(vals.values()))
            new = cur.lastrowid
            run_id = new if run_id is None else run_id
            for pr in src.execute("SELECT * FROM progress WHERE runid = ?", (r["id"],)).fetchall():
                pv = {k: pr[k] for k in pr.keys()}
                pv["runid"] = new
                con.execute(f"INSERT OR IGNORE INTO progress ({', '.join(map(_q, pv))}) "
                            f"VALUES ({', '.join('?' * len(pv))})", tuple(pv.values()))
        return exp_id, run_id

    # -- reading it back ---------------------------------------------------------------
    def task_rows(self) -> list:
        """Per task: key, problem, planner, time limit, run, seed, status, reason and (done
        tasks) the run's solved/approximate flags, time and field figures."""
        cols = self._columns("runs") if "runs" in self._tables() else {}
        extra = [c for c in ("solved", "approximate_solution", "time", "field_energy", "field_length",
                             "slope_violations", "turn_violations", "invalid_states", "invalid_motions",
                             "field_objective") if c in cols]
        sel = ", ".join(["t.key", "t.problem", "t.planner", "t.time_limit", "t.run", "t.seed", "t.status", "t.reason"]
                        + [f"r.{_q(c)}" for c in extra])
        join = " LEFT JOIN runs r ON r.id = t.runid" if cols else ""
        cur = self.con.execute(f"SELECT {sel} FROM campaign_tasks t{join} ORDER BY t.key")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, row)) for row in cur.fetchall()]

    def progress_of(self, run_ids: list) -> dict:
        """runid -> [(time, best cost)] from the progress table (when the planner logs it)."""
        if "progress" not in self._tables() or "best_cost" not in self._columns("progress") or not run_ids:
            return {}
        out: dict = {}
        q = f"SELECT runid, time, best_cost FROM progress WHERE runid IN ({', '.join('?' * len(run_ids))}) " \
            "ORDER BY runid, time"
        for rid, t, c in self.con.execute(q, run_ids):
            if t is not None and c is not None and math.isfinite(c):
                out.setdefault(rid, []).append((float(t), float(c)))
        return out


def _task_db(data: bytes, stack: contextlib.ExitStack) -> sqlite3.Connection:
    """A connection to the task database ``data`` (its file's bytes): in memory, or
    (without ``deserialize``, before Python 3.11) a file in a registered temporary folder."""
    if hasattr(sqlite3.Connection, "deserialize"):
        con = sqlite3.connect(":memory:")
        getattr(con, "deserialize")(data)  # (typed for Python 3.10, which has no deserialize)
        return con
    from ...outputs import registered_directory
    from .worker import task_dir_prefix

    d = stack.enter_context(registered_directory(task_dir_prefix()))
    (d / "task.db").write_bytes(data)
    return sqlite3.connect(d / "task.db")


def _db_error(path: Path, exc: sqlite3.DatabaseError) -> str:
    """One line for an SQLite error on the campaign database ``path``."""
    text = str(exc)
    if "full" in text:
        return (f"disk full writing the campaign database {path} ({text}); the tasks finished before are kept: "
                "free space and run the same command again to resume")
    if "not a database" in text or "malformed" in text:
        return f"{path} is not an SQLite database ({text}); choose another --db"
    if "readonly" in text or "read-only" in text:
        return f"cannot write the campaign database {path} ({text}); choose another --db"
    return f"campaign database {path}: {text}"


def _q(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


def open_db(path: Union[str, Path], create: bool = True) -> Optional[CampaignDB]:
    if not create and not Path(path).exists():
        return None
    return CampaignDB(path)
