"""Campaigns under adversity (issue 25): inputs changed between runs, interrupts, a lost
scheduler, bad databases and plots folders, a full disk. Every campaign here is one or two
EnergyAStar tasks (ends on its solution) on a 12x12 synthetic field, run by the command
line in a subprocess; no outcome depends on the machine's speed."""

import hashlib
import json
import os
import sqlite3
import subprocess
import sys

import numpy as np
import pytest

import ompl_field as of
from conftest import run_cli

pytest.importorskip("distributed")


@pytest.fixture
def study(tmp_path):
    """A 12x12, 30 m synthetic field as GeoTIFFs and ``write(runs=..., extra=...)`` that
    writes ``campaign.toml`` (EnergyAStar, 0.1 s) over them."""
    f = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
    f.to_geotiffs(tmp_path / "dem.tif", tmp_path / "lc.tif")
    cells = np.argwhere(f.passable)
    s, g = f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1])

    def write(runs=1, extra="", top=""):
        text = (f"{top}seed = 11\nruns = {runs}\ntime_limits = [0.1]\nplanners = [\"EnergyAStar\"]\n{extra}\n"
                "[fields.syn]\ndem = \"dem.tif\"\nlandcover = \"lc.tif\"\n\n"
                f"[problems.diag]\nfield = \"syn\"\nstart = [{s[0]}, {s[1]}]\ngoal = [{g[0]}, {g[1]}]\n")
        (tmp_path / "campaign.toml").write_text(text)
        return tmp_path / "campaign.toml"

    write.dir = tmp_path
    return write


def _one_line(p, code, needle):
    lines = p.stderr.strip().splitlines()
    assert p.returncode == code and len(lines) == 1 and needle in lines[0], (p.returncode, p.stderr)
    assert lines[0].startswith("ompl-field: ")


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_resume_whose_dem_changed_is_refused(study):
    """Issue 25, 4: the DEM rewritten at the same path (another terrain) after a campaign
    ran: resuming is refused (one line naming the file, exit 2), the database unchanged,
    instead of mixing runs of both terrains in one experiment."""
    cfg = study(runs=1)
    db = study.dir / "c.db"
    p = run_cli("campaign", cfg, "--workers", "0", "--db", db)
    assert p.returncode == 0, p.stderr
    con = sqlite3.connect(db)
    assert {r[0] for r in con.execute("SELECT path FROM campaign_inputs")} == {
        str((study.dir / n).resolve()) for n in ("dem.tif", "lc.tif")}
    con.close()
    # the same cells, another terrain: the start and goal are still passable
    f = of.FieldModel.from_files(study.dir / "dem.tif", study.dir / "lc.tif")
    g = of.FieldModel.from_arrays(np.asarray(f.elevation) * 1.5, f.landcover, f.cell_size, transform=f.transform,
                                  crs=f.crs)
    g.to_geotiffs(study.dir / "dem.tif", study.dir / "lc2.tif")
    before = _digest(db)
    study(runs=2)  # one more run per planner: a resume would add runs on the new terrain
    p = run_cli("campaign", cfg, "--workers", "0", "--db", db)
    _one_line(p, 2, f"{(study.dir / 'dem.tif').resolve()} changed since")
    assert _digest(db) == before


@pytest.mark.parametrize("case", ["database = 5", "database-null", "not-utf8", "db-not-a-database", "db-directory",
                                  "scheduler-bad", "scheduler-unreachable", "plots-unwritable"])
def test_bad_campaign_input_is_one_line_exit_2(study, case):
    """Issue 25, 9: each of these was exit 1 (an internal error), or found only after every
    task ran (--plots); now one line naming what is wrong, exit 2, before any task runs."""
    d = study.dir
    cfg = study(top="database = 5\n" if case == "database = 5" else "")
    args = ["--workers", "0"]
    needle = {"database = 5": "database: must be a file path (a string), got 5",
              "database-null": "database: must be a file path (a string), got None",
              "not-utf8": "not UTF-8 text", "db-not-a-database": "is not an SQLite database",
              "db-directory": "is a directory",
              "scheduler-bad": "--scheduler tcp://host:port:x: not a scheduler address",
              "scheduler-unreachable": "no Dask scheduler reached within 5 s",
              "plots-unwritable": "(--plots): "}[case]
    if case == "database-null":
        pytest.importorskip("yaml")
        text = cfg.read_text()
        cfg = d / "campaign.yaml"
        cfg.write_text("database: null\n" + _toml_to_yaml(text))
    elif case == "not-utf8":
        cfg.write_bytes(b"# caf\xe9\n" + cfg.read_bytes())
    elif case == "db-not-a-database":  # (not one of the campaign's inputs: those are refused as outputs)
        (d / "notes.db").write_bytes(b"field notes, not SQLite\n" * 40)
        args += ["--db", d / "notes.db"]
    elif case == "db-directory":
        args += ["--db", d]
    elif case == "scheduler-bad":
        args = ["--scheduler", "tcp://host:port:x"]
    elif case == "scheduler-unreachable":
        import socket

        with socket.socket() as s:  # a port on 127.0.0.1 where nothing listens
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        args = ["--scheduler", f"tcp://127.0.0.1:{port}"]
    elif case == "plots-unwritable":
        args += ["--plots", d / "dem.tif" / "plots"]
    before = _digest(d / "dem.tif")
    p = run_cli("campaign", cfg, *args, timeout=120)
    _one_line(p, 2, needle)
    assert _digest(d / "dem.tif") == before
    assert not (d / "campaign.db").exists() or case in ("scheduler-bad", "scheduler-unreachable")
    if case != "plots-unwritable" or not (d / "campaign.db").exists():
        return
    con = sqlite3.connect(d / "campaign.db")
    assert con.execute("SELECT count(*) FROM campaign_tasks").fetchone() == (0,)


def _toml_to_yaml(text):
    import sys

    if sys.version_info >= (3, 11):
        import tomllib
    else:
        import tomli as tomllib
    import yaml

    return yaml.safe_dump(tomllib.loads(text))


def test_list_into_a_closed_pipe_is_quiet(study):
    """Issue 25, 9: ``campaign --list | head -1``: the reader closes the pipe after one
    line; the campaign ends quietly (exit 0, nothing on stderr), as Unix tools do. 3000
    tasks: more than the pipe holds, so the write meets the closed pipe."""
    cfg = study(runs=3000)
    p = subprocess.Popen([sys.executable, "-m", "ompl_field.cli", "campaign", str(cfg), "--list"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert p.stdout.readline().strip()
    p.stdout.close()
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) in (0, 141) and err == "", err


FULL_DISK = r"""
import sqlite3, sys
from ompl_field.benchmark.campaign import database

real = database.CampaignDB._copy

def copy(self, *a, **k):
    real(self, *a, **k)
    self.con.execute("ROLLBACK")  # as SQLite does itself on SQLITE_FULL
    raise sqlite3.OperationalError("database or disk is full")

database.CampaignDB._copy = copy
from ompl_field.cli import entry
entry(sys.argv[1:])
"""


def test_a_full_disk_under_the_database_is_one_line(study):
    """Issue 25, 9: SQLite's "database or disk is full" while a task's rows are copied in
    (injected: the copy raises it after SQLite ended the transaction, as it does) is one
    line saying so, exit 2, not "cannot rollback - no transaction is active"; the database
    holds no part of the task."""
    cfg = study()
    db = study.dir / "c.db"
    p = subprocess.run([sys.executable, "-c", FULL_DISK, "campaign", str(cfg), "--workers", "0", "--db", str(db)],
                       capture_output=True, text=True, timeout=300)
    _one_line(p, 2, f"disk full writing the campaign database {db}")
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA integrity_check").fetchone() == ("ok",)
    assert con.execute("SELECT count(*) FROM campaign_tasks").fetchone() == (0,)


HANG_TASK = r"""
# sitecustomize of the interrupt test (every Python process of the campaign loads it): the
# campaign's fork server is replaced by one that answers the first task by marking its
# task folder, as a task's process would, and waits to be killed
import os, subprocess, sys

_real = subprocess.Popen

SERVER = (
    "import json, pathlib, sys, time\n"
    "job = json.loads(sys.stdin.readline()); d = pathlib.Path(job['out'])\n"
    "(d / 'part.db').write_text('half'); print(json.dumps({'pid': __import__('os').getpid()}), flush=True)\n"
    "(d / 'hang.started').touch(); time.sleep(600)\n")


class _Popen(_real):
    def __init__(self, args, *a, **k):
        if isinstance(args, list) and "ompl_field.benchmark.campaign.worker" in args and "--serve" in args:
            args = [sys.executable, "-c", SERVER]
        super().__init__(args, *a, **k)


subprocess.Popen = _Popen
"""


def _leftovers(tmp):
    return sorted(p.name for p in tmp.iterdir() if p.name.startswith("ompl-field-task-")
                  or (p.name.startswith("tmp") and p.name.endswith(".db")))


@pytest.mark.parametrize("workers", [0, 1])
def test_an_interrupted_campaign_leaves_no_temporaries(study, tmp_path_factory, workers):
    """Issue 25, 7: Ctrl-C while a task runs (serially, or on a LocalCluster worker) leaves
    no ``ompl-field-task-*`` folder and no ``tmp*.db`` in $TMPDIR. The task's process is
    replaced (sitecustomize) by one that writes into its task folder, marks it and waits:
    the interrupt comes while it is there, whatever the machine's speed."""
    import signal
    import time

    tmp = tmp_path_factory.mktemp("tmpdir")
    hook = tmp_path_factory.mktemp("hook")
    (hook / "sitecustomize.py").write_text(HANG_TASK)
    env = {**os.environ, "TMPDIR": str(tmp),
           "PYTHONPATH": os.pathsep.join([str(hook), *filter(None, [os.environ.get("PYTHONPATH")])])}
    cfg = study(runs=2)
    p = subprocess.Popen([sys.executable, "-m", "ompl_field.cli", "campaign", str(cfg), "--workers", str(workers),
                          "--db", str(study.dir / "c.db")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env, start_new_session=True)
    try:
        t0 = time.monotonic()
        while not list(tmp.glob("ompl-field-task-*/**/hang.started")):
            assert p.poll() is None, p.communicate()
            assert time.monotonic() - t0 < 300, "no task started"
            time.sleep(0.05)
        os.killpg(p.pid, signal.SIGINT)  # as a terminal's Ctrl-C
        out, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert (p.returncode, err) == (130, "ompl-field: interrupted\n"), err
    assert _leftovers(tmp) == []


def test_leftovers_of_dead_campaigns_are_removed(study, tmp_path_factory):
    """Issue 25, 7: task folders a killed campaign left (``ompl-field-task-<pid>-*`` of a
    process that no longer runs) are removed by the next campaign; a running process's
    folder and other files are not touched."""
    tmp = tmp_path_factory.mktemp("tmpdir")
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp / f"ompl-field-task-{dead.pid}-abc").mkdir()
    (tmp / f"ompl-field-task-{dead.pid}-abc" / "task.log").write_text("x")
    (tmp / f"ompl-field-task-{os.getpid()}-live").mkdir()
    (tmp / "ompl-field-task-notapid").mkdir()
    (tmp / "tmpother.db").write_text("not ours")
    p = run_cli("campaign", study(), "--workers", "0", env={**os.environ, "TMPDIR": str(tmp)})
    assert p.returncode == 0, p.stderr
    assert sorted(q.name for q in tmp.iterdir()) == sorted([f"ompl-field-task-{os.getpid()}-live",
                                                            "ompl-field-task-notapid", "tmpother.db"])


@pytest.fixture
def scheduler(tmp_path):
    """A ``dask scheduler`` on 127.0.0.1 (a free port, no dashboard): ``(address, process)``;
    ``scheduler.worker()`` starts one ``dask worker`` of one thread on it."""
    import time

    sf = tmp_path / "scheduler.json"
    procs = []
    p = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port",
                          "0", "--no-dashboard", "--scheduler-file", str(sf)], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    procs.append(p)
    t0 = time.monotonic()
    while not sf.exists() or not sf.read_text().strip():
        assert p.poll() is None and time.monotonic() - t0 < 120, "the scheduler did not start"
        time.sleep(0.05)
    address = json.loads(sf.read_text())["address"]

    class S:
        pass

    s = S()
    s.address, s.proc = address, p

    def worker():
        w = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "1",
                              "--nthreads", "1", "--no-dashboard"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
        procs.append(w)
        return w

    s.worker = worker
    yield s
    for q in procs:
        if q.poll() is None:
            q.kill()
            q.wait()


def test_a_scheduler_without_workers_is_reported(study, scheduler):
    """Issue 25, 8: a scheduler no worker ever joins: after the bounded wait
    ($OMPL_FIELD_WORKER_WAIT, here 1 s) one line saying so, exit 1 (incomplete), instead
    of waiting silently forever."""
    p = run_cli("campaign", study(), "--scheduler", scheduler.address, "--db", study.dir / "c.db",
                env={**os.environ, "OMPL_FIELD_WORKER_WAIT": "1"}, timeout=120)
    _one_line(p, 1, f"campaign incomplete: 1 tasks not run (no workers connected to {scheduler.address} after 1 s")


KILL_SCHEDULER = r"""
import os, signal, sys
import distributed
from ompl_field.benchmark.campaign import database

real_add, real_result = database.CampaignDB.add, distributed.Future.result
stored = []

def add(self, *a, **k):
    real_add(self, *a, **k)
    stored.append(1)

def result(self, *a, **k):  # the second task finished: the scheduler dies before its result is fetched
    if stored:
        pid = int(os.environ["OF_TEST_SCHEDULER_PID"])
        os.kill(pid, signal.SIGKILL)
        while os.path.exists(f"/proc/{pid}") and open(f"/proc/{pid}/stat").read().split()[2] != "Z":
            pass
    return real_result(self, *a, **k)

database.CampaignDB.add = add
distributed.Future.result = result
from ompl_field.cli import entry
entry(sys.argv[1:])
"""


def test_a_killed_scheduler_leaves_an_incomplete_campaign(study, scheduler):
    """Issue 25, 8: the scheduler killed once the first of two tasks is stored: exit 1 with
    the documented "campaign incomplete ... run the same command again" line (was
    ``internal error: CommClosedError``); the stored task is kept."""
    scheduler.worker()
    cfg = study(runs=2)
    db = study.dir / "c.db"
    p = subprocess.run([sys.executable, "-c", KILL_SCHEDULER, "campaign", str(cfg), "--scheduler",
                        scheduler.address, "--db", str(db)], capture_output=True, text=True, timeout=300,
                       env={**os.environ, "OF_TEST_SCHEDULER_PID": str(scheduler.proc.pid)})
    _one_line(p, 1, "campaign incomplete: 1 tasks not run (")
    assert "scheduler" in p.stderr and "lost" in p.stderr and "run the same command again to resume" in p.stderr
    con = sqlite3.connect(db)
    assert con.execute("SELECT count(*) FROM campaign_tasks WHERE status = 'done'").fetchone() == (1,)


def test_a_second_campaign_on_the_dashboard_port_warns_of_nothing(study):
    """Issue 25, 9: with port 8787 taken (another campaign's scheduler; here a socket on
    127.0.0.1) a campaign on a local cluster says nothing of it: Dask's scheduler serves HTTP
    there even without a dashboard and warned 'Port 8787 is already in use' (an error under
    a script's stderr, a stray line on the command line's stderr)."""
    import socket
    import warnings

    from ompl_field.benchmark.campaign import run_campaign

    cfg = study(runs=1)
    with socket.socket() as held:
        try:
            held.bind(("127.0.0.1", 8787))
            held.listen(1)
        except OSError:
            pass  # taken already: the case under test all the same
        with warnings.catch_warnings(record=True) as seen:  # (pyproject ignores distributed's UserWarnings)
            warnings.simplefilter("always")
            res = run_campaign(cfg, workers=1, db=study.dir / "c.db")
    assert (res.ran, res.failed, res.lost) == (1, 0, 0)
    assert not [w for w in seen if "already in use" in str(w.message)], [str(w.message) for w in seen]
