"""Inputs with a bounded cost (ompl_field.inputs): special files refused before they are
opened, text inputs up to a size limit, nesting and YAML aliases bounded, campaign and
tour expansions refused with their count before anything runs; library inputs of the
wrong kind refused by name; a landcover nodata code the friction table names.

Command-line cases run in processes forked from one that imported the command line
(conftest.CliForkServer); each case's comment says what the command did before. The
server's per-case timeout only catches a hang of a broken build: every refusal here is
made before any work of the size asked for, whatever the machine's speed."""

import json
import os
import re

import numpy as np
import pytest
from affine import Affine

import ompl_field as of
from ompl_field.crs import as_crs
from ompl_field.friction import load_friction
from ompl_field.inputs import MAX_TEXT_BYTES, MAX_YAML_NODES, InputLimitError, load_yaml, parse_json, read_bounded

from ompl_field.tours import read_targets

from conftest import CliForkServer, write_tif

_NANOBIND = re.compile(r"^(nanobind: | - |See https://nanobind)")


def one_line(r, code=2):
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not _NANOBIND.match(ln)]
    assert r.returncode == code, r.stderr
    assert len(lines) == 1 and lines[0].startswith("ompl-field: error: "), r.stderr
    return lines[0]


A, B = "-95,95", "95,-95"
F = ["--dem", "{d}/dem.tif", "--landcover", "{d}/lc.tif"]
AB = [f"--start={A}", f"--goal={B}"]


def _deep_json(n):
    return "[" * n + "]" * n


def _yaml_bomb(levels=8, width=9):
    """The "billion laughs": each level a list of ``width`` aliases of the one before."""
    lines = ['a0: &a0 ["lol"]']
    for i in range(1, levels + 1):
        lines.append(f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * width)}]")
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def d(tmp_path_factory):
    """The 20x20, 10 m bowl of test_bad_input (EPSG:3857, x, y in [-100, 100]) and the
    special and oversized files the cases read."""
    d = tmp_path_factory.mktemp("limits")
    r, c = np.mgrid[0:20, 0:20]
    z = (100.0 + 0.02 * ((r - 10.0) ** 2 + (c - 10.0) ** 2)).astype("float32")
    lc = np.full((20, 20), 2, dtype="int16")
    lc[8:12, 8:12] = 6
    tf = Affine(10.0, 0, -100.0, 0, -10.0, 100.0)
    write_tif(d / "dem.tif", z, crs="EPSG:3857", transform=tf)
    write_tif(d / "lc.tif", lc, crs="EPSG:3857", transform=tf)
    # landcover whose nodata value -32768 is also the code of a class in the friction table
    lcn = lc.copy()
    lcn[:, :5] = -32768
    write_tif(d / "lc-nodata-class.tif", lcn, crs="EPSG:3857", transform=tf, nodata=-32768)
    (d / "friction-32768.json").write_text(json.dumps({"-32768": 0.3, "2": 0.4, "6": None}))
    os.mkfifo(d / "fifo.tif")
    os.mkfifo(d / "fifo.csv")
    os.mkfifo(d / "fifo.json")
    os.mkfifo(d / "fifo.toml")
    os.mkfifo(d / "fifo.wkt")
    (d / "adir.tif").mkdir()
    (d / "ab.csv").write_text(f"name,x,y\nA,{A}\nB,{B}\n")
    with open(d / "big.csv", "wb") as fh:  # sparse: one byte over the limit, no disk used
        fh.truncate(MAX_TEXT_BYTES + 1)
    (d / "deep.geojson").write_text(_deep_json(100_000))
    (d / "deep.json").write_text('{"1": ' + _deep_json(100_000) + "}")
    (d / "many.csv").write_text("name,x,y\n" + "".join(f"T{i},{A}\n" for i in range(10_000)))
    # campaigns: refused while the file is read, --list so that none would run
    (d / "bomb.yaml").write_text(_yaml_bomb() + "runs: 1\n")
    head = 'time_limits = [1.0]\nplanners = ["EnergyAStar"]\n[fields.f]\ndem = "dem.tif"\nlandcover = "lc.tif"\n'
    (d / "points1001.csv").write_text("name,x,y\n" + "".join(f"p{i},{-95 + i % 10},{95 - i // 100}\n"
                                                              for i in range(1001)))
    (d / "allpairs.toml").write_text(head + '[problems.g]\nfield = "f"\npoints = "points1001.csv"\npairs = "all"\n')
    one = f'[problems.p]\nfield = "f"\nstart = [{A}]\ngoal = [{B}]\n'
    (d / "runs1e12.toml").write_text("runs = 1000000000000\n" + head + one)
    (d / "runs1e6.toml").write_text("runs = 1000000\n" + head + one)
    (d / "product.toml").write_text("runs = 10000\n" + head.replace("[1.0]", "[1, 2, 3, 4, 5, 6]").replace(
        '["EnergyAStar"]', '["EnergyAStar", "RRTConnect"]') + one)
    return d


#: case -> (arguments, text the one stderr line contains); exit 2 unless the case says.
CASES = {
    # before: blocked forever in GDAL's open
    "fifo dem": (["plan", "--dem", "{d}/fifo.tif", "--landcover", "{d}/lc.tif", *AB],
                 "{d}/fifo.tif: the DEM raster is a FIFO (named pipe), not a regular file"),
    "fifo landcover": (["plan", "--dem", "{d}/dem.tif", "--landcover", "{d}/fifo.tif", *AB],
                       "{d}/fifo.tif: the landcover raster is a FIFO (named pipe), not a regular file"),
    # before: "cannot read DEM raster (... is a directory ...)"-like GDAL messages, or GDAL's directory drivers
    "directory dem": (["plan", "--dem", "{d}/adir.tif", "--landcover", "{d}/lc.tif", *AB],
                      "{d}/adir.tif: the DEM raster is a directory, not a regular file"),
    # before: read /dev/zero until the kernel's OOM killer ended it (24 GB)
    "dev zero targets": (["tour", *F, "--targets", "/dev/zero"],
                         "/dev/zero: the targets file is a character device, not a regular file"),
    # before: blocked forever reading the FIFO
    "fifo targets": (["tour", *F, "--targets", "{d}/fifo.csv"],
                     "{d}/fifo.csv: the targets file is a FIFO (named pipe), not a regular file"),
    "fifo friction": (["plan", *F, *AB, "--friction", "{d}/fifo.json"],
                      "{d}/fifo.json: the friction table is a FIFO (named pipe), not a regular file"),
    "fifo vehicle": (["plan", *F, *AB, "--vehicle", "{d}/fifo.toml"],
                     "{d}/fifo.toml: the vehicle profile is a FIFO (named pipe), not a regular file"),
    # before: blocked forever (GDAL reads a CRS from a file it names)
    "fifo crs": (["plan", *F, *AB, "--crs", "{d}/fifo.wkt"],
                 "{d}/fifo.wkt: the --crs file is a FIFO (named pipe), not a regular file"),
    "fifo campaign": (["campaign", "{d}/fifo.toml", "--list"],
                      "{d}/fifo.toml: the campaign file is a FIFO (named pipe), not a regular file"),
    # before: read whole (any size)
    "big targets": (["tour", *F, "--targets", "{d}/big.csv"],
                    "{d}/big.csv: the targets file is larger than 4 MiB, the limit on text inputs"),
    # before: "internal error: RecursionError: maximum recursion depth exceeded ..." (exit 1)
    "deep geojson": (["tour", *F, "--targets", "{d}/deep.geojson"],
                     "{d}/deep.geojson: not valid JSON (JSON nested too deeply"),
    "deep friction": (["plan", *F, *AB, "--friction", "{d}/deep.json"],
                      "{d}/deep.json: not a valid JSON friction table (JSON nested too deeply"),
    # before: no result after 200 s (10,000 leg searches, 10^8 legs)
    "10000 targets": (["tour", *F, "--targets", "{d}/many.csv"],
                      "{d}/many.csv: 10000 targets would take 10000 leg searches over the field and 99990000 legs; "
                      "a tour takes at most 50 targets"),
    # before: ran past 120 s
    "yaml bomb": (["campaign", "{d}/bomb.yaml", "--list"],
                  f"{{d}}/bomb.yaml: YAML expands to more than {MAX_YAML_NODES} nodes"),
    # before: never ended (1,001,000 pairs expanded and placed one by one)
    "all pairs of 1001 points": (["campaign", "{d}/allpairs.toml", "--list"],
                                 "{d}/allpairs.toml, line 6: problems: the campaign expands to 1001000 tasks "
                                 "(1001000 problems x 1 time limits x 1 planners x 1 runs, up to 278 h of planning "
                                 "at the time limits); a campaign takes at most 100000 tasks"),
    # before: MemoryError after 76 s (exit 1); 1e6: grew without starting a task
    "runs 1e12": (["campaign", "{d}/runs1e12.toml", "--list"],
                  "{d}/runs1e12.toml, line 1: runs: must be a positive integer up to 10000, got 1000000000000"),
    "runs 1e6": (["campaign", "{d}/runs1e6.toml", "--list"],
                 "{d}/runs1e6.toml, line 1: runs: must be a positive integer up to 10000, got 1000000"),
    "tasks product": (["campaign", "{d}/product.toml", "--list"],
                      "{d}/product.toml, line 7: problems: the campaign expands to 120000 tasks (1 problems x 6 "
                      "time limits x 2 planners x 10000 runs, up to 117 h of planning at the time limits); a "
                      "campaign takes at most 100000 tasks"),
}

#: cases that succeed: (arguments, exit code)
GOOD = {
    # before: "start (-95, 95) lies on a nodata landcover cell, impassable" (exit 2): the class -32768 the
    # friction table names was read as the file's nodata
    "nodata code in the friction table": (["plan", "--dem", "{d}/dem.tif", "--landcover", "{d}/lc-nodata-class.tif",
                                           "--friction", "{d}/friction-32768.json", *AB, "--json"], 0),
}


@pytest.fixture(scope="module")
def results(d, tmp_path_factory):
    server = CliForkServer(tmp_path_factory.mktemp("cases"))
    try:
        return {k: server(*(a.format(d=d) for a in args), timeout=120)
                for k, (args, _) in {**CASES, **GOOD}.items()}
    finally:
        server.close()


@pytest.mark.parametrize("case", list(CASES))
def test_refused_with_one_line(results, d, case):
    assert one_line(results[case]).startswith("ompl-field: error: " + CASES[case][1].format(d=d)), results[case].stderr


def test_nodata_code_named_by_the_friction_table_is_a_class(results):
    r = results["nodata code in the friction table"]
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["start"] == [-95.0, 95.0]


# ---------------------------------------------------------------- library: files
def test_read_bounded_reads_at_most_the_limit_plus_one(tmp_path, monkeypatch):
    p = tmp_path / "t.txt"
    p.write_bytes(b"x" * 10)
    assert read_bounded(p, "text", ValueError, limit=10) == b"x" * 10
    p.write_bytes(b"x" * 1000)
    got = []
    real = os.read
    monkeypatch.setattr(os, "read", lambda fd, n: got.append(real(fd, n)) or got[-1])
    with pytest.raises(ValueError, match=r"t.txt: the text is larger than 10 bytes, the limit on text inputs"):
        read_bounded(p, "text", ValueError, limit=10)
    assert sum(map(len, got)) == 11


def test_library_readers_refuse_special_files(tmp_path):
    # links to /dev/null, a device that reads as empty (the FIFOs, which would block a reader that
    # opened them, are the command-line cases: their processes have a timeout)
    for name in ("t.csv", "f.toml", "v.json"):
        (tmp_path / name).symlink_to("/dev/null")
    with pytest.raises(of.TourError, match="t.csv: the targets file is a character device, not a regular file"):
        read_targets(tmp_path / "t.csv")
    with pytest.raises(of.FrictionError, match="f.toml: the friction table is a character device"):
        load_friction(tmp_path / "f.toml")
    with pytest.raises(of.VehicleError, match="v.json: the vehicle profile is a character device"):
        of.vehicle(str(tmp_path / "v.json"))
    with pytest.raises(of.FieldError, match="/dev/null: the crs file is a character device"):
        as_crs("/dev/null")


def test_deep_json_and_toml_are_malformed_input(tmp_path):
    with pytest.raises(InputLimitError, match="JSON nested too deeply"):
        parse_json(_deep_json(100_000))
    assert parse_json(_deep_json(50)) == eval(_deep_json(50))  # a reasonable depth reads as before
    (tmp_path / "v.json").write_text('{"name": ' + _deep_json(100_000) + "}")
    with pytest.raises(of.VehicleError, match="not a valid vehicle profile .JSON nested too deeply"):
        of.vehicle(str(tmp_path / "v.json"))
    (tmp_path / "f.toml").write_text("1 = " + _deep_json(100_000) + "\n")
    with pytest.raises(of.FrictionError, match="TOML nested too deeply"):
        load_friction(tmp_path / "f.toml")


def test_yaml_aliases_are_counted_as_their_expansion():
    # 8 levels of 9: 9**8 lists once expanded; refused after at most MAX_YAML_NODES steps
    with pytest.raises(InputLimitError, match=f"YAML expands to more than {MAX_YAML_NODES} nodes"):
        load_yaml(_yaml_bomb())
    with pytest.raises(InputLimitError, match="YAML expands to more than 50 nodes"):
        load_yaml("a: &a [1, *a]\n", max_nodes=50)  # an alias inside itself: an endless expansion
    data, lines = load_yaml(_yaml_bomb(levels=2, width=3))  # small: read as before, with its lines
    assert data["a2"] == [[["lol"]] * 3] * 3
    assert lines[("a2",)] == 3 and lines[("a2", 1, 0)] == 1  # an alias's item: the line of what it refers to


def test_yaml_bomb_in_a_campaign_is_a_config_error(tmp_path):
    pytest.importorskip("yaml")
    from ompl_field.benchmark.campaign import CampaignConfigError, parse_config

    # 6 levels (9**6 lists): past the limit, and what a build without it walks in seconds
    with pytest.raises(CampaignConfigError, match=r"c.yaml: YAML expands to more than"):
        parse_config(_yaml_bomb(levels=6) + "runs: 1\n", tmp_path / "c.yaml")


def test_repeated_names_are_found_in_one_pass():
    from ompl_field.benchmark.campaign.pairs import first_repeat

    class Name(str):
        eq = 0

        def __eq__(self, other):
            Name.eq += 1
            return str.__eq__(self, other)

        __hash__ = str.__hash__

    names = [Name(f"n{i}") for i in range(3000)] + [Name("n17")]
    assert first_repeat(names) == "n17"
    assert Name.eq < 100  # a set: not a comparison of every pair (4.5 million)
    assert first_repeat(["a", "b"]) is None


# ---------------------------------------------------------------- library: tours
def test_tour_target_count_is_refused_before_any_search(monkeypatch):
    import ompl_field.tours as tours

    def no_search(*a, **k):
        raise AssertionError("a leg search ran")

    monkeypatch.setattr(tours, "field_search", no_search)
    field = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
    xy = tuple(float(v) for v in field.cell_to_world(*np.argwhere(field.passable)[0]))
    targets = {f"T{i}": xy for i in range(tours.MAX_TOUR_TARGETS + 1)}
    with pytest.raises(of.TourError, match=r"51 targets would take 51 leg searches over the field and 2550 legs; "
                                           r"a tour takes at most 50 targets"):
        of.plan_tour(field, "medium", targets)
    with pytest.raises(of.TourError, match="at most 50 targets"):
        tours.leg_matrix(field, "medium", targets)


# ---------------------------------------------------------------- library: arrays, numbers, points, CRS
Z = np.array([[100.0, 101.0, 102.0], [100.0, 100.5, 101.0], [99.0, 99.5, 100.0]])
LC = np.array([[1, 2, 2], [1, 2, 2], [1, 1, 3]])


@pytest.mark.parametrize("cs", [np.float32(30.0), np.float64(30.0), np.int64(30), np.uint8(30), 30, 30.0])
def test_any_real_cell_size_type(cs):
    # before: np.float32(30.0) was refused ("got 30.0"), by from_arrays and demo_field
    f = of.FieldModel.from_arrays(Z, LC, cs)
    assert f.cell_size == 30.0 and type(f.cell_size) is float
    assert f.resampled(np.float32(45.0)).cell_size == 45.0
    assert of.datasets.demo_field(type(cs)(90)).cell_size == 90.0


@pytest.mark.parametrize("cs", [True, np.True_, "30"])
def test_bool_and_non_numbers_are_no_cell_size(cs, tif_pair):
    # before: True was 1 m (from_files, demo_field, from_arrays), np.True_ and "30" too (from_files)
    match = rf"cell_size must be a positive (finite )?number of metres, got {re.escape(repr(cs))}"
    with pytest.raises(ValueError, match=match):
        of.FieldModel.from_arrays(Z, LC, cs)
    with pytest.raises(ValueError, match=match):
        of.FieldModel.from_files(*tif_pair, cell_size=cs)
    with pytest.raises(ValueError, match=match):
        of.datasets.demo_field(cs)


@pytest.mark.parametrize("lc, dtype", [(LC.astype(object), "object"), (LC.astype(str), "<U21"),
                                       (LC.astype(bool), "bool"), (LC + 0j, "complex128")])
def test_non_numeric_landcover_is_refused_by_name(lc, dtype):
    with pytest.raises(of.RasterError, match=f"arrays: landcover must be an array of integer class codes, "
                                             f"got dtype {re.escape(dtype)}"):
        of.FieldModel.from_arrays(Z, lc, 30.0, friction={1: 0.1, 2: 0.4, 3: 0.5, 0: 0.5})


def test_non_numeric_elevation_is_refused_by_name():
    with pytest.raises(of.RasterError, match="arrays: elevation must be an array of numbers .metres., got dtype <U"):
        of.FieldModel.from_arrays(Z.astype(str), LC, 30.0)
    with pytest.raises(of.RasterError, match="elevation must be an array of numbers .metres., got dtype object"):
        of.FieldModel.from_arrays(Z.astype(object), LC, 30.0)


@pytest.mark.parametrize("crs, what", [("EPSG:4326", "geographic"), ("EPSG:2277", "US survey foot")])
def test_from_arrays_refuses_a_crs_not_in_metres(crs, what):
    with pytest.raises(of.RasterError, match=f"crs {crs} is {'' if what == 'geographic' else 'in '}{what}"):
        of.FieldModel.from_arrays(Z, LC, 30.0, crs=crs)
    assert of.FieldModel.from_arrays(Z, LC, 30.0, crs="EPSG:32616").crs.to_epsg() == 32616


def test_point_arity():
    field = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
    cells = np.argwhere(field.passable)
    a = tuple(float(v) for v in field.cell_to_world(*cells[0]))
    b = tuple(float(v) for v in field.cell_to_world(*cells[-1]))
    with pytest.raises(of.FieldError, match=r"goal must be map coordinates \(x, y\), got"):
        of.make_setup(field, "medium", a, b + (0.5,))
    setup = of.make_setup(field, "medium", a + (0.5,), b)  # a start may carry its yaw
    assert abs(setup.field_problem.start_yaw - 0.5) < 1e-12
    with pytest.raises(of.FieldError, match=r"start must be map coordinates \(x, y\) or \(x, y, yaw\), got"):
        of.make_setup(field, "medium", a + (0.5, 1.0), b)
    with pytest.raises(of.FieldError, match=r"goal must be map coordinates \(x, y\), got \(True, 1.0\)"):
        of.make_setup(field, "medium", a, (True, 1.0))
    with pytest.raises(of.FieldError, match=r"target B must be map coordinates \(x, y\), got"):
        of.plan_tour(field, "medium", {"A": a, "B": b + (0.0,)})


# ---------------------------------------------------------------- landcover nodata codes
def _lc_files(tmp_path, nodata, cells):
    tf = Affine(10.0, 0, 500000.0, 0, -10.0, 4000200.0)
    z = np.full((20, 20), 100.0, dtype="float32")
    lc = np.full((20, 20), 2, dtype="int16")
    lc[:, :5] = cells
    return (write_tif(tmp_path / "dem.tif", z, transform=tf),
            write_tif(tmp_path / "lc.tif", lc, transform=tf, nodata=nodata))


@pytest.mark.parametrize("nodata", [-32768, None, 255])
def test_a_landcover_code_the_friction_table_names_is_that_class(tmp_path, nodata):
    dem, lc = _lc_files(tmp_path, nodata, -32768)
    f = of.FieldModel.from_files(dem, lc, friction={-32768: 0.3, 2: 0.4})
    assert f.landcover[0, 0] == -32768 and f.friction[0, 0] == 0.3 and f.passable.all()
    assert f.landcover_nodata not in f.friction_table  # cells without landcover have a code of their own
    g = f.resampled(7.0)
    assert g.landcover[0, 0] == -32768 and g.friction[0, 0] == 0.3 and g.passable.all()
    assert g.landcover_nodata not in f.friction_table


def test_nodata_the_table_does_not_name_stays_nodata(tmp_path):
    dem, lc = _lc_files(tmp_path, -32768, -32768)
    f = of.FieldModel.from_files(dem, lc, friction={2: 0.4})
    assert not f.passable[:, :5].any() and f.passable[:, 5:].all()
    g = f.resampled(7.0)
    assert not g.passable[:, :4].any() and g.passable[:, 8:].all()


def test_a_code_equal_to_the_fill_is_not_silently_nodata(tmp_path):
    dem, lc = _lc_files(tmp_path, 255, -32768)  # -32768 is data here, and not in the table
    with pytest.raises(of.FrictionError, match=r"class code\(s\) -32768 missing from the friction table"):
        of.FieldModel.from_files(dem, lc, friction={2: 0.4})


def test_written_landcover_nodata_is_no_class_of_the_table(tmp_path):
    lc = LC.copy()
    lc[0, 0] = -1
    f = of.FieldModel.from_arrays(Z, lc, 30.0, friction={-1: 0.2, 1: 0.1, 2: 0.4, 3: 0.5}, crs="EPSG:32616")
    f.to_geotiffs(tmp_path / "d.tif", tmp_path / "l.tif")
    back = of.FieldModel.from_files(tmp_path / "d.tif", tmp_path / "l.tif", friction=f.friction_table)
    assert back.landcover[0, 0] == -1 and back.friction[0, 0] == 0.2 and back.passable.all()
