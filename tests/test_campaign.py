"""Benchmark campaigns (ompl_field.benchmark.campaign, ``ompl-field campaign``): tasks and seeds,
config errors that name the line and key, the same database on a LocalCluster as
serially, and nothing finished lost when a worker or the campaign is killed.

Every campaign here plans on a 12x12 synthetic field with EnergyAStar (deterministic) and
RRTConnect (ends on its first solution, so with OMPL seeded first its path repeats):
no outcome depends on the machine's speed.
"""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

import ompl_field as of
from ompl_field.benchmark.campaign import CampaignConfigError, load_config, parse_config, run_campaign, task_seed

pytest.importorskip("distributed")


@pytest.fixture
def campaign_dir(tmp_path):
    """A 12x12, 30 m synthetic field as GeoTIFFs, a points file of four passable cells,
    and ``write(runs=..., extra=...)`` that writes ``campaign.toml`` over them."""
    f = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
    f.to_geotiffs(tmp_path / "dem.tif", tmp_path / "lc.tif")
    cells = np.argwhere(f.passable)
    pick = [cells[0], cells[-1], cells[len(cells) // 3], cells[2 * len(cells) // 3]]
    pts = [f.cell_to_world(*rc) for rc in pick]
    (tmp_path / "points.csv").write_text("name,x,y\n" + "".join(f"p{i},{x},{y}\n" for i, (x, y) in enumerate(pts)))

    def write(runs=2, planners=("EnergyAStar", "RRTConnect"), extra=""):
        s, g = pts[0], pts[1]
        text = (f"seed = 11\nruns = {runs}\ntime_limits = [0.5]\nplanners = {json.dumps(list(planners))}\n{extra}\n"
                "[fields.syn]\ndem = \"dem.tif\"\nlandcover = \"lc.tif\"\n\n"
                f"[problems.diag]\nfield = \"syn\"\nstart = [{s[0]}, {s[1]}]\ngoal = [{g[0]}, {g[1]}]\n")
        (tmp_path / "campaign.toml").write_text(text)
        return tmp_path / "campaign.toml"

    write.dir, write.points = tmp_path, pts
    return write


def _rows(db):
    """Per task key: planner, status, seed, solved, field energy (what must repeat)."""
    con = sqlite3.connect(db)
    try:
        return {k: (p, st, seed, solved, e) for k, p, st, seed, solved, e in con.execute(
            "SELECT t.key, t.planner, t.status, t.seed, r.solved, r.field_energy FROM campaign_tasks t "
            "LEFT JOIN runs r ON r.id = t.runid")}
    finally:
        con.close()


def test_tasks_keys_and_seeds(campaign_dir):
    cfg = load_config(campaign_dir(runs=3))
    tasks = cfg.tasks()
    assert len(tasks) == 1 * 1 * 2 * 3  # problems x time limits x planners x runs
    assert len({t["key"] for t in tasks}) == len({t["seed"] for t in tasks}) == 6
    t = tasks[0]
    assert t["key"] == "diag/syn@30m/medium/0.5s/EnergyAStar/run0"
    assert t["seed"] == task_seed(11, t["key"]) and 1 <= t["seed"] < 2 ** 32
    assert task_seed(12, t["key"]) != t["seed"]  # the base seed reaches every task
    assert [x["seed"] for x in load_config(campaign_dir(runs=3)).tasks()] == [x["seed"] for x in tasks]


def test_points_file_all_and_sampled_pairs(campaign_dir):
    path = campaign_dir()
    text = path.read_text().split("[problems.diag]")[0]
    path.write_text(text + '[problems.grid]\nfield = "syn"\npoints = "points.csv"\npairs = "all"\n')
    names = [p.name for p in load_config(path).problems]
    assert len(names) == 12  # 4 points: 4 x 3 ordered pairs
    assert "grid:p0-p1/syn@30m/medium" in names and "grid:p1-p0/syn@30m/medium" in names
    path.write_text(text + '[problems.grid]\nfield = "syn"\npoints = "points.csv"\npairs = 5\n')
    sampled = [p.name for p in load_config(path).problems]
    assert len(sampled) == 5 and set(sampled) <= set(names)
    assert sampled == [p.name for p in load_config(path).problems]  # seeded by the base seed


@pytest.mark.parametrize("edit, line, needle", [
    # a TOML syntax error: tomllib's own line
    (lambda t: t.replace("runs = 2", "runs = = 2"), 2, "invalid TOML"),
    # a bad value: the key and its line
    (lambda t: t.replace("time_limits = [0.5]", "time_limits = [0.5, -1]"), 3, "time_limits[1]: must be a positive"),
    (lambda t: t.replace('"RRTConnect"', '"RRTfast"'), 4, "planners: unknown planner 'RRTfast'"),
    (lambda t: t.replace('field = "syn"', 'field = "nope"'), 11, "problems.diag.field: must name one of"),
    (lambda t: t.replace("start = [", "start = [9e9, 0] # ["), 12, "problems.diag.start:"),
    (lambda t: t.replace("runs = 2", "runs = 2\nrnus = 3"), 3, "rnus: unknown key"),
    (lambda t: t.replace('landcover = "lc.tif"', 'landcover = "missing.tif"'), 8, "fields.syn.landcover: no such file"),
])
def test_malformed_config_names_key_and_line(campaign_dir, edit, line, needle):
    path = campaign_dir()
    path.write_text(edit(path.read_text()))
    with pytest.raises(CampaignConfigError) as e:
        load_config(path)
    assert f"campaign.toml, line {line}:" in str(e.value) and needle in str(e.value), str(e.value)


def test_yaml_config_error_names_line(campaign_dir):
    pytest.importorskip("yaml")
    text = ("seed: 1\nruns: 0\nfields:\n  syn: {dem: dem.tif, landcover: lc.tif}\n"
            "problems:\n  diag: {field: syn, start: [0, 0], goal: [1, 1]}\n")
    with pytest.raises(CampaignConfigError, match=r"c\.yaml, line 2: runs: must be a positive integer, got 0"):
        parse_config(text, campaign_dir.dir / "c.yaml")
    # the same keys as TOML: the same tasks and seeds
    toml = load_config(campaign_dir(runs=2))
    (s0, s1), (g0, g1) = campaign_dir.points[0], campaign_dir.points[1]
    yml = campaign_dir.dir / "campaign.yaml"
    yml.write_text(f"seed: 11\nruns: 2\ntime_limits: [0.5]\nplanners: [EnergyAStar, RRTConnect]\nfields:\n"
                   f"  syn: {{dem: dem.tif, landcover: lc.tif}}\nproblems:\n"
                   f"  diag: {{field: syn, start: [{s0}, {s1}], goal: [{g0}, {g1}]}}\n")
    assert [(t["key"], t["seed"]) for t in load_config(yml).tasks()] == [(t["key"], t["seed"]) for t in toml.tasks()]


def test_local_cluster_gives_the_serial_database(campaign_dir):
    cfg = campaign_dir(runs=2)
    d = campaign_dir.dir
    par = run_campaign(cfg, workers=2, db=d / "par.db")
    rows = _rows(d / "par.db")
    # one run reproduced alone, from its key (the first task of the serial database below)
    key = "diag/syn@30m/medium/0.5s/RRTConnect/run1"
    one = run_campaign(cfg, workers=0, db=d / "ser.db", only=[key])
    assert one.ran == 1 and _rows(d / "ser.db") == {key: rows[key]}
    # the rest of the serial database: a resumed partial database runs only what is missing
    ser = run_campaign(cfg, workers=0, db=d / "ser.db")
    assert (ser.skipped, ser.ran) == (1, 3)
    assert (par.ran, par.failed, par.lost) == (4, 0, 0) and (ser.failed, ser.lost) == (0, 0)
    assert rows == _rows(d / "ser.db")  # planner, status, seed, solved and energy, per task
    assert all(st == "done" and solved for _, st, _, solved, _ in rows.values())
    ea = {e for p, _, _, _, e in rows.values() if p == "EnergyAStar"}
    assert len(ea) == 1  # deterministic: both runs find the same optimum
    # the Planner Arena schema: one experiment per problem and time limit, one run per task
    con = sqlite3.connect(d / "par.db")
    assert con.execute("SELECT name, runcount FROM experiments").fetchall() == [("diag/syn@30m/medium/0.5s", 2)]
    assert con.execute("SELECT count(*) FROM runs").fetchone() == (4,)
    assert {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'view'")} == {
        "bestPlannerConfigs", "bestPlannerConfigsPerExperiment"}
    con.close()
    # a resumed campaign runs nothing again
    again = run_campaign(cfg, workers=0, db=d / "par.db")
    assert (again.skipped, again.ran) == (4, 0) and _rows(d / "par.db") == rows
    summ = {r["planner"]: r for r in par.summary()}
    assert summ["EnergyAStar"]["ratio_to_energy_astar"] == 1.0 and summ["RRTConnect"]["solved_pct"] == 100.0
    assert summ["RRTConnect"]["ratio_to_energy_astar"] >= 1.0  # EnergyAStar is optimal on the lattice


def test_hung_run_is_killed_and_recorded_failed(campaign_dir):
    """RRT* with a limit of 0.41 s runs to about 0.5 s (OMPL's Benchmark looks at its clock
    only every 0.1 s), then scores and converts its log: with a margin of 10 ms it is still
    running at its deadline and is killed; the next task (EnergyAStar, which ends on its
    solution, with 20 s) still runs and finishes. (A limit of 0.5 s itself would end on one
    of those checks, and the task could finish within the margin on a fast machine.)"""
    cfg = campaign_dir(runs=1, planners=("RRTstar", "EnergyAStar"), extra="timeout_margin = 0.01")
    cfg.write_text(cfg.read_text().replace("time_limits = [0.5]", "time_limits = [0.41, 20]"))
    keys = ["diag/syn@30m/medium/0.41s/RRTstar/run0", "diag/syn@30m/medium/20s/EnergyAStar/run0"]
    db = campaign_dir.dir / "hang.db"
    res = run_campaign(cfg, workers=0, db=db, only=keys)
    rows = {r["planner"]: r for r in res.rows}
    assert rows["RRTstar"]["status"] == "failed" and rows["RRTstar"]["reason"].startswith("hung: ")
    assert rows["EnergyAStar"]["status"] == "done" and rows["EnergyAStar"]["solved"]
    assert res.failed == 1
    assert run_campaign(cfg, workers=0, db=db, only=keys).ran == 0  # a failed run is finished
    # --retry-failed runs it again (here with room to finish)
    cfg.write_text(cfg.read_text().replace("timeout_margin = 0.01", "timeout_margin = 60"))
    again = run_campaign(cfg, workers=0, db=db, retry_failed=True, only=keys)
    assert again.ran == 1 and {r["planner"]: r["status"] for r in again.rows} == {"RRTstar": "done",
                                                                                 "EnergyAStar": "done"}
    con = sqlite3.connect(db)
    assert con.execute("SELECT count(*) FROM runs").fetchone() == (2,)
    con.close()


def test_crashed_task_process_is_recorded_failed(campaign_dir):
    psutil = pytest.importorskip("psutil")
    from ompl_field.benchmark.campaign import execute_task

    spec = load_config(campaign_dir(runs=1, planners=("RRTstar",), extra="timeout_margin = 60")).tasks()[0]
    import threading

    def killer():
        me = psutil.Process()
        for _ in range(6000):
            for ch in me.children():
                try:
                    if "ompl_field.benchmark.campaign.worker" in " ".join(ch.cmdline()):
                        ch.kill()
                        return
                except psutil.NoSuchProcess:
                    pass
            time.sleep(0.01)

    th = threading.Thread(target=killer)
    th.start()
    res = execute_task(spec)
    th.join()
    assert res["status"] == "failed" and res["reason"].startswith("crashed: killed by SIGKILL"), res["reason"]


def _count(db):
    try:
        con = sqlite3.connect(db, timeout=30)
        try:
            return con.execute("SELECT count(*) FROM campaign_tasks").fetchone()[0]
        finally:
            con.close()
    except sqlite3.OperationalError:
        return 0


def _wait_for(pred, proc, what, limit=300.0):
    t0 = time.monotonic()
    while not pred():
        assert proc.poll() is None, f"the campaign ended before {what}: {proc.communicate()}"
        assert time.monotonic() - t0 < limit, f"no {what} after {limit} s"
        time.sleep(0.05)


@pytest.mark.slow
def test_killed_worker_and_interrupt_lose_no_finished_run(campaign_dir):
    """A LocalCluster worker killed mid-campaign (Dask runs its task elsewhere), then the
    campaign interrupted (Ctrl-C: exit 130, one line): the re-run keeps every finished run
    as it was and completes the rest. 24 tasks: the interrupt comes after at least 4 have
    finished, with 2 still in flight and more not started."""
    psutil = pytest.importorskip("psutil")
    cfg = campaign_dir(runs=12)
    db = campaign_dir.dir / "c.db"
    proc = subprocess.Popen([sys.executable, "-m", "ompl_field.cli", "campaign", str(cfg), "--workers", "2",
                             "--db", str(db)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)

    def workers():
        return [p for p in psutil.Process(proc.pid).children() if "spawn_main" in " ".join(p.cmdline())]

    def serving(w):  # the worker has started its fork server: it is up and has taken a task
        try:
            return any("--serve" in c.cmdline() for c in w.children())
        except psutil.NoSuchProcess:
            return False

    try:
        _wait_for(lambda: _count(db) >= 2, proc, "two finished tasks")
        old = workers()
        assert old
        old[0].kill()
        n = _count(db)
        # the interrupt comes once the worker Dask started instead runs tasks too (not while
        # it is still importing: a process being spawned is not the campaign's to report)
        _wait_for(lambda: proc.poll() == 0 or (_count(db) >= n + 2 and any(
            serving(w) for w in workers() if w.pid not in {o.pid for o in old})), proc,
                  "two more finished tasks and the new worker running tasks")
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    if proc.returncode == 0:  # finished before the interrupt arrived: nothing to resume
        pytest.skip("the campaign finished before the interrupt")
    assert proc.returncode == 130 and err.strip().splitlines()[-1] == "ompl-field: interrupted", err
    assert len(err.strip().splitlines()) == 1, err
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA integrity_check").fetchone() == ("ok",)
    # whole tasks only: every finished task has its run, every run its task
    assert con.execute("SELECT count(*) FROM campaign_tasks WHERE runid NOT IN (SELECT id FROM runs)").fetchone() == (0,)
    assert con.execute("SELECT count(*) FROM runs").fetchone() == con.execute(
        "SELECT count(*) FROM campaign_tasks").fetchone()
    con.close()
    before = _rows(db)
    assert 4 <= len(before) <= 24  # all 24 when the interrupt came after the last task, before the exit
    res = run_campaign(cfg, workers=0, db=db)
    after = _rows(db)
    assert (res.skipped, res.ran, len(after)) == (len(before), 24 - len(before), 24)
    assert {k: after[k] for k in before} == before
    assert all(st == "done" for _, st, _, _, _ in after.values())
    # and the whole campaign is the serial one: the tasks the cluster finished, run serially
    # (the resumed ones were run serially just above)
    run_campaign(cfg, workers=0, db=campaign_dir.dir / "serial.db", only=list(before))
    assert before == _rows(campaign_dir.dir / "serial.db")


def test_cli_json_and_bad_config(campaign_dir, capsys):
    from ompl_field.cli import main

    cfg = campaign_dir(runs=1, planners=("EnergyAStar",))
    assert main(["campaign", str(cfg), "--workers", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["tasks"], out["ran"], out["failed"]) == (1, 1, 0) and out["summary"][0]["solved_pct"] == 100.0
    assert main(["campaign", str(cfg), "--list", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["tasks"][0]["finished"] is True
    cfg.write_text(cfg.read_text().replace("runs = 1", "runs = -1"))
    assert main(["campaign", str(cfg)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "campaign.toml, line 2: runs: must be a positive integer, got -1" in err[0]


def test_campaign_plots_have_no_placeholders_and_the_ratio_plot_names_each_problem(campaign_dir, monkeypatch):
    from test_benchmark import _figures, _texts

    (x0, y0), (x1, y1), (x2, y2) = campaign_dir.points[:3]
    cfg = campaign_dir(runs=1, extra="")
    cfg.write_text(cfg.read_text() + f"\n[problems.other]\nfield = \"syn\"\nstart = [{x2}, {y2}]\n"
                                     f"goal = [{x1}, {y1}]\n")
    res = run_campaign(cfg, workers=0, db=campaign_dir.dir / "c.db")
    figs = _figures(monkeypatch)
    res.plot(campaign_dir.dir / "plots")
    for dest, fig in figs:
        assert not any("?" in t for t in _texts(fig)), (dest, _texts(fig))
    ratio = dict(figs)[str(campaign_dir.dir / "plots" / "campaign-ratio.png")]
    labels = ratio.axes[0].get_legend().get_texts()
    names = {p["problem"] for p in res.summary()}
    assert len(names) == 2 and all(any(t.get_text().startswith(n) for t in labels) for n in names)


FAKE_SERVER = r"""
import json, os, pathlib, sys, time
events = sys.argv[1]
for line in sys.stdin:
    job = json.loads(line)
    out, key = pathlib.Path(job["out"]), json.loads(pathlib.Path(job["spec"]).read_text())["key"]
    pid = os.fork()
    if pid == 0:
        def note(what):
            fd = os.open(events, os.O_WRONLY | os.O_APPEND | os.O_CREAT)
            os.write(fd, f"{what} {key}\n".encode())
            os.close(fd)
        (out / "planning").touch()
        if job["gate"]:
            note("ready")
            (out / "ready").touch()
            while not (out / "go").exists():
                time.sleep(0.001)
        note("start")
        if key == "t2":
            os.kill(os.getpid(), 9)  # its planner crashes its process
        time.sleep(0.05)  # the run
        note("end")
        (out / "planned").touch()
        time.sleep(0.05)  # its scoring, log and database
        os._exit(0)
    print(json.dumps({"pid": pid}), flush=True)
    print(json.dumps({"exit": os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])}), flush=True)
"""


def test_serial_campaign_runs_one_planner_at_a_time(tmp_path, monkeypatch):
    """workers = 0: two fork servers take the tasks in turn; a task sets up and waits for
    its turn, and its run starts only after the previous run ended (a fake server logs
    each run's start and end as its task's process would) or its process crashed; every
    task comes back in order."""
    import subprocess as sp

    from ompl_field.benchmark.campaign import runner, worker

    events = tmp_path / "events.txt"
    real = sp.Popen

    class FakeServer(real):
        def __init__(self, args, *a, **k):
            if isinstance(args, list) and worker.SERVE_FLAG in args:
                args = [sys.executable, "-c", FAKE_SERVER, str(events)]
            super().__init__(args, *a, **k)

    monkeypatch.setattr(sp, "Popen", FakeServer)
    specs = [dict(key=f"t{i}", seed=i, time_limit=5.0, timeout_margin=60.0, setup_timeout=60.0) for i in range(6)]
    got = []
    try:
        worker.start_server(runner.SERIAL_SERVERS)
        assert len(worker._Pool.everyone) == 2
        runner._run_serial(specs, lambda spec, res: got.append((spec["key"], res["key"], res["status"])))
    finally:
        worker.close_server()
    assert [(k, r) for k, r, _ in got] == [(s["key"], s["key"]) for s in specs]
    assert got[2][2] == "failed"
    lines = events.read_text().split()
    runs = [(w, k) for w, k in zip(lines[::2], lines[1::2]) if w != "ready"]
    assert len(runs) == 11 and {k for _, k in runs} == {s["key"] for s in specs}
    inside = None  # the task whose run has started and not ended
    for what, key in runs:
        if what == "start":
            assert inside in (None, "t2"), runs  # t2's process died in its run
            inside = key
        else:
            assert (what, inside) == ("end", key), runs
            inside = None
