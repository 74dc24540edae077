"""Outputs: checked writable before planning, replaced as a set or not at all, created
with the umask's mode, and nothing on stderr after the command's last line."""

import json
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import ompl_field as of
from conftest import corner_pair
from ompl_field.export import route_set_paths


def cli(*args, umask=None, timeout=300, script=False, **kw):
    exe = [str(Path(sys.executable).with_name("ompl-field"))] if script else [sys.executable, "-m", "ompl_field.cli"]
    return subprocess.run([*exe, *map(str, args)], capture_output=True, text=True, timeout=timeout,
                          preexec_fn=(lambda: os.umask(umask)) if umask is not None else None, **kw)


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    return corner_pair(tmp_path_factory.mktemp("outputs"), 20, seed=11, relief_m=60.0)


def one_line(err):
    assert err.endswith("\n") and len(err.splitlines()) == 1 and "Traceback" not in err, err[-3000:]
    return err.strip()


# -- every output path is checked before anything is loaded or planned -------------------

NO_LOAD = textwrap.dedent('''
    import sys
    import ompl_field as of

    def loaded(*a, **k):
        raise AssertionError("rasters loaded before the outputs were checked")

    of.FieldModel.from_files = of.datasets.demo_field = loaded
    try:
        from ompl_field.cli import entry
    except ImportError:  # before the console entry existed
        from ompl_field.cli import main
        entry = lambda argv: sys.exit(main(argv))
    entry(sys.argv[1:])
''')


def unwritable_cases(tmp, pair):
    """(argv, the path the error must name)."""
    d, a, b = pair
    blocker = tmp / "a-file"
    blocker.write_text("not a folder")
    targets = tmp / "targets.csv"
    targets.write_text(f"name,x,y\nP,{a}\nQ,{b}\n")
    field = ["--dem", d / "dem.tif", "--landcover", d / "lc.tif"]
    ab = ["--start", a, "--goal", b]
    return [
        (["plan", *field, *ab, "--out", blocker / "route.geojson"], blocker / "route.geojson"),
        (["tour", *field, "--targets", targets, "--out", blocker / "t.geojson"], blocker / "t.geojson"),
        (["demo", "--out", blocker / "demo"], blocker / "demo"),
        (["bench", *field, *ab, "--log", blocker / "b.log"], blocker / "b.log"),
        (["bench", *field, *ab, "--log", tmp / "b.log", "--db", blocker / "b.db"], blocker / "b.db"),
        (["bench", *field, *ab, "--log", tmp / "b.log", "--plots", blocker / "p"], blocker / "p-energy.png"),
    ]


def test_unwritable_outputs_exit_2_naming_the_path_before_loading(pair, tmp_path):
    # today: the rasters are loaded and the whole search runs (23 s on a 4000x4000 field)
    # before the output fails as "internal error: NotADirectoryError"
    for args, path in unwritable_cases(tmp_path, pair):
        r = subprocess.run([sys.executable, "-c", NO_LOAD, *map(str, args)], capture_output=True, text=True,
                           timeout=120)
        line = one_line(r.stderr)
        assert r.returncode == 2, (args, r.stderr)
        assert line.startswith("ompl-field: error: cannot write") and str(path) in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file", "targets.csv"]  # not even a probe is left


def test_an_output_that_is_a_directory_is_refused_before_planning(pair, tmp_path):
    d, a, b = pair
    (tmp_path / "route.png").mkdir()
    (tmp_path / "route.geojson").write_text("old")
    r = cli("plan", "--dem", d / "dem.tif", "--landcover", d / "lc.tif", "--start", a, "--goal", b,
            "--out", tmp_path / "route.geojson")
    assert r.returncode == 2 and f"{tmp_path / 'route.png'} (--out): it is a directory" in one_line(r.stderr)
    assert (tmp_path / "route.geojson").read_text() == "old"  # today: replaced, and a new route.csv
    assert sorted(p.name for p in tmp_path.iterdir()) == ["route.geojson", "route.png"]


# -- a set of outputs is all or nothing ------------------------------------------------

def test_output_set_replaces_every_file_or_none(tmp_path):
    from ompl_field.outputs import atomic_write, output_set

    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old a")
    b.write_text("old b")
    with pytest.raises(RuntimeError):
        with output_set():
            with atomic_write(a) as tmp:
                tmp.write_text("new a")
            with atomic_write(b) as tmp:
                tmp.write_text("half of b")
                raise RuntimeError("disk full")
    assert (a.read_text(), b.read_text()) == ("old a", "old b")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]
    with output_set():
        with atomic_write(a) as tmp:
            tmp.write_text("new a")
        assert a.read_text() == "old a"  # staged until the set ends
        with atomic_write(b) as tmp:
            tmp.write_text("new b")
    assert (a.read_text(), b.read_text()) == ("new a", "new b")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]


@pytest.fixture(scope="module")
def route():
    f = of.datasets.synthetic_field(16, 16, cell_size=30.0, seed=2, relief_m=40.0)
    from ompl_field.planner import plan_configs  # (of.planner exists only once something imported it)

    cells = np.argwhere(f.passable)
    r = plan_configs(f, "medium", f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1]), ["energy-astar"])[0][1]
    return f, r


def test_a_failing_png_replaces_neither_geojson_nor_csv(route, tmp_path, monkeypatch):
    from ompl_field import export
    from ompl_field.cli._common import write_route_outputs

    f, r = route
    old = {"route.geojson": "old", "route.csv": "old", "route.png": "old"}
    for name, text in old.items():
        (tmp_path / name).write_text(text)

    def broken_png(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(export, "write_png", broken_png)
    with pytest.raises(OSError):
        write_route_outputs(f, [("energy-astar", r, 0.0)], tmp_path / "route.geojson", "t")
    assert {p.name: p.read_text() for p in tmp_path.iterdir()} == old  # today: new .geojson and .csv
    monkeypatch.undo()
    files = write_route_outputs(f, [("energy-astar", r, 0.0)], tmp_path / "route.geojson", "t")
    assert [Path(p).name for p in files] == [q.name for q in route_set_paths(tmp_path / "route.geojson")]
    assert (tmp_path / "route.png").read_bytes()[:4] == b"\x89PNG"


def test_bench_files_are_one_set(tmp_path, monkeypatch):
    """The logs are staged until the database is made from them (the statistics script
    reads the staged logs); a failing database replaces no log."""
    import sqlite3

    from ompl_field import benchmark
    from ompl_field.outputs import output_set
    from ompl_field.benchmark import sqlite as bench_sqlite

    f = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=5, relief_m=30.0)
    cells = np.argwhere(f.passable)
    ss = of.make_setup(f, "medium", f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1]))
    (tmp_path / "b.log").write_text("old")

    def locked(db, records):
        raise sqlite3.OperationalError("database is locked")

    with monkeypatch.context() as m:
        m.setattr(bench_sqlite, "add_field_columns", locked)  # where to_sqlite looks it up
        with pytest.raises(sqlite3.OperationalError):
            with output_set():
                benchmark.run_benchmark(ss, ["EnergyAStar"], time_limit=1.0, runs=1, log=tmp_path / "b.log",
                                        db=tmp_path / "b.db")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.log"] and (tmp_path / "b.log").read_text() == "old"
    with output_set():
        res = benchmark.run_benchmark(ss, ["EnergyAStar"], time_limit=1.0, runs=1, log=tmp_path / "b.log",
                                      db=tmp_path / "b.db")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.db", "b.log"] and res.db == str(tmp_path / "b.db")
    assert (tmp_path / "b.log").read_text() != "old"


# -- modes follow the umask -------------------------------------------------------------

def test_outputs_follow_the_umask(pair, tmp_path):
    d, a, b = pair
    r = cli("plan", "--dem", d / "dem.tif", "--landcover", d / "lc.tif", "--start", a, "--goal", b,
            "--out", tmp_path / "route.geojson", umask=0o027)
    assert r.returncode == 0, r.stderr
    modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in tmp_path.iterdir()}
    assert modes == dict.fromkeys([q.name for q in route_set_paths(tmp_path / "route.geojson")], 0o640)  # today 0600


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077], ids=oct)
def test_atomic_write_follows_the_umask(tmp_path, umask):
    from ompl_field.outputs import atomic_write

    old = os.umask(umask)
    try:
        with atomic_write(tmp_path / "x.json") as tmp:
            tmp.write_text("{}")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "x.json").stat().st_mode) == 0o666 & ~umask


# -- nothing after the last line; -v shows an internal error's traceback ---------------

def test_nothing_is_printed_after_the_last_line(pair, tmp_path):
    # today: ~37 lines of nanobind "leaked instances" at exit, without a final newline
    d, a, b = pair
    r = cli("plan", "--dem", d / "dem.tif", "--landcover", d / "lc.tif", "--start", a, "--goal", b,
            "--out", tmp_path / "r.geojson", "--json")
    assert (r.returncode, r.stderr) == (0, "")
    assert json.loads(r.stdout)["energy_j"] > 0
    r = cli("plan", "--demo", "--start", "A")  # argparse's own usage error
    assert r.returncode == 2 and r.stderr.endswith("the following arguments are required: --goal (see ompl-field plan -h)\n")


def test_the_console_script_is_quiet_too(pair):
    if not Path(sys.executable).with_name("ompl-field").exists():
        pytest.skip("the console script is not installed beside this interpreter")
    d, a, b = pair
    r = cli("plan", "--dem", d / "dem.tif", "--landcover", d / "lc.tif", "--start", a, "--goal", b, script=True)
    assert (r.returncode, r.stderr) == (0, "") and r.stdout.endswith("\n")
    r = cli("plan", "--dem", d / "dem.tif", "--landcover", d / "lc.tif", "--start", "abc", "--goal", b, script=True)
    assert r.returncode == 2 and one_line(r.stderr).startswith("ompl-field: error: --start")


BROKEN = textwrap.dedent('''
    import sys
    import ompl_field.cli.vehicles as v

    def run(args):
        raise RuntimeError("boom")

    v.run = run  # what add_parser registers
    try:
        from ompl_field.cli import entry
    except ImportError:  # before the console entry existed
        from ompl_field.cli import main
        entry = lambda argv: sys.exit(main(argv))
    entry(sys.argv[1:])
''')


def test_internal_error_is_one_line_and_with_v_also_its_traceback():
    r = subprocess.run([sys.executable, "-c", BROKEN, "vehicles"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and one_line(r.stderr) == "ompl-field: internal error: RuntimeError: boom"
    r = subprocess.run([sys.executable, "-c", BROKEN, "-v", "vehicles"], capture_output=True, text=True,
                       timeout=120)
    lines = r.stderr.splitlines()
    assert r.returncode == 1 and lines[0] == "Traceback (most recent call last):"  # today: no traceback
    assert ', in run\nRuntimeError: boom\n' in r.stderr  # the traceback reaches the command's frame
    assert lines[-1] == "ompl-field: internal error: RuntimeError: boom"


def test_main_returns_the_exit_code_in_process(capsys):
    from ompl_field.cli import main

    assert main(["vehicles", "--json"]) == 0
    assert "medium" in json.loads(capsys.readouterr().out)
    assert main(["plan", "--demo", "--start", "A", "--goal", "B", "--out", "/proc/version/route.geojson"]) == 2
    assert "cannot write /proc/version/route.geojson (--out)" in capsys.readouterr().err
