"""A first run's compilation: announced before it starts, never counted as planning time."""

import time

import numpy as np
import pytest
from numba import njit
from numba.core import event

import ompl_field as of
from ompl_field import compiling


def _fresh():
    @njit(cache=False)
    def twice(x):
        return 2 * x

    return twice


def test_the_first_compilation_is_announced_once_before_it_starts(capsys):
    from ompl_field.cli._common import COMPILING_NOTICE, announce_compiling

    fn = _fresh()
    seen = []
    compiling.on_first_compile(lambda: seen.append(len(fn.overloads)))
    assert fn(2) == 4 and fn(2.5) == 5.0  # two compilations
    assert seen == [0]  # once, before the first had produced anything
    announce_compiling()
    _fresh()(3)
    assert capsys.readouterr().err == COMPILING_NOTICE + "\n"
    _fresh()(4)
    assert capsys.readouterr().err == ""  # one line per process


def test_the_compile_clock_counts_compilations_only():
    fn = _fresh()
    with compiling.compile_clock() as c:
        fn(1)
    assert c.seconds > 0
    with compiling.compile_clock() as c:
        fn(1)  # compiled already
    assert c.seconds == 0.0


def test_plan_configs_leaves_compilation_out_of_the_planning_time(monkeypatch):
    """A compilation of 1 s inside the solve (faked as numba's event) is reported apart."""
    from ompl_field import planner as pl

    solve = pl.EnergyAStar.solve

    def compiling_solve(self, ptc):
        with event.trigger_event("numba:compile", data={"dispatcher": None, "args": None, "return_type": None}):
            time.sleep(1.0)
        return solve(self, ptc)

    monkeypatch.setattr(pl.EnergyAStar, "solve", compiling_solve)
    f = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
    t0 = time.perf_counter()
    ((name, r, seconds),) = pl.plan_configs(f, "medium", (100.0, 100.0), (250.0, 300.0), ["energy-astar"])
    wall = time.perf_counter() - t0
    assert r.extra["compile_seconds"] >= 1.0 and r.extra["seconds"] == seconds
    assert seconds <= wall - r.extra["compile_seconds"]


def test_bench_leaves_compilation_out_of_its_run_times(monkeypatch, tmp_path):
    """The same faked compilation inside a benchmark run: OMPL's log keeps its own clock,
    the study's figures (time_s) leave the compilation out."""
    import sqlite3

    from ompl_field import planner as pl
    from ompl_field.benchmark import run_benchmark

    solve = pl.EnergyAStar.solve

    def compiling_solve(self, ptc):
        with event.trigger_event("numba:compile", data={"dispatcher": None, "args": None, "return_type": None}):
            time.sleep(1.0)
        return solve(self, ptc)

    monkeypatch.setattr(pl.EnergyAStar, "solve", compiling_solve)
    f = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
    ss = of.make_setup(f, "medium", (100.0, 100.0), (250.0, 300.0))
    res = run_benchmark(ss, ["EnergyAStar"], time_limit=120.0, runs=1, log=tmp_path / "b.log", db=tmp_path / "b.db")
    con = sqlite3.connect(res.db)
    (logged,), = con.execute("SELECT time FROM runs").fetchall()
    con.close()
    assert logged >= 1.0 and res.runs[0]["time_s"] <= logged - 1.0
