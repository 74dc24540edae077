"""EnergyAStar's settings: one validated record (PlannerSettings), declared as the planner's
OMPL parameters: ``planner.params()`` lists and sets them as OMPL's ParamSet does, and a
Benchmark log records them where OMPL records a C++ planner's (read back with OMPL's own
log parser)."""

from __future__ import annotations

import dataclasses
import sqlite3

import ompl.geometric as og
import ompl.tools as ot
import pytest

import ompl_field as of
from ompl_field.benchmark import run_benchmark, save_log
from ompl_field.planner_settings import PlannerSettings


@pytest.fixture(scope="module")
def setup():
    field = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
    return of.make_setup(field, "medium", start=(100.0, 100.0), goal=(250.0, 300.0))


def _solve(ss, planner):
    ss.setPlanner(planner)
    ss.solve(30.0)
    assert ss.haveExactSolutionPath()
    return planner.lattice_cost


def test_params_list_every_setting_and_read_like_ompls(setup):
    p = of.EnergyAStar(setup.getSpaceInformation(), moves=16, refine=True, refine_time=0.5)
    names = {f.name for f in dataclasses.fields(PlannerSettings)} - {"refine_time"}  # refine: seconds, 0 none
    assert p.params().getParamNames() == sorted(names)
    values = p.params().getParams()
    assert (values["moves"], values["refine"], values["turning"], values["objective"]) == ("16", "0.5", "1", "energy")
    # OMPL's own planners: the same text for the same kinds of value (bool 0/1, %g numbers)
    rrt = og.RRT(setup.getSpaceInformation())
    rrt.setGoalBias(0.25)
    assert "goal_bias = 0.25\nintermediate_states = 0\n" in rrt.printSettings()
    assert p.params().print().startswith("bend = cell\nchunk = 100000\n")
    # printSettings stays OMPL's (the C++ one, which Benchmark calls): a Python override breaks it


def test_the_wheel_binds_no_paramset(setup):
    """The quirk ompl_field.params stands in for: on the ompl 2.0.1 wheel a planner's C++
    ParamSet cannot reach Python (when this fails, the wheel binds it: declare through it)."""
    with pytest.raises(TypeError, match="ParamSet"):
        og.RRT(setup.getSpaceInformation()).params()


def test_setting_a_param_changes_the_search(setup):
    si = setup.getSpaceInformation()
    eight = _solve(setup, of.EnergyAStar(si))
    sixteen = _solve(setup, of.EnergyAStar(si, moves=16))
    assert sixteen < eight  # the knight moves pay here: the two settings differ in what they find
    p = of.EnergyAStar(si)
    assert p.params().setParam("moves", "16") is True and p.settings.moves == 16
    assert _solve(setup, p) == sixteen
    assert p.params().setParam("moves", "8") is True and _solve(setup, p) == eight
    # an invalid value or an unknown name is refused, as OMPL's ParamSet refuses it, and changes nothing
    assert p.params().setParam("moves", "12") is False and p.params().setParam("range", "1") is False
    assert p.params().setParam("heuristic", "distance") is False  # only the cell search has eq. 3
    assert p.settings == PlannerSettings(objective="energy")
    with pytest.raises(of.FieldError, match="moves must be one of 8, 16, 32, got 12"):
        p.params().set("moves", "12")
    p.params().setParam("refine", "0.25")
    assert (p.settings.refine, p.settings.refine_time) == (True, 0.25)


def test_settings_are_validated_once_where_they_are_made():
    with pytest.raises(of.FieldError, match="search must be one of heading, cell, got 'x'"):
        PlannerSettings(search="x")
    with pytest.raises(of.FieldError, match="runs on the 8 paper moves only"):
        of.PAPER_BASELINES["paper-astar"].replace(moves=16)
    with pytest.raises(of.FieldError, match="heuristic 'distance' .* needs the planar or surface objective"):
        PlannerSettings(objective="energy", heuristic="distance", search="cell")
    with pytest.raises(of.FieldError, match="no setting 'range'"):
        PlannerSettings().replace(range=3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        of.PAPER_BASELINES["energy-astar"].moves = 16  # type: ignore[misc]


def test_benchmark_log_records_the_declared_params_as_ompl_reads_them(setup, tmp_path):
    log = tmp_path / "b.log"
    run_benchmark(setup, ["EnergyAStar[moves=16]", "paper-astar", "RRT"], time_limit=0.5, runs=1, log=log)
    text = log.read_text()
    # the header's parameter names, as OMPL writes RRT's
    assert "Aware of the following parameters: goal_bias intermediate_states range" in text
    want = of.EnergyAStar(setup.getSpaceInformation(), moves=16, reuse_lattice=False).params()
    assert f"Aware of the following parameters: {' '.join(want.getParamNames())}" in text
    # OMPL's own log parser (what ompl_benchmark_statistics runs) reads them into plannerConfigs
    db = tmp_path / "b.db"
    ot.readBenchmarkLog(str(db), [str(log)], False)
    con = sqlite3.connect(db)
    rows = dict(con.execute("SELECT name, settings FROM plannerConfigs"))
    con.close()
    settings = {n.split("_", 1)[1]: dict(ln.split(" = ", 1) for ln in s.split("\n;") if ln) for n, s in rows.items()}
    ours = settings["EnergyAStar[moves=16]"]
    assert {k: ours[k] for k in want.getParamNames()} == want.getParams()
    assert (ours["moves"], ours["reuse_lattice"], ours["search"]) == ("16", "0", "heading")
    paper = settings["paper-astar"]
    assert (paper["search"], paper["heuristic"], paper["moves"]) == ("cell", "paper", "8")
    assert settings["RRT"]["goal_bias"] == "0.05" and "moves" not in settings["RRT"]


def _arena_settings(log, db):
    """``{planner: {parameter: value}}`` as OMPL's own log parser stores them (plannerConfigs)."""
    ot.readBenchmarkLog(str(db), [str(log)], False)
    con = sqlite3.connect(db)
    rows = dict(con.execute("SELECT name, settings FROM plannerConfigs"))
    con.close()
    return {n.split("_", 1)[1]: dict(ln.split(" = ", 1) for ln in s.split("\n;") if ln) for n, s in rows.items()}


def test_an_ompl_scripts_own_benchmark_logs_the_params_set_through_them(setup, tmp_path):
    p = of.EnergyAStar(setup.getSpaceInformation(), name="ours")
    assert p.params().setParam("moves", "32") and p.params().setParam("turning", "false")
    rrt = og.RRT(setup.getSpaceInformation())
    bm = ot.Benchmark(setup, "own")
    bm.addPlanner(p)
    bm.addPlanner(rrt)
    req = ot.Request()
    req.maxTime, req.runCount, req.displayProgress, req.saveConsoleOutput = 0.5, 1, False, False
    bm.benchmark(req)
    save_log(bm, tmp_path / "own.log", planners=[p, rrt])
    settings = _arena_settings(tmp_path / "own.log", tmp_path / "own.db")
    assert (settings["ours"]["moves"], settings["ours"]["turning"]) == ("32", "0")
    assert "moves" not in settings["RRT"] and settings["RRT"]["range"]
