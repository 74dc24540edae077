"""Command line: outputs, exit codes, one-line errors without tracebacks."""

import json

import numpy as np
import pytest

import ompl_field as of
from conftest import corner_pair, run_cli


run = run_cli


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    return corner_pair(tmp_path_factory.mktemp("cli"), 30, seed=11, relief_m=80.0)


def test_plan_writes_geojson_csv_png_and_json(pair):
    d, a, b = pair
    out = d / "route.geojson"
    r = run("plan", "--dem", str(d / "dem.tif"), "--landcover", str(d / "lc.tif"), "--start", a, "--goal", b,
            "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["energy_j"] > 0 and summary["passable"]
    gj = json.loads(out.read_text())
    coords = gj["features"][0]["geometry"]["coordinates"]
    lon, lat, z = coords[0]
    from pyproj import Transformer

    x0, y0 = (float(v) for v in a.split(","))
    elon, elat = Transformer.from_crs(32616, 4326, always_xy=True).transform(x0, y0)
    assert (lon, lat) == (pytest.approx(elon, abs=1e-7), pytest.approx(elat, abs=1e-7))  # RFC 7946 lon/lat
    assert z > 0  # elevation as Z
    assert gj["features"][0]["properties"]["energy_j"] == pytest.approx(summary["energy_j"])
    assert (d / "route.csv").read_text().startswith("route,i,x,y,lon,lat,z,landcover")
    assert (d / "route.png").read_bytes()[:4] == b"\x89PNG"


def test_bad_input_exits_2_with_one_line(pair, tmp_path):
    d, a, b = pair
    cases = [
        ("plan", "--dem", str(tmp_path / "missing.tif"), "--landcover", str(d / "lc.tif"), "--start", a, "--goal", b),
        ("plan", "--dem", str(d / "dem.tif"), "--landcover", str(d / "lc.tif"), "--start", "abc", "--goal", b),
        ("plan", "--dem", str(d / "dem.tif"), "--landcover", str(d / "lc.tif"), "--start", "0,0", "--goal", b),
        ("plan", "--dem", str(d / "dem.tif"), "--landcover", str(d / "lc.tif"), "--start", a, "--goal", b,
         "--vehicle", "tank"),
    ]
    for args in cases:
        r = run(*args)
        assert r.returncode == 2, (args, r.stderr)
        lines = [ln for ln in r.stderr.splitlines() if ln.startswith("ompl-field")]
        assert len(lines) == 1 and "Traceback" not in r.stderr


def test_no_route_exits_3(tmp_path):
    z = np.zeros((8, 8))
    lc = np.full((8, 8), 2)
    lc[:, 4] = 6
    f = of.FieldModel.from_arrays(z, lc, 30.0, crs="EPSG:32616")
    f.to_geotiffs(tmp_path / "d.tif", tmp_path / "l.tif")
    a = f.cell_to_world(3, 1)
    b = f.cell_to_world(3, 6)
    r = run("plan", "--dem", str(tmp_path / "d.tif"), "--landcover", str(tmp_path / "l.tif"),
            "--start", f"{a[0]},{a[1]}", "--goal", f"{b[0]},{b[1]}")
    assert r.returncode == 3
    assert "no route for vehicle medium" in r.stderr and "Traceback" not in r.stderr


def test_vehicles_lists_presets():
    r = run("vehicles", "--json")
    assert r.returncode == 0
    data = json.loads(r.stdout)
    assert data["foam-fire-truck"]["inner_ring_m"] == 3.415 and "medium" in data


def test_demo_runs_and_energy_astar_is_cheapest(tmp_path):
    r = run("demo", "--out", str(tmp_path / "demo"), "--cell-size", "300", "--json", "--no-tour")
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    e = {n: v["energy_j"] for n, v in res["routes"].items()}
    assert e["energy-astar+refine"] == min(e.values())  # refined as plan's, never dearer than its lattice optimum
    assert e["energy-astar+refine"] <= res["routes"]["energy-astar+refine"]["lattice_energy_j"]
    # the 6 m window where the turning rule binds: the medium turns 90 degrees, the large never
    tc = res["turning_case"]
    assert tc["medium"]["turn_counts"]["90"] > 0 and tc["large"]["turn_counts"]["90"] == 0
    assert tc["medium"]["turn_violations"] == tc["large"]["turn_violations"] == 0
    assert (tmp_path / "demo" / "route_A_B.png").exists() and (tmp_path / "demo" / "summary.json").exists()
    pts = of.datasets.demo_points(of.datasets.demo_field(300.0))
    assert res["points"]["A"]["x"] == pts["A"][0] and -85 < res["points"]["A"]["lon"] < -84  # the demo lists its points
    assert res["command"] == "demo" and res["field"]["crs"] == "EPSG:32616" and res["vehicle"] == "medium"


def test_demo_point_names_work_with_demo_only(tmp_path):
    p = run("plan", "--demo", "--start", "F", "--goal", "h", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    pts = of.datasets.demo_points(of.datasets.demo_field())
    assert out["start"] == list(pts["F"]) and out["goal"] == list(pts["H"])
    d = tmp_path
    f = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=1)
    f.to_geotiffs(d / "dem.tif", d / "lc.tif")
    p = run("plan", "--dem", str(d / "dem.tif"), "--landcover", str(d / "lc.tif"), "--start", "A", "--goal", "B")
    assert p.returncode == 2 and "--start must be X,Y" in p.stderr and "Traceback" not in p.stderr


def test_out_of_time_is_exit_1_with_one_line():
    p = run("plan", "--demo", "--cell-size", "30", "--start", "A", "--goal", "B", "--time", "0.001")
    assert p.returncode == 1, p.stderr
    err = [ln for ln in p.stderr.splitlines() if ln.startswith("ompl-field:")]
    assert err and "out of time" in err[-1] and "Traceback" not in p.stderr


def test_atomic_write_keeps_the_old_file_on_error(tmp_path):
    from ompl_field.outputs import atomic_write

    dest = tmp_path / "out.json"
    dest.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_write(dest) as tmp:
            tmp.write_text("half")
            raise RuntimeError("boom")
    assert dest.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]
    with atomic_write(dest) as tmp:
        tmp.write_text("new")
    assert dest.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


def test_version_comes_from_the_package_metadata():
    from importlib.metadata import version

    p = run("--version")
    assert p.returncode == 0 and p.stdout.strip() == f"ompl-field {version('ompl-field')}"
    assert of.__version__ == version("ompl-field")


def test_the_console_script_holds_the_collector_only_while_importing():
    # entry() turns the cyclic garbage collector off while the command's modules are
    # imported and freezes what they made; the command itself runs with it on. main(), for
    # in-process callers, leaves the collector alone.
    import gc
    import subprocess
    import sys

    child = (
        "import gc, json\n"
        "import ompl_field.cli as cli, ompl_field.cli.vehicles as v\n"
        "def run(args):\n"
        "    print(json.dumps([gc.isenabled(), gc.get_freeze_count()]), flush=True)\n"
        "    return 0\n"
        "v.run = run\n"
        "cli.entry(['vehicles'])\n")
    p = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    enabled, frozen = json.loads(p.stdout)
    assert enabled and frozen > 1000
    from ompl_field.cli import main

    before = gc.get_freeze_count()
    assert main(["vehicles", "--json"]) == 0
    assert gc.isenabled() and gc.get_freeze_count() == before


def test_plan_names_the_vehicle_and_writes_gpx_and_profile_labelled_with_the_demo_points(tmp_path):
    import xml.etree.ElementTree as ET

    out = tmp_path / "r.geojson"
    r = run("plan", "--demo", "--cell-size", "300", "--start", "A", "--goal", "B", "--vehicle", "large",
            "--out", out)
    assert r.returncode == 0, r.stderr
    assert "A -> B, vehicle large (EnergyAStar)" in r.stdout
    for name in ("r.geojson", "r.csv", "r.gpx", "r.png", "r.profile.png"):
        assert f"wrote {tmp_path / name}" in r.stdout
    assert (tmp_path / "r.profile.png").read_bytes()[:4] == b"\x89PNG"
    ns = "{http://www.topografix.com/GPX/1/1}"
    root = ET.parse(tmp_path / "r.gpx").getroot()
    assert [w.findtext(f"{ns}name") for w in root.findall(f"{ns}wpt")] == ["A", "B"]
    assert [t.findtext(f"{ns}name") for t in root.findall(f"{ns}trk")] == ["energy-astar+refine"]


def test_out_in_a_missing_folder_is_refused_and_the_folder_not_made(tmp_path):
    for cmd in (["plan", "--demo", "--start", "A", "--goal", "B"], ["tour", "--demo", "--targets", "A,C"]):
        out = tmp_path / "no-such-folder" / "r.geojson"
        r = run(*cmd, "--out", out)
        assert r.returncode == 2 and r.stdout == "", r.stderr
        assert r.stderr == (f"ompl-field: error: --out {out}: the folder {out.parent} does not exist\n")
        assert not out.parent.exists()
