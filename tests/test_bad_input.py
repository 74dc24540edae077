"""Bad input on the command line (issue 9): exit 2 (3 for no route), one line on stderr
that names the file, flag or value and what is wrong, no traceback.

Every command-line case is one ``ompl-field`` process, forked from one that imported the
command line once (a fresh process spends most of its 0.6-1 s importing), once per module,
and the tests read their results.
Each case's comment says what the command did before this change."""

import json
import math
import re

import numpy as np
import pytest
from affine import Affine

import ompl_field as of
from ompl_field.errors import GridTooLargeError
from ompl_field.friction import PAPER_FRICTION
from ompl_field.tours import read_targets

from conftest import CliForkServer, run_cli, write_tif

# what nanobind prints at interpreter exit (another part of issue 9) is not our output
_NANOBIND = re.compile(r"^(nanobind: | - |See https://nanobind)")


run = run_cli


def err_lines(stderr):
    return [ln for ln in stderr.splitlines() if ln.strip() and not _NANOBIND.match(ln)]


def one_line(r, code=2):
    """The single stderr line of a run that must exit with ``code``."""
    lines = err_lines(r.stderr)
    assert r.returncode == code, r.stderr
    assert len(lines) == 1 and lines[0].startswith("ompl-field"), r.stderr
    assert "Traceback" not in r.stderr
    return lines[0]


A, B = "-95,95", "95,-95"  # NW and SE corner cells of the field below
F = ["--dem", "{d}/dem.tif", "--landcover", "{d}/lc.tif"]
AB = [f"--start={A}", f"--goal={B}"]  # "=": the old parser took "-95,95" for a flag
NOFILES = ["--dem", "{d}/missing-dem.tif", "--landcover", "{d}/missing-lc.tif"]

#: case -> (arguments, exit code, text the one stderr line contains); ``{d}`` is the folder
#: of the files below. Cases with a None text are checked by their own test.
CASES = {
    # --cell-size <= 0, nan, inf. Before: -5 "internal error: ValueError: negative dimensions are not
    # allowed" (exit 1); 0 "lc.tif: landcover does not overlap the DEM dem.tif"; nan "internal error:
    # ValueError: cannot convert float NaN to integer"; inf "internal error: CPLE_AppDefinedError: Invalid
    # dataset dimensions : 0 x 0"
    "cell-size -5": (["plan", *F, *AB, "--cell-size", "-5"], 2,
                     "--cell-size must be a positive finite number of metres, got -5"),
    "cell-size 0": (["plan", *F, *AB, "--cell-size", "0"], 2,
                    "--cell-size must be a positive finite number of metres, got 0"),
    "cell-size nan": (["plan", *F, *AB, "--cell-size", "nan"], 2,
                      "--cell-size must be a positive finite number of metres, got nan"),
    "cell-size inf": (["plan", *F, *AB, "--cell-size", "inf"], 2,
                      "--cell-size must be a positive finite number of metres, got inf"),
    # before: 0 silently meant the default 90 m; -5 "internal error: ValueError: cell_size must be ..."
    "demo plan cell-size 0": (["plan", "--demo", "--start", "A", "--goal", "B", "--cell-size", "0"], 2,
                              "--cell-size must be a positive finite number of metres, got 0"),
    "demo cell-size -5": (["demo", "--no-tour", "--cell-size", "-5", "--out", "{d}/demo-out"], 2,
                          "--cell-size must be a positive finite number of metres, got -5"),
    # too small for memory. Before: "internal error: MemoryError: Unable to allocate 5.89 TiB for an array
    # with shape (900000, 900000)" / "... 7.18 PiB ..." for the demo (exit 1)
    "cell-size 0.001": (["plan", *F, *AB, "--cell-size", "0.001"], 2, None),
    "demo plan cell-size 0.001": (["plan", "--demo", "--start", "A", "--goal", "B", "--cell-size", "0.001"], 2,
                                  None),
    "demo cell-size 0.001": (["demo", "--cell-size", "0.001", "--out", "{d}/demo-out"], 2, None),
    # before: "dem.tif: elevation must be a 2-D array of at least 2x2 cells, got shape (1, 1)"
    "cell-size 1e6": (["plan", *F, *AB, "--cell-size", "1e6"], 2,
                      "dem.tif: a cell size of 1e+06 m leaves 1x1 cells of the 200 x 200 m extent; at least 2x2 "
                      "are needed (a cell size of at most 100 m)"),
    # --time <= 0 or nan. Before: accepted (exit 0)
    "time 0": (["plan", *F, *AB, "--time", "0"], 2, "--time must be a positive number of seconds, got 0"),
    "time nan": (["plan", *F, *AB, "--time", "nan"], 2, "--time must be a positive number of seconds, got nan"),
    "time -1": (["plan", *F, *AB, "--time", "-1"], 2, "--time must be a positive number of seconds, got -1"),
    "demo time 0": (["demo", "--no-tour", "--time", "0", "--out", "{d}/demo-out"], 2,
                    "--time must be a positive number of seconds, got 0"),
    # before: "ompl-field plan: error: argument --start: expected one argument" after 5 lines of usage
    "minus signs": (["plan", *F, "--start", "-95,-95", "--goal", "95,95", "--json", "--time", "inf"], 0, None),
    # before: the same exit 2, the line said "start (...)" / "goal (...)", not the flag; nan,1 was
    # "start (nan, 1) is outside the raster bounds"
    "start outside": (["plan", *F, "--start", "1e6,1e6", f"--goal={B}"], 2,
                      "--start (1000000.0, 1000000.0) is outside the raster bounds x [-100.0, 100.0], y [-100.0, 100.0]"),
    "goal outside": (["plan", *F, f"--start={A}", "--goal=-1000,-2"], 2,
                     "--goal (-1000.0, -2.0) is outside the raster bounds"),
    "goal on water": (["plan", *F, f"--start={A}", "--goal", "5,5"], 2,
                      "--goal (5.0, 5.0) lies on a water cell (class 6), impassable"),
    "start nan": (["plan", *F, "--start", "nan,1", f"--goal={B}"], 2,
                  "--start must be finite X,Y, got 'nan,1'"),
    # before: "<dem.tif>: landcover class code(s) 9 missing from the friction table (it has 1, 2, 3, 4, 5, 6)"
    "landcover code 9": (["plan", "--dem", "{d}/dem.tif", "--landcover", "{d}/lc9.tif", *AB], 2,
                         "{d}/lc9.tif: landcover class code(s) 9 missing from the friction table"),
    # before: "dem.tif: landcover class code(s) 100, 101, 102, 103, 104 missing from the friction table"
    # (values truncated to codes; a real DEM listed hundreds of codes on one line)
    "landcover is a DEM": (["plan", "--dem", "{d}/dem.tif", "--landcover", "{d}/dem.tif", *AB], 2,
                           "{d}/dem.tif: landcover values must be integer class codes, found 103.62 "
                           "(is this an elevation raster?)"),
    # before: the planner's warning "ompl-field: energy-astar: no route ..." and then the command's line
    "no route": (["plan", "--dem", "{d}/dem.tif", "--landcover", "{d}/wall.tif", *AB], 3, None),
    "no route -v": (["-v", "plan", "--dem", "{d}/dem.tif", "--landcover", "{d}/wall.tif", *AB], 3, None),
    # targets. Before: "internal error: TypeError: ..." (exit 1)
    "point with one number": (["tour", *F, "--targets", "{d}/one-number.geojson"], 2,
                              "{d}/one-number.geojson: feature 1: a Point needs coordinates [x, y], got [95]"),
    # before: "bom.csv: expected a CSV header 'name,x,y'"
    "csv with BOM": (["tour", *F, "--targets", "{d}/bom.csv", "--json"], 0, None),
    # before: "internal error: UnicodeDecodeError: 'utf-8' codec can't decode byte 0xfc ..." (exit 1)
    "latin-1 csv": (["tour", *F, "--targets", "{d}/latin1.csv", "--json"], 0, None),
    # before: nan was read as a coordinate, then "target B (nan, -95) is outside the raster bounds"
    "target nan": (["tour", *F, "--targets", "{d}/nan.csv"], 2,
                   "{d}/nan.csv: line 3: coordinates of 'B' must be finite, got 'nan', '-95'"),
    "target inf": (["tour", *F, "--targets", "{d}/inf.geojson"], 2,
                   "{d}/inf.geojson: feature 0: coordinates of 'A' must be finite, got -95, inf"),
    # before: the line named the target but not the file
    "target outside": (["tour", *F, "--targets", "{d}/outside.csv"], 2,
                       "{d}/outside.csv: target B (5000.0, 0.0) is outside the raster bounds"),
    # before the DEM is read. Before: "missing-dem.tif: DEM file does not exist" (after reading the
    # DEM, had it existed); --start Z was checked after the leg matrix's rasters were read
    "targets missing": (["tour", *NOFILES, "--targets", "{d}/nope.csv"], 2,
                        "{d}/nope.csv: cannot read targets (No such file or directory)"),
    "tour start not a target": (["tour", *NOFILES, "--targets", "{d}/ab.csv", "--start", "Z"], 2,
                                "--start 'Z' is not a target in {d}/ab.csv (targets: A, B)"),
    # the first hour's other slips. Before: "unknown vehicle ''; choose one of ..."
    "empty vehicle": (["tour", *NOFILES, "--targets", "{d}/ab.csv", "--vehicle", ""], 2,
                      "empty vehicle name; choose one of medium, large"),
    # before: the same (these were right already and stay so)
    "friction file missing": (["plan", *F, *AB, "--friction", "{d}/nope.json"], 2,
                              "{d}/nope.json: cannot read friction table (No such file or directory)"),
    "friction unknown": (["plan", *F, *AB, "--friction", "bogus"], 2,
                         "friction must be one of ['nlcd', 'paper', 'worldcover'] or a .json/.toml file, got 'bogus'"),
    "dem is a directory": (["plan", "--dem", "{d}", "--landcover", "{d}/lc.tif", *AB], 2,
                           "{d}: the DEM raster is a directory, not a regular file"),
    "landcover not a raster": (["plan", "--dem", "{d}/dem.tif", "--landcover", "{d}/notraster.tif", *AB], 2,
                               "{d}/notraster.tif: cannot read landcover raster ("),
    # before: "usage: ..." (5 lines) then "ompl-field plan: error: argument --cell-size: invalid float ..."
    "cell-size abc": (["plan", *F, *AB, "--cell-size", "abc"], 2,
                      "ompl-field plan: error: argument --cell-size: invalid float value: 'abc' "
                      "(see ompl-field plan -h)"),
    # before: read the DEM first, then "--planner must be one of ..."
    "planner unknown": (["plan", *NOFILES, *AB, "--planner", "dijkstra"], 2, "--planner must be one of EnergyAStar,"),
    # before: --landcover silently ignored
    "demo with landcover": (["plan", "--demo", "--landcover", "{d}/lc.tif", "--start", "A", "--goal", "B"], 2,
                            "--landcover applies to --dem; the demo terrain has its own landcover and friction"),
    # before: "runs must be a positive integer, got 0"; "time limit must be a positive number of seconds"
    "bench runs 0": (["bench", *F, *AB, "--runs", "0", "--log", "{d}/b.log"], 2,
                     "--runs must be a positive integer, got 0"),
    "bench time nan": (["bench", *F, *AB, "--time", "nan", "--log", "{d}/b.log"], 2,
                       "--time (the time limit per run) must be a positive finite number of seconds, got nan"),
}


@pytest.fixture(scope="module")
def d(tmp_path_factory):
    """A 20x20, 10 m bowl centred on the origin of EPSG:3857 (x, y in [-100, 100]: points
    with minus signs), all soil but a water pond at rows/cols 8..11, and files around it."""
    d = tmp_path_factory.mktemp("bad")
    r, c = np.mgrid[0:20, 0:20]
    z = (100.0 + 0.02 * ((r - 10.0) ** 2 + (c - 10.0) ** 2)).astype("float32")
    lc = np.full((20, 20), 2, dtype="int16")
    lc[8:12, 8:12] = 6
    tf = Affine(10.0, 0, -100.0, 0, -10.0, 100.0)
    write_tif(d / "dem.tif", z, crs="EPSG:3857", transform=tf)
    write_tif(d / "lc.tif", lc, crs="EPSG:3857", transform=tf)
    lc9 = lc.copy()
    lc9[0, 0] = 9
    write_tif(d / "lc9.tif", lc9, crs="EPSG:3857", transform=tf)
    wall = np.full((20, 20), 2, dtype="int16")
    wall[:, 10] = 6
    write_tif(d / "wall.tif", wall, crs="EPSG:3857", transform=tf)
    (d / "notraster.tif").write_text("not a raster\n")
    (d / "ab.csv").write_text(f"name,x,y\nA,{A}\nB,{B}\n")
    (d / "bom.csv").write_bytes(f"name,x,y\r\nA,{A}\r\nB,{B}\r\n".encode("utf-8-sig"))
    (d / "latin1.csv").write_bytes(f"name,x,y\nGipfel Süd,{A}\nB,{B}\n".encode("latin-1"))
    (d / "nan.csv").write_text(f"name,x,y\nA,{A}\nB,nan,-95\n")
    (d / "outside.csv").write_text(f"name,x,y\nA,{A}\nB,5000,0\n")

    def pt(name, xy):
        return {"type": "Feature", "geometry": {"type": "Point", "coordinates": xy}, "properties": {"name": name}}

    (d / "one-number.geojson").write_text(json.dumps(
        {"type": "FeatureCollection", "features": [pt("A", [-95, 95]), pt("B", [95])]}))
    (d / "inf.geojson").write_text(json.dumps(
        {"type": "FeatureCollection", "features": [pt("A", [-95, float("inf")]), pt("B", [95, -95])]}))
    return d


@pytest.fixture(scope="module")
def results(d, tmp_path_factory):
    """Every case of CASES, each in its own process forked from one that has imported the
    command line (conftest.CliForkServer); one case also as a fresh
    ``python -m ompl_field.cli`` process, which must give the very same result."""
    fresh_case = "goal on water"  # reads both rasters and builds the field: numba's kernels run
    server = CliForkServer(tmp_path_factory.mktemp("cases"))
    try:
        got = {k: server(*(a.format(d=d) for a in args)) for k, (args, _, _) in CASES.items()}
    finally:
        server.close()
    fresh = run(*(a.format(d=d) for a in CASES[fresh_case][0]))
    forked = got[fresh_case]
    assert (fresh.returncode, fresh.stdout, fresh.stderr) == (forked.returncode, forked.stdout, forked.stderr)
    return got


@pytest.mark.parametrize("case", [k for k, v in CASES.items() if v[2] is not None])
def test_one_line_naming_what_is_wrong(results, d, case):
    _, code, text = CASES[case]
    assert text.format(d=d) in one_line(results[case], code)


@pytest.mark.parametrize("case", ["cell-size 0.001", "demo plan cell-size 0.001", "demo cell-size 0.001"])
def test_cell_size_too_small_for_memory_is_refused_before_allocating(results, case):
    line = one_line(results[case])
    assert line.startswith("ompl-field: error: --cell-size 0.001: ")
    assert re.search(r"a \d+x\d+ grid of 0.001 m cells needs about [\d.]+ [KMGTPE]iB of memory to plan on, "
                     r"but only [\d.]+ [KMGT]iB is available", line), line
    fit = float(re.search(r"--cell-size ([\d.e+]+) or more would fit", line).group(1))
    assert 0.001 < fit < 90


def test_demo_refusals_write_nothing(results, d):
    assert not (d / "demo-out").exists()


def test_points_with_minus_signs(results):
    r = results["minus signs"]
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["start"] == [-95.0, -95.0] and out["goal"] == [95.0, 95.0]


@pytest.mark.parametrize("case", ["no route", "no route -v"])
def test_no_route_is_printed_once(results, case):
    r = results[case]
    assert r.returncode == 3, r.stderr
    lines = [ln for ln in err_lines(r.stderr) if "no route" in ln]
    assert lines == ["ompl-field: no route: no route for vehicle medium from start (-95, 95) to goal (95, -95)"]
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("case, names", [("csv with BOM", ["A", "B"]), ("latin-1 csv", ["B", "Gipfel Süd"])])
def test_spreadsheet_csv_is_read(results, case, names):
    r = results[case]
    assert r.returncode == 0, r.stderr
    assert sorted(json.loads(r.stdout)["order"]) == names


# ---------------------------------------------------------------- library
def test_normalise_argv():
    from ompl_field.cli._common import normalise_argv

    assert normalise_argv(["plan", "--start", "-1,-2", "--goal", "-.5,3", "--time", "-1"]) == \
        ["plan", "--start=-1,-2", "--goal=-.5,3", "--time", "-1"]
    assert normalise_argv(["tour", "--start", "-A"]) == ["tour", "--start", "-A"]  # a name, not a number
    assert normalise_argv(["plan", "--", "--start", "-1,2"]) == ["plan", "--", "--start", "-1,2"]


@pytest.mark.parametrize("relax", [True, False])
def test_memory_estimate_is_honest(tmp_path, relax, monkeypatch):
    """The estimate covers what a query allocates (the default relaxation, and the full
    heading search without it), and is not far above it."""
    import tracemalloc

    import ompl_field.search_store as S
    from ompl_field.memory import query_memory_bytes
    from ompl_field.planner import EnergyAStar

    # the search's stores as np.zeros, which tracemalloc sees whole (their lazy mappings
    # take memory only for the pages written, tracemalloc sees none of it)
    monkeypatch.setattr(S, "LAZY_ZEROS_MIN_BYTES", 1 << 62)

    n = 500
    f = of.datasets.synthetic_field(n, n, cell_size=30.0, seed=3, relief_m=400.0, smooth=10)
    f.to_geotiffs(tmp_path / "d.tif", tmp_path / "l.tif")
    cells = np.argwhere(f.passable)
    a, b = f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1])
    del f

    def query():
        g = of.FieldModel.from_files(tmp_path / "d.tif", tmp_path / "l.tif")
        ss = of.make_setup(g, "medium", a, b)
        ss.setPlanner(EnergyAStar(ss.getSpaceInformation(), relax=relax))
        assert ss.solve(600.0)

    query()  # imports and compiled kernels out of the way
    tracemalloc.start()
    try:
        query()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    est = query_memory_bytes(n, n, full_heading=not relax)
    print(f"peak {peak / n**2:.1f} B/cell, estimate {est / n**2:.1f} B/cell")
    assert peak <= est <= 1.6 * peak, (peak, est)


def test_too_large_grid_is_refused_by_the_library(tmp_path, monkeypatch, tif_pair):
    import ompl_field.memory as mem

    monkeypatch.setattr(mem, "available_memory_bytes", lambda: 5_000)
    dem, lc = tif_pair
    with pytest.raises(GridTooLargeError, match=r"dem.tif: a 20x20 grid of 10 m cells needs about .* but only "
                                                r"4.88 KiB is available; a cell size of [\d.]+ m or more would fit") as ei:
        of.FieldModel.from_files(dem, lc)
    e = ei.value
    assert (e.rows, e.cols, e.cell_size, e.available) == (20, 20, 10.0, 5_000) and e.needed > 5_000
    assert mem.query_memory_bytes(math.ceil(200 / e.fitting_cell_size), math.ceil(200 / e.fitting_cell_size)) \
        <= 20_000
    monkeypatch.setattr(mem, "available_memory_bytes", lambda: 10**9)
    f = of.FieldModel.from_files(dem, lc)
    monkeypatch.setattr(mem, "available_memory_bytes", lambda: 20_000)
    with pytest.raises(GridTooLargeError):
        f.resampled(1.0)
    with pytest.raises(of.RasterError, match="cell_size must be a positive finite number of metres, got nan"):
        f.resampled(float("nan"))
    with pytest.raises(of.RasterError, match="cell_size must be a positive finite number of metres, got -1"):
        of.FieldModel.from_files(dem, lc, cell_size=-1)


def test_read_targets_encodings_and_separators(tmp_path):
    p = tmp_path / "t.csv"
    cases = {
        "utf-8-sig": ("name,x,y\nÉtang,1,2\nB,3,4\n", "utf-8-sig"),
        "utf-16": ("name\tx\ty\nÉtang\t1\t2\nB\t3\t4\n", "utf-16"),
        "cp1252 semicolons, decimal commas": ("name;x;y\nÉtang €;1,5;2\nB;3;4,25\n", "cp1252"),
    }
    for what, (text, enc) in cases.items():
        p.write_bytes(text.encode(enc))
        got = read_targets(p)
        assert list(got.values()) in ([(1.0, 2.0), (3.0, 4.0)], [(1.5, 2.0), (3.0, 4.25)]), what
        assert list(got)[0].startswith("Étang"), what
    p.write_bytes(b"PK\x03\x04\x14\x00\x06\x00")
    with pytest.raises(of.TourError, match="not a text file"):
        read_targets(p)
    g = tmp_path / "t.geojson"
    g.write_text(json.dumps({"type": "FeatureCollection", "features": {"a": 1}}))
    with pytest.raises(of.TourError, match="no list of features"):
        read_targets(g)
    g.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [1, 2]}, "properties": {"name": None}},
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [3, "x"]}}]}))
    with pytest.raises(of.TourError, match=r"feature 1: coordinates of 'T1' are not numbers"):
        read_targets(g)


def test_missing_codes_are_listed_up_to_twelve():
    lc = np.arange(100, 131).reshape(1, -1).repeat(2, axis=0)
    with pytest.raises(of.FrictionError, match=r"^codes.tif: landcover class code\(s\) 100, 101, .*, 111 and 19 more "
                                               r"missing from the friction table \(it has 1, 2, 3, 4, 5, 6\)$"):
        of.FieldModel(np.zeros(lc.shape), lc, PAPER_FRICTION, 10.0, name="dem.tif",
                      landcover_name="codes.tif")


def test_format_bytes_never_writes_an_exponent():
    from ompl_field.memory import format_bytes

    assert format_bytes(512) == "512 B"
    assert format_bytes(1536) == "1.5 KiB"
    assert format_bytes(1000 * 2**20) == "1000 MiB"  # (not 1e+03)
    assert format_bytes(1010.4 * 2**30) == "1010 GiB"
    assert format_bytes(3 * 2**50 * 1024) == "3072 PiB"
