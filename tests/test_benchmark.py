"""Planner comparison studies: OMPL log -> SQLite through the wheel's own statistics script,
solutions checked by the same validators, seeded repeats, planner registry, CLI."""

import json
import math
import sqlite3
import subprocess
import sys

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import pytest

import ompl_field as of
from conftest import PATIENCE_S, run_cli
from ompl_field.benchmark import (DEFAULT_PLANNERS, OMPL_PLANNERS, PROXY_PLANNERS, check_planners,
                                  run_benchmark)
from ompl_field.errors import FieldError


@pytest.fixture(scope="module")
def small():
    f = of.datasets.synthetic_field(24, 24, cell_size=30.0, seed=5, relief_m=60.0)
    cells = np.argwhere(f.passable)
    return f, tuple(map(float, f.cell_to_world(*cells[0]))), tuple(map(float, f.cell_to_world(*cells[-1])))


def planner_runs(db):
    con = sqlite3.connect(db)
    try:
        return con.execute(
            "SELECT plannerConfigs.name, COUNT(*), SUM(runs.solved), MIN(runs.field_energy) FROM runs "
            "JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id GROUP BY plannerConfigs.name").fetchall()
    finally:
        con.close()


def test_registry_is_every_geometric_planner_the_wheel_binds():
    bound = {n for n in dir(og) if isinstance(getattr(og, n), type) and issubclass(getattr(og, n), ob.Planner)}
    assert set(OMPL_PLANNERS) == bound
    assert {"RRTstar", "InformedRRTstar", "BITstar", "FMT", "PRMstar"} <= bound
    assert set(PROXY_PLANNERS) == {"PRM", "PRMstar"}


def test_unknown_planner_is_an_error_listing_the_valid_ones():
    with pytest.raises(FieldError, match=r"unknown planner 'RRTstr'.*valid: .*EnergyAStar.*RRTstar"):
        check_planners("EnergyAStar,RRTstr")
    assert check_planners("EnergyAStar, RRTstar,EnergyAStar") == ["EnergyAStar", "RRTstar"]


def test_log_of_every_planner_loads_into_sqlite_with_all_runs(small, tmp_path):
    f, a, b = small
    ss = of.make_setup(f, "medium", a, b)
    names = ["EnergyAStar", "paper-astar"] + list(OMPL_PLANNERS)
    # what is asserted of this short study holds whatever each planner achieved in 0.1 s
    # (16 planners x 2 runs: most of them use their whole time limit)
    res = run_benchmark(ss, names, time_limit=0.1, runs=2, seed=1, log=tmp_path / "b.log", db=tmp_path / "b.db")
    assert [p.split("/")[-1] for p in res.logs] == ["b.log", "b.proxy.log"]
    rows = planner_runs(res.db)
    assert len(rows) == len(names)  # every planner is in the database ...
    assert all(n == 2 for _, n, _, _ in rows)  # ... with both of its runs
    con = sqlite3.connect(res.db)
    assert con.execute("SELECT COUNT(*) FROM experiments").fetchone()[0] == 2  # main + PRM proxy
    con.close()
    summary = {r["planner"]: r for r in res.summary()}
    assert all(r["runs"] == 2 for r in summary.values())
    assert summary["PRMstar"]["objective"] == "path-length (proxy)"
    assert "PRMstar" in res.table() and "EnergyAStar" in res.table()
    files = res.plot(tmp_path / "b")
    assert all((tmp_path / n).stat().st_size > 1000 for n in ("b-energy.png", "b-progress.png")), files


def test_energy_astar_logs_the_optimum_a_plain_solve_finds(small, tmp_path):
    # EnergyAStar ends when it has the route, so its runs get all the time they need
    f, a, b = small
    res = run_benchmark(of.make_setup(f, "medium", a, b), ["EnergyAStar"], time_limit=PATIENCE_S, runs=2,
                        log=tmp_path / "e.log", db=tmp_path / "e.db")
    ss2 = of.make_setup(f, "medium", a, b)
    ss2.setPlanner(of.EnergyAStar(ss2.getSpaceInformation()))
    ss2.solve(PATIENCE_S)
    [(name, n, solved, best)] = planner_runs(res.db)
    assert (name, n, solved) == ("geometric_EnergyAStar", 2, 2)
    assert best == pytest.approx(of.Route.from_setup(ss2).energy_j, rel=1e-9)
    assert res.summary()[0]["solved_pct"] == 100.0


def test_the_wheels_statistics_script_reads_our_log(small, tmp_path):
    # the console script the wheel installs, run by hand on our log, as a user would
    f, a, b = small
    ss = of.make_setup(f, "medium", a, b)
    res = run_benchmark(ss, ["EnergyAStar", "RRTstar", "BITstar", "InformedRRTstar", "FMT"], time_limit=0.2,
                        runs=1, log=tmp_path / "x.log")
    proc = subprocess.run([sys.executable, "-m", "ompl.ompl_benchmark_statistics", "-d", str(tmp_path / "x.db"),
                           res.logs[0]], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    con = sqlite3.connect(tmp_path / "x.db")
    n = con.execute("SELECT COUNT(DISTINCT plannerid), COUNT(*) FROM runs").fetchone()
    con.close()
    assert n == (5, 5)


def test_violations_of_a_baseline_are_counted_not_hidden(tmp_path):
    # a ridge too steep for the large vehicle between start and goal, a gentle pass at the
    # south end: traditional A* (no slope limits) goes over the ridge, EnergyAStar round it
    rows, cols = 21, 21
    r, c = np.mgrid[0:rows, 0:cols]
    z = 100.0 + np.where(np.abs(c - 10) <= 1, 40.0, 0.0) * (r < 18)
    f = of.FieldModel.from_arrays(z.astype(float), np.full((rows, cols), 2), 10.0)
    a, b = f.cell_to_world(4, 2), f.cell_to_world(4, 18)
    ss = of.make_setup(f, "large", tuple(map(float, a)), tuple(map(float, b)))
    res = run_benchmark(ss, ["EnergyAStar", "traditional-astar"], time_limit=PATIENCE_S, runs=1,
                        log=tmp_path / "v.log", db=tmp_path / "v.db")
    s = {r["planner"]: r for r in res.summary()}
    assert s["EnergyAStar"]["slope_violations"] == 0 and s["EnergyAStar"]["valid_solutions"] == 1
    trad = s["traditional-astar"]
    assert trad["solved_pct"] == 100.0 and trad["slope_violations"] > 0 and trad["invalid_motions"] > 0
    assert trad["valid_solutions"] == 0 and math.isnan(trad["best_valid_energy_j"])
    # the same validators: each counted motion is one the setup's MotionValidator rejects
    run = next(r for r in res.runs if r["planner"] == "traditional-astar")
    con = sqlite3.connect(res.db)
    got = con.execute("SELECT runs.slope_violations, runs.invalid_motions FROM runs JOIN plannerConfigs ON "
                      "runs.plannerid = plannerConfigs.id WHERE plannerConfigs.name = ?",
                      ("geometric_traditional-astar",)).fetchone()
    con.close()
    assert got == (run["slope_violations"], run["invalid_motions"])


def test_seeded_runs_repeat_energy_astar_exactly(small, tmp_path):
    f, a, b = small
    out = []
    for i in range(2):
        ss = of.make_setup(f, "medium", a, b)
        res = run_benchmark(ss, ["EnergyAStar"], time_limit=PATIENCE_S, runs=2, seed=7,
                            log=tmp_path / f"s{i}.log")
        out.append([(r["energy_j"], r["length_m"], r["vertices"]) for r in res.runs if r["planner"] == "EnergyAStar"])
    assert out[0] == out[1] and len(out[0]) == 2 and out[0][0] == out[0][1]


def test_bad_arguments_are_one_clear_error(small, tmp_path):
    f, a, b = small
    ss = of.make_setup(f, "medium", a, b)
    with pytest.raises(FieldError, match="time limit"):
        run_benchmark(ss, ["EnergyAStar"], time_limit=0, log=tmp_path / "a.log")
    with pytest.raises(FieldError, match="runs"):
        run_benchmark(ss, ["EnergyAStar"], runs=0, log=tmp_path / "a.log")
    with pytest.raises(FieldError, match=r"\.log"):
        run_benchmark(ss, ["EnergyAStar"], log=tmp_path / "a.txt")
    with pytest.raises(FieldError, match="make_setup"):
        run_benchmark(og.SimpleSetup(ob.SE2StateSpace()), ["EnergyAStar"], log=tmp_path / "a.log")
    assert not list(tmp_path.iterdir())


cli = run_cli


def test_bench_cli_json_and_errors(small, tmp_path):
    f, a, b = small
    f.to_geotiffs(tmp_path / "dem.tif", tmp_path / "lc.tif")
    common = ["bench", "--dem", str(tmp_path / "dem.tif"), "--landcover", str(tmp_path / "lc.tif"),
              "--start", f"{a[0]},{a[1]}", "--goal", f"{b[0]},{b[1]}"]
    p = cli(*common, "--planners", "energy-astar,rrtstar,PRMstar", "--time", "0.2", "--runs", "1",
            "--log", str(tmp_path / "c.log"), "--db", str(tmp_path / "c.db"), "--plots", str(tmp_path / "c"),
            "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert [r["planner"] for r in out["summary"]] == ["EnergyAStar", "RRTstar", "PRMstar"]  # aliases, any case
    assert out["command"] == "bench" and out["vehicle"] == "medium"  # the shared JSON schema
    assert {"name", "crs", "source_crs", "points_crs", "cell_size"} <= set(out["field"])
    assert len(planner_runs(tmp_path / "c.db")) == 3 and (tmp_path / "c-energy.png").exists()
    p = cli(*common, "--planners", "EnergyAStar,Nope", "--log", str(tmp_path / "d.log"))
    assert p.returncode == 2 and "unknown planner 'Nope'" in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and not (tmp_path / "d.log").exists()
    p = cli("planners", "--json")
    assert p.returncode == 0
    listed = json.loads(p.stdout)
    assert {r["name"] for r in listed["planners"]} == set(check_planners(",".join(r["name"] for r in listed["planners"])))
    assert {n.split("[")[0] for n in DEFAULT_PLANNERS} <= {r["name"] for r in listed["planners"]} and "PRMstar" in p.stdout


def test_dubins_benchmark_and_plots_without_energy_objective(small, tmp_path):
    f, a, b = small
    ss = of.make_setup(f, "medium", a, b, objective="planar", space="dubins")
    # both planners end on their first solution: the time limit only stops a broken one
    res = run_benchmark(ss, ["EnergyAStar", "RRTConnect"], time_limit=PATIENCE_S, runs=1, log=tmp_path / "d.log")
    s = {r["planner"]: r for r in res.summary()}
    assert s["EnergyAStar"]["solved_pct"] == 100.0 and s["EnergyAStar"]["invalid_motions"] == 0
    assert all(np.isfinite(r["energy_j"]) for r in res.runs if r["exact"])
    assert len(res.plot(tmp_path / "d")) == 2


def test_benchmark_leaves_no_console_files_in_the_working_directory(small, tmp_path, monkeypatch):
    f, a, b = small
    monkeypatch.chdir(tmp_path)
    ss = of.make_setup(f, "medium", a, b)
    run_benchmark(ss, ["EnergyAStar"], time_limit=0.2, runs=1, log="only.log")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["only.log"]


def test_bench_cli_rejects_bad_run_arguments_before_loading(tmp_path):
    for flags, msg in ((["--time", "0"], "time limit"), (["--runs", "0"], "runs"),
                       (["--log", str(tmp_path / "x.txt")], ".log")):
        p = cli("bench", "--dem", str(tmp_path / "missing.tif"), "--landcover", str(tmp_path / "missing.tif"),
                "--start", "1,2", "--goal", "3,4", *flags)
        assert p.returncode == 2 and msg in p.stderr and "missing.tif" not in p.stderr, p.stderr


def _figures(monkeypatch):
    """The figures the plots would save, kept instead (their texts are what a reader sees)."""
    from ompl_field import export
    from ompl_field.benchmark import plots

    figs = []

    def keep(fig, dest, **kw):
        figs.append((str(dest), fig))
        return str(dest)

    monkeypatch.setattr(plots, "save_figure", keep)
    monkeypatch.setattr(export, "save_figure", keep)
    return figs


def _texts(fig):
    return [t.get_text() for t in fig.texts] + [t.get_text() for ax in fig.axes for t in
                                                 (ax.title, *ax.texts, *(ax.get_legend().get_texts()
                                                                         if ax.get_legend() else []))]


def test_the_progress_plot_names_the_planners_it_leaves_out_and_why(monkeypatch, tmp_path):
    from ompl_field.benchmark import BenchResult

    runs = [dict(planner=p, exact=True, energy_j=5e6, violations=0, time_s=0.5, objective="energy")
            for p in ("EnergyAStar", "RRTstar", "BITstar", "PRMstar")]
    res = BenchResult(runs, {"RRTstar": [[(0.2, 6e6), (0.8, 5e6)]]}, [], None,
                      dict(field="f", vehicle="medium", objective="energy", space="lattice", time_limit_s=1.0, runs=1),
                      planners=["EnergyAStar", "RRTstar", "BITstar", "PRMstar"])
    figs = _figures(monkeypatch)
    res.plot(tmp_path / "b")
    progress = dict(figs)[str(tmp_path / "b-progress.png")]
    note = " ".join(t for t in _texts(progress) if t.startswith("not shown"))
    assert "BITstar (OMPL records no best-cost progress" in note and "PRMstar (planned with the path-length proxy" in note
    assert "RRTstar" not in note and "EnergyAStar" not in note



def test_bit_star_progress_is_recorded_though_it_logs_its_best_cost_as_double(small, tmp_path):
    """BIT* names the property "best cost DOUBLE" (the RRT* family: "best cost REAL")."""
    f, a, b = small
    res = run_benchmark(of.make_setup(f, "medium", a, b), ["BITstar"], time_limit=0.3, runs=1,
                        log=tmp_path / "p.log", db=tmp_path / "p.db")
    assert "best cost DOUBLE" in (tmp_path / "p.log").read_text()
    assert len(res.progress.get("BITstar", [])) == 1 and res.progress["BITstar"][0]


def test_in_process_conversion_equals_the_statistics_script_and_restores_its_sqlite(small, tmp_path):
    # the campaign's tasks convert their log in process, without disk syncs (a temporary
    # renamed into place): the same tables and rows as the wheel's script makes
    import ompl._benchmark_statistics as stats

    from ompl_field.benchmark.sqlite import to_sqlite

    f, a, b = small
    res = run_benchmark(of.make_setup(f, "medium", a, b), ["RRTstar"], time_limit=0.1, runs=2, seed=3,
                        log=tmp_path / "s.log", db=tmp_path / "s.db")
    to_sqlite(res.logs, tmp_path / "p.db", records=res.runs, in_process=True)
    assert stats.sqlite3 is sqlite3  # the module's own sqlite3 again

    def dump(p):
        con = sqlite3.connect(p)
        try:
            assert con.execute("PRAGMA journal_mode").fetchone()[0] == "delete"  # nothing persisted
            names = [n for (n,) in con.execute("SELECT name FROM sqlite_master WHERE type IN ('table', 'view') "
                                               "ORDER BY name")]
            return {n: con.execute(f'SELECT * FROM "{n}"').fetchall() for n in names}
        finally:
            con.close()

    script, inproc = dump(res.db), dump(tmp_path / "p.db")
    assert set(script) == set(inproc) and len(script["runs"]) == 2
    assert script == inproc
    with pytest.raises(Exception):
        to_sqlite([tmp_path / "missing.log"], tmp_path / "q.db", in_process=True)
    assert stats.sqlite3 is sqlite3 and not (tmp_path / "q.db").exists()
