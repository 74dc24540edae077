"""Planner configurations NAME[param=value,...]: parsed and checked against the parameter
sets OMPL's Benchmark logs, each one its own plannerConfigs row with its settings."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest

import ompl_field as of
from ompl_field.benchmark import check_planners, run_benchmark
from ompl_field.benchmark.configs import parse_config, split_configs
from ompl_field.benchmark.ompl_params import OMPL_PARAMS
from ompl_field.errors import FieldError

from conftest import run_cli

#: the space information's parameters, logged among every planner's common properties
SPACE_PARAMS = {"longest_valid_segment_fraction", "valid_segment_count_factor", "projection.cellsize_factor"}


@pytest.fixture(scope="module")
def small():
    f = of.datasets.synthetic_field(24, 24, cell_size=30.0, seed=5, relief_m=60.0)
    cells = np.argwhere(f.passable)
    return f, tuple(map(float, f.cell_to_world(*cells[0]))), tuple(map(float, f.cell_to_world(*cells[-1])))


def test_parse_names_values_and_errors():
    assert parse_config("rrtstar[ range = 2000 , goal_bias=0.10 ]").name == "RRTstar[range=2000,goal_bias=0.1]"
    assert parse_config("energy-astar[moves=16,refine=0.5]").name == "EnergyAStar[moves=16,refine=0.5]"
    assert parse_config("BITstar[use_k_nearest=false]").params == (("use_k_nearest", "0"),)
    assert split_configs("EnergyAStar,RRTstar[range=2,goal_bias=0.1], BITstar") == [
        "EnergyAStar", "RRTstar[range=2,goal_bias=0.1]", "BITstar"]
    assert check_planners("EnergyAStar,energyastar,EnergyAStar[refine=0.25]") == ["EnergyAStar",
                                                                                  "EnergyAStar[refine=0.25]"]
    with pytest.raises(FieldError, match=r"RRTstar has no parameter 'rnage'; accepted: .*goal_bias.*\brange\b"):
        parse_config("RRTstar[rnage=5]")
    with pytest.raises(FieldError, match=r"RRTstar parameter range must be a non-negative finite number, got 'x'"):
        parse_config("RRTstar[range=x]")
    with pytest.raises(FieldError, match=r"EnergyAStar parameter moves must be one of 8, 16, 32, got '12'"):
        parse_config("EnergyAStar[moves=12]")
    with pytest.raises(FieldError, match=r"paper-astar has no parameter 'moves'; accepted: refine, refine_method"):
        parse_config("paper-astar[moves=16]")
    with pytest.raises(FieldError, match=r"unknown planner 'Nope'"):
        check_planners("EnergyAStar,Nope[range=1]")


def test_each_configuration_is_its_own_planner_config_row_with_its_settings(small, tmp_path):
    f, a, b = small
    ss = of.make_setup(f, "medium", a, b)
    names = ["EnergyAStar", "EnergyAStar[moves=16,refine=0.5]", "RRTstar", "RRTstar[range=50,goal_bias=0.1]",
             "BITstar[samples_per_batch=200]", "InformedRRTstar[rewire_factor=2]"]
    res = run_benchmark(ss, names, time_limit=0.2, runs=1, log=tmp_path / "c.log", db=tmp_path / "c.db")
    assert [r["planner"] for r in res.summary()] == names
    con = sqlite3.connect(tmp_path / "c.db")
    rows = {n: s for n, s in con.execute("SELECT name, settings FROM plannerConfigs")}
    runs = dict(con.execute("SELECT plannerConfigs.name, COUNT(*) FROM runs JOIN plannerConfigs "
                            "ON runs.plannerid = plannerConfigs.id GROUP BY plannerConfigs.name"))
    con.close()
    assert sorted(rows) == sorted("geometric_" + n for n in names) and set(runs.values()) == {1}
    settings = {n[len("geometric_"):]: dict(ln.split(" = ", 1) for ln in s.split("\n;") if ln)
                for n, s in rows.items()}
    assert settings["RRTstar[range=50,goal_bias=0.1]"]["range"] == "50"
    assert settings["RRTstar[range=50,goal_bias=0.1]"]["goal_bias"] == "0.1"
    assert settings["RRTstar"]["goal_bias"] == "0.05"
    assert settings["BITstar[samples_per_batch=200]"]["samples_per_batch"] == "200"
    assert settings["InformedRRTstar[rewire_factor=2]"]["rewire_factor"] == "2"
    lat, ref = settings["EnergyAStar"], settings["EnergyAStar[moves=16,refine=0.5]"]
    assert (lat["moves"], lat["refine"], ref["moves"], ref["refine"]) == ("8", "0", "16", "0.5")
    # the parameter names accepted are the ones OMPL's Benchmark logs for the planner
    for name, planner in (("RRTstar", "RRTstar"), ("BITstar[samples_per_batch=200]", "BITstar"),
                          ("InformedRRTstar[rewire_factor=2]", "InformedRRTstar")):
        logged = {k for k in settings[name] if k not in SPACE_PARAMS and not k.startswith("projection.")}
        assert logged == set(OMPL_PARAMS[planner]), planner


def test_bench_cli_bad_configuration_is_one_line(small, tmp_path):
    f, a, b = small
    f.to_geotiffs(tmp_path / "dem.tif", tmp_path / "lc.tif")
    common = ["bench", "--dem", tmp_path / "dem.tif", "--landcover", tmp_path / "lc.tif",
              "--start", f"{a[0]},{a[1]}", "--goal", f"{b[0]},{b[1]}", "--log", tmp_path / "d.log"]
    for spec, words in (("EnergyAStar,RRTstar[rnage=5]", ["'rnage'", "accepted:", "range"]),
                        ("BITstar[samples_per_batch=-3]", ["samples_per_batch", "'-3'"]),
                        ("EnergyAStar[refine=fast]", ["refine", "'fast'"])):
        p = run_cli(*common, "--planners", spec)
        assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
        assert p.stderr.startswith("ompl-field: error: ") and all(w in p.stderr for w in words), p.stderr
        assert not (tmp_path / "d.log").exists()


def test_planners_lists_each_planners_parameters():
    import json

    p = run_cli("planners", "--json")
    assert p.returncode == 0, p.stderr
    rows = {r["name"]: r["params"] for r in json.loads(p.stdout)["planners"]}
    assert {"range", "goal_bias", "rewire_factor"} <= set(rows["RRTstar"]) <= set(OMPL_PARAMS["RRTstar"])
    assert rows["EnergyAStar"][:2] == ["moves", "refine"] and "samples_per_batch" in rows["BITstar"]
    for name, params in rows.items():  # every listed numeric or boolean parameter takes 1
        for k in params:
            if k not in ("refine_method", "heuristic", "costs", "moves"):
                assert parse_config(f"{name}[{k}=1]").params == ((k, "1"),)
