"""The QGIS Processing provider (ompl_field/qgis/ompl_field_processing) run for real:
headless through ``qgis_process run`` and through ``processing.run`` in QGIS's Python,
on the demo rasters written as GeoTIFFs and on a lon/lat DEM. Its outputs must equal the
command line's (``ompl-field plan`` / ``tour`` run by the same installation: the same
energy at 1e-9, the same vertices), a cancel must stop a run, and a bad layer or point
must be one line in the log, never a traceback.

QGIS's side is Debian's QGIS and ``.venv-qgis`` (``bash .ci/qgis-env`` makes it: a venv of
QGIS's own Python holding this work tree; ``OMPL_FIELD_QGIS_VENV`` names another). Without
them these tests are skipped; ``.ci/run`` installs both, so CI runs them.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import run_cli

ROOT = Path(__file__).resolve().parents[1]
QGIS_VENV = Path(os.environ.get("OMPL_FIELD_QGIS_VENV", ROOT / ".venv-qgis"))
QGIS_PYTHON = QGIS_VENV / "bin" / "python"
# Debian's qgis_process wrapper passes /etc/default/qgis's --noversioncheck, which
# qgis_process 3.22 refuses ("Command --noversioncheck not known!"): the binary itself
QGIS_PROCESS = shutil.which("qgis_process.bin") or shutil.which("qgis_process")
needs_qgis = pytest.mark.skipif(
    QGIS_PROCESS is None or not QGIS_PYTHON.exists(),
    reason="QGIS (Debian's qgis, python3-qgis) or its environment .venv-qgis is missing: bash .ci/qgis-env")
#: refinement budget on both sides: the demo's refinement converges well within it, so the
#: routes do not depend on the machine's speed
REFINE_S = "30"


def site_packages(venv: Path) -> Path:
    return next((venv / "lib").glob("python3*/site-packages"))


@pytest.fixture(scope="module")
def qgis(tmp_path_factory):
    """The environment of QGIS's side: a profile of its own (HOME), the plugin enabled from
    the folder ``ompl-field qgis-plugin-path`` prints, ``.venv-qgis`` on PYTHONPATH and a
    numba cache of its own (its numpy is Debian's, not the project venv's)."""
    home = tmp_path_factory.mktemp("qgis-home")
    (home / "run").mkdir(mode=0o700)
    plugin = Path(run_cli("qgis-plugin-path").stdout.strip())
    env = {k: v for k, v in os.environ.items() if not k.startswith(("VIRTUAL_ENV", "PYTHON"))}
    env.update(HOME=str(home), XDG_RUNTIME_DIR=str(home / "run"), QT_QPA_PLATFORM="offscreen",
               QGIS_PLUGINPATH=str(plugin.parent), PYTHONPATH=str(site_packages(QGIS_VENV)),
               NUMBA_CACHE_DIR=str(QGIS_VENV / "numba-cache"))
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if not p.startswith(str(ROOT / ".venv")))
    done = subprocess.run([QGIS_PROCESS, "plugins", "enable", plugin.name], env=env, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return {"env": env, "plugin": plugin}


def qgis_process(qgis, algorithm, params, env=None):
    args = [QGIS_PROCESS, "--json", "run", f"omplfield:{algorithm}", "--",
            *[f"{k}={v}" for k, v in params.items()]]
    return subprocess.run(args, env=env or qgis["env"], capture_output=True, text=True, timeout=900)


def cli(qgis, *args):
    """``ompl-field ARGS --json`` run by the QGIS side's installation (the same numpy, GDAL
    and PROJ as the provider: a reprojected DEM is then the same grid)."""
    done = subprocess.run([str(QGIS_PYTHON), "-m", "ompl_field.cli", *map(str, args), "--json"], env=qgis["env"],
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def csv_vertices(path, name=None):
    """[(x, y)] of the command line's CSV (working CRS, mm), optionally of one leg."""
    import csv

    with open(path, newline="") as fh:
        return [(float(r["x"]), float(r["y"])) for r in csv.DictReader(fh) if name is None or r["route"] == name]


def features(path):
    return json.loads(Path(path).read_text())["features"]


def same_vertices(coords, cli_xy):
    """The same vertices: as many, each equal to the CLI's millimetre-rounded ones."""
    assert len(coords) == len(cli_xy)
    np.testing.assert_allclose(np.asarray(coords, float)[:, :2], np.asarray(cli_xy), rtol=0, atol=5.01e-4)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """The demo terrain at 300 m as GeoTIFFs (UTM 16N), the same grids as a lon/lat DEM,
    and the demo points A..D (working CRS and lon/lat) as a GeoJSON targets file."""
    import rasterio
    from rasterio.transform import from_origin

    import ompl_field as of
    from ompl_field.crs import from_working

    d = tmp_path_factory.mktemp("qgis-data")
    field = of.datasets.demo_field(300.0)
    field.to_geotiffs(d / "dem.tif", d / "lc.tif")
    pts = of.datasets.demo_points(field)
    lonlat = {n: from_working(field, pts[n], "EPSG:4326") for n in "ABCD"}
    (d / "targets.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": n}, "geometry": {"type": "Point", "coordinates": list(lonlat[n])}}
        for n in "ABCD"]}))
    # a barrier line across the way from A to B (through its middle, square to it, 0.3 of
    # its length either side) in lon/lat, and the same places as points (not a barrier)
    (ax, ay), (bx, by) = pts["A"], pts["B"]
    mx, my, dx, dy = (ax + bx) / 2, (ay + by) / 2, 0.3 * (by - ay), -0.3 * (bx - ax)
    ends = [from_working(field, (mx - dx, my - dy), "EPSG:4326"), from_working(field, (mx + dx, my + dy), "EPSG:4326")]
    (d / "barrier.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "LineString", "coordinates": [list(e) for e in ends]}}]}))
    (d / "barrier-points.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Point", "coordinates": list(e)}} for e in ends]}))
    # the same arrays on a geographic grid: 0.003 deg cells at 33 N (about 280 x 330 m)
    rows, cols = field.shape
    left, top, step = -98.5, 33.4, 0.003
    for name in ("dem", "lc"):
        with rasterio.open(d / f"{name}.tif") as src:
            arr, profile = src.read(1), src.profile
        profile.update(crs="EPSG:4326", transform=from_origin(left, top, step, step))
        with rasterio.open(d / f"{name}-lonlat.tif", "w", **profile) as dst:
            dst.write(arr, 1)

    def at(n):  # demo point n at the same place in the geographic grid (fractions of the extent)
        x0, y0, x1, y1 = field.bounds
        fx, fy = (pts[n][0] - x0) / (x1 - x0), (pts[n][1] - y0) / (y1 - y0)
        return (left + fx * cols * step, top - (1 - fy) * rows * step)

    return {"dir": d, "utm": pts, "lonlat_dem": {n: at(n) for n in "AB"}}


def route_cases(data):
    """(name, DEM, landcover, start, goal, CRS of the points) of the equality tests."""
    d = data["dir"]
    return {"utm": (d / "dem.tif", d / "lc.tif", data["utm"]["A"], data["utm"]["B"], "EPSG:32616"),
            "lonlat": (d / "dem-lonlat.tif", d / "lc-lonlat.tif", data["lonlat_dem"]["A"], data["lonlat_dem"]["B"],
                       "EPSG:4326")}


def check_route_equals_cli(qgis, case, out_geojson, *cli_args):
    dem, lc, a, b, crs = case
    cli_dir = out_geojson.parent / f"cli-{out_geojson.stem}"
    cli_dir.mkdir()
    ref = cli(qgis, "plan", "--dem", dem, "--landcover", lc, "--start", f"{a[0]!r},{a[1]!r}", "--goal",
              f"{b[0]!r},{b[1]!r}", "--crs", crs, "--refine-time", REFINE_S, "--out", cli_dir / "route.geojson",
              *cli_args)
    (feat,) = features(out_geojson)
    props = feat["properties"]
    assert props["energy_j"] == pytest.approx(ref["energy_j"], rel=1e-9, abs=0)
    assert props["lattice_energy_j"] == pytest.approx(ref["lattice_energy_j"], rel=1e-9, abs=0)
    for key in ("length_m", "surface_length_m", "elevation_gain_m", "elevation_loss_m", "uphill_distance_m"):
        assert props[key] == pytest.approx(ref[key], rel=1e-9, abs=1e-9), key
    assert (props["slope_violations"], props["turn_violations"], props["n_vertices"]) == (
        ref["slope_violations"], ref["turn_violations"], ref["n_vertices"])
    same_vertices(feat["geometry"]["coordinates"], csv_vertices(cli_dir / "route.csv"))
    return ref


def test_plugin_path_names_the_plugin_folder():
    done = run_cli("qgis-plugin-path")
    assert done.returncode == 0, done.stderr
    folder = Path(done.stdout.strip())
    meta = (folder / "metadata.txt").read_text()
    assert folder.name == "ompl_field_processing" and "hasProcessingProvider=yes" in meta
    assert "def classFactory" in (folder / "__init__.py").read_text()
    site = Path(run_cli("qgis-plugin-path", "--pythonpath").stdout.strip())
    assert any(site.glob("*ompl_field*")), site  # this installation's site-packages


@needs_qgis
@pytest.mark.slow
@pytest.mark.parametrize("case", ["utm", "lonlat"])
def test_route_through_qgis_process_equals_the_cli(qgis, data, case, tmp_path):
    dem, lc, a, b, crs = route_cases(data)[case]
    out = tmp_path / "route.geojson"
    done = qgis_process(qgis, "energyroute", {"DEM": dem, "LANDCOVER": lc, "START": f"{a[0]!r},{a[1]!r} [{crs}]",
                                              "GOAL": f"{b[0]!r},{b[1]!r} [{crs}]", "REFINE_TIME": REFINE_S,
                                              "OUTPUT": out})
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)["results"]
    ref = check_route_equals_cli(qgis, route_cases(data)[case], out)
    assert result["ENERGY_J"] == pytest.approx(ref["energy_j"], rel=1e-9, abs=0)


@needs_qgis
@pytest.mark.slow
def test_route_with_a_barriers_layer_equals_the_cli_with_barriers(qgis, data, processing_records, tmp_path):
    """A line across the way from A to B as the barriers layer: the route of ``plan
    --barriers`` on the same GeoJSON file, and not the route without it."""
    records, tmp = processing_records
    dem, lc, a, b, crs = route_cases(data)["utm"]
    out = tmp_path / "route.geojson"
    barrier = data["dir"] / "barrier.geojson"
    done = qgis_process(qgis, "energyroute", {"DEM": dem, "LANDCOVER": lc, "START": f"{a[0]!r},{a[1]!r} [{crs}]",
                                              "GOAL": f"{b[0]!r},{b[1]!r} [{crs}]", "REFINE_TIME": REFINE_S,
                                              "BARRIERS": barrier, "OUTPUT": out})
    assert done.returncode == 0, done.stderr
    ref = check_route_equals_cli(qgis, route_cases(data)["utm"], out, "--barriers", barrier)
    free = records["route-utm"]["result"]["ENERGY_J"]
    assert json.loads(done.stdout)["results"]["ENERGY_J"] == pytest.approx(ref["energy_j"], rel=1e-9, abs=0)
    # the barrier only takes ways away: the lattice optimum is dearer than the free route's
    free_props = features(tmp / "route-utm.geojson")[0]["properties"]
    assert ref["lattice_energy_j"] > free_props["lattice_energy_j"] * (1 + 1e-6)
    assert ref["energy_j"] != pytest.approx(free, rel=1e-6)


@needs_qgis
@pytest.mark.slow
def test_cost_surface_with_a_barriers_layer_equals_the_cli(qgis, data, processing_records, tmp_path):
    """The barrier line through processing.run's Cost surface: the cost raster of ``reach
    --barriers``, unreachable (nodata) on every cell the line touches."""
    import rasterio

    import ompl_field as of
    from ompl_field.barriers import barrier_mask, read_barriers

    records, tmp = processing_records
    assert "result" in records["surface-barriers"], records["surface-barriers"]
    d = data["dir"]
    a = data["utm"]["A"]
    ref = cli(qgis, "reach", "--dem", d / "dem.tif", "--landcover", d / "lc.tif", "--source", f"{a[0]!r},{a[1]!r}",
              "--crs", "EPSG:32616", "--barriers", d / "barrier.geojson", "--out", tmp_path / "s.tif")
    assert records["surface-barriers"]["result"]["REACHED_CELLS"] == ref["cells_reached"] > 1
    with rasterio.open(tmp / "surface-barriers.tif") as x, rasterio.open(tmp_path / "s.tif") as y:
        ours = x.read(1)
        assert x.crs == y.crs and x.transform == y.transform
        np.testing.assert_array_equal(ours, y.read(1))
    field = of.FieldModel.from_files(d / "dem.tif", d / "lc.tif")
    touched = barrier_mask(field, read_barriers(d / "barrier.geojson"))
    assert touched.sum() >= 3 and (ours[touched] == -1).all()
    assert (ours[~touched & field.passable] >= 0).mean() > 0.5


@needs_qgis
@pytest.mark.slow
def test_route_from_a_points_layer_equals_the_clicked_points(qgis, data, tmp_path):
    # the start and goal as a lon/lat layer of two points (the DEM is UTM)
    from ompl_field.crs import from_working

    import ompl_field as of

    field = of.datasets.demo_field(300.0)
    ends = tmp_path / "ends.geojson"
    ends.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {
            "type": "Point", "coordinates": list(from_working(field, data["utm"][n], "EPSG:4326"))}}
        for n in "AB"]}))
    out = tmp_path / "route.geojson"
    d = data["dir"]
    done = qgis_process(qgis, "energyroute", {"DEM": d / "dem.tif", "LANDCOVER": d / "lc.tif", "ENDS": ends,
                                              "REFINE_TIME": REFINE_S, "OUTPUT": out})
    assert done.returncode == 0, done.stderr
    check_route_equals_cli(qgis, route_cases(data)["utm"], out)


def check_tour_equals_cli(qgis, data, legs_path, stops_path, tmp_path):
    d = data["dir"]
    ref = cli(qgis, "tour", "--dem", d / "dem.tif", "--landcover", d / "lc.tif", "--targets", d / "targets.geojson",
              "--start", "A", "--refine-time", REFINE_S, "--out", tmp_path / "cli-tour.geojson")
    legs = features(legs_path)
    assert [(f["properties"]["leg"], f["properties"]["from"], f["properties"]["to"]) for f in legs] == [
        (i, leg["from"], leg["to"]) for i, leg in enumerate(ref["legs"], 1)]
    assert sum(f["properties"]["energy_j"] for f in legs) == pytest.approx(ref["energy_j"], rel=1e-9, abs=0)
    for f, leg in zip(legs, ref["legs"]):
        assert f["properties"]["energy_j"] == pytest.approx(leg["energy_j"], rel=1e-9, abs=0)
        same_vertices(f["geometry"]["coordinates"], csv_vertices(tmp_path / "cli-tour.csv",
                                                                 f"{leg['from']}->{leg['to']}"))
    stops = {f["properties"]["name"]: f["properties"]["visit"] for f in features(stops_path)}
    assert stops == {n: i for i, n in enumerate(ref["order"], 1)}
    return ref


@needs_qgis
@pytest.mark.slow
def test_tour_through_qgis_process_equals_the_cli(qgis, data, tmp_path):
    d = data["dir"]
    legs, stops = tmp_path / "legs.geojson", tmp_path / "stops.geojson"
    done = qgis_process(qgis, "tour", {"DEM": d / "dem.tif", "LANDCOVER": d / "lc.tif",
                                       "TARGETS": d / "targets.geojson", "START": "A", "REFINE_TIME": REFINE_S,
                                       "LEGS": legs, "STOPS": stops})
    assert done.returncode == 0, done.stderr
    ref = check_tour_equals_cli(qgis, data, legs, stops, tmp_path)
    assert json.loads(done.stdout)["results"]["ORDER"] == ",".join(ref["order"])


@needs_qgis
@pytest.mark.slow
@pytest.mark.parametrize("to", [False, True])
def test_cost_surface_through_qgis_process_equals_the_cli(qgis, data, tmp_path, to):
    """Cost surface from demo point A (UTM DEM) with a budget: the same cost and direction
    rasters (every cell, float32) and the same isochrones as ``ompl-field reach``."""
    import rasterio

    d = data["dir"]
    a = data["utm"]["A"]
    out, direction, iso = tmp_path / "s.tif", tmp_path / "s_dir.tif", tmp_path / "s.geojson"
    done = qgis_process(qgis, "costsurface", {"DEM": d / "dem.tif", "LANDCOVER": d / "lc.tif",
                                              "SOURCE": f"{a[0]!r},{a[1]!r} [EPSG:32616]", "TO": str(to).lower(),
                                              "BUDGET": "2e8", "OUTPUT": out, "DIRECTION": direction,
                                              "ISOCHRONES": iso})
    assert done.returncode == 0, done.stderr
    cli_dir = tmp_path / "cli"
    cli_dir.mkdir()
    ref = cli(qgis, "reach", "--dem", d / "dem.tif", "--landcover", d / "lc.tif", "--source", f"{a[0]!r},{a[1]!r}",
              "--crs", "EPSG:32616", "--budget", "2e8", "--out", cli_dir / "s.tif", *(["--to"] if to else []))
    assert json.loads(done.stdout)["results"]["REACHED_CELLS"] == ref["cells_reached"] > 1
    for ours, theirs in ((out, cli_dir / "s.tif"), (direction, cli_dir / "s_direction.tif")):
        with rasterio.open(ours) as x, rasterio.open(theirs) as y:
            assert x.crs == y.crs and x.transform == y.transform and x.nodata == y.nodata
            np.testing.assert_array_equal(x.read(1), y.read(1))
    assert ([f["properties"] for f in features(iso)]
            == [f["properties"] for f in features(cli_dir / "s_isochrones.geojson")])


#: Runs jobs through processing.run (or runAndLoadResults) in QGIS's Python: argv[1] the
#: folder holding the plugin, argv[2] the jobs (JSON), argv[3] where the records go.
PROCESSING_SCRIPT = r"""
import json, os, sys
from qgis.core import QgsApplication, QgsProcessingFeedback, QgsProject
app = QgsApplication([], False)
app.initQgis()
sys.path.append("/usr/share/qgis/python/plugins")
import processing
from processing.core.Processing import Processing
Processing.initialize()
sys.path.insert(0, sys.argv[1])
import ompl_field_processing
plugin = ompl_field_processing.classFactory(None)
plugin.initProcessing()


class Feedback(QgsProcessingFeedback):
    # cancel: at the library's first progress report
    def __init__(self, cancel):
        super().__init__()
        self.cancel_at_first, self.calls, self.after_cancel, self.errors = cancel, 0, 0, []

    def setProgress(self, p):
        self.calls += 1
        if self.isCanceled():
            self.after_cancel += 1
        if self.cancel_at_first and self.calls == 1:
            self.cancel()
        super().setProgress(p)

    def reportError(self, error, fatalError=False):
        self.errors.append(error)


records = [{"id": "help", "missing": [
    f"{alg_id}:{p.name()}" for alg_id in ("omplfield:energyroute", "omplfield:tour", "omplfield:costsurface")
    for p in QgsApplication.processingRegistry().algorithmById(alg_id).parameterDefinitions() if not p.help()]}]
for job in json.load(open(sys.argv[2])):
    fb = Feedback(job.get("cancel", False))
    rec = {"id": job["id"]}
    try:
        run = processing.runAndLoadResults if job.get("load") else processing.run
        res = run(job["alg"], job["params"], feedback=fb)
        rec["result"] = {k: v for k, v in res.items() if isinstance(v, (str, int, float))}
    except Exception as exc:
        rec["exception"] = str(exc)
    if job.get("load"):
        rec["layers"] = {}
        for layer in QgsProject.instance().mapLayers().values():
            r = layer.renderer()
            rec["layers"][layer.name()] = {
                "renderer": r.type(), "categories": len(r.categories()) if r.type() == "categorizedSymbol" else 0,
                "colours": sorted({c.symbol().color().name() for c in r.categories()}) if r.type() ==
                "categorizedSymbol" else [], "labels": layer.labelsEnabled(),
                "label": layer.labeling().settings().fieldName if layer.labeling() else ""}
        QgsProject.instance().removeAllMapLayers()
    rec.update(calls=fb.calls, after_cancel=fb.after_cancel, errors=fb.errors)
    records.append(rec)
json.dump(records, open(sys.argv[3], "w"))
sys.stdout.flush()
os._exit(0)  # QGIS's exit after a Python session can crash on some builds: nothing is left to do
"""


def processing_run(qgis, jobs, tmp_path):
    """The records of ``jobs`` run through ``processing.run`` in one QGIS Python process."""
    script, jobs_path, out = tmp_path / "run.py", tmp_path / "jobs.json", tmp_path / "records.json"
    script.write_text(PROCESSING_SCRIPT)
    jobs_path.write_text(json.dumps(jobs, default=str))
    done = subprocess.run([str(QGIS_PYTHON), str(script), str(qgis["plugin"].parent), str(jobs_path), str(out)],
                          env=qgis["env"], capture_output=True, text=True, timeout=1800)
    assert done.returncode == 0 and out.exists(), done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    return {r["id"]: r for r in json.loads(out.read_text())}


@pytest.fixture(scope="module")
def processing_records(qgis, data, tmp_path_factory):
    """One QGIS Python process running every processing.run case of this module."""
    tmp = tmp_path_factory.mktemp("processing")
    d = data["dir"]
    jobs = []
    for case, (dem, lc, a, b, crs) in route_cases(data).items():
        jobs.append({"id": f"route-{case}", "alg": "omplfield:energyroute",
                     "params": {"DEM": dem, "LANDCOVER": lc, "START": f"{a[0]!r},{a[1]!r} [{crs}]",
                                "GOAL": f"{b[0]!r},{b[1]!r} [{crs}]", "REFINE_TIME": float(REFINE_S),
                                "OUTPUT": tmp / f"route-{case}.geojson"}})
    # the enums by their index, as qgis_process takes them: the large vehicle, 16 moves, surface distance
    import ompl_field as of

    options = {"VEHICLE": list(of.VEHICLES).index("large"), "MOVES": 1,
               "OBJECTIVE": list(of.OBJECTIVES).index("surface")}
    jobs.append({"id": "route-options", "alg": "omplfield:energyroute",
                 "params": dict(jobs[0]["params"], **options, OUTPUT=tmp / "route-options.geojson")})
    tour = {"DEM": d / "dem.tif", "LANDCOVER": d / "lc.tif", "TARGETS": d / "targets.geojson", "START": "A",
            "REFINE_TIME": float(REFINE_S)}
    jobs.append({"id": "tour", "alg": "omplfield:tour",
                 "params": dict(tour, LEGS=tmp / "legs.geojson", STOPS=tmp / "stops.geojson")})
    # cancelled at the first progress report; the same runs uncancelled counted their reports
    big = tmp / "dem90.tif", tmp / "lc90.tif"
    field90 = of.datasets.demo_field(90.0)
    field90.to_geotiffs(*big)
    p90 = of.datasets.demo_points(field90)
    route90 = {"DEM": big[0], "LANDCOVER": big[1], "START": f"{p90['A'][0]!r},{p90['A'][1]!r} [EPSG:32616]",
               "GOAL": f"{p90['B'][0]!r},{p90['B'][1]!r} [EPSG:32616]", "REFINE": False}
    for cancel in (False, True):
        jobs.append({"id": f"route90-{cancel}", "alg": "omplfield:energyroute", "cancel": cancel,
                     "params": dict(route90, OUTPUT=tmp / f"route90-{cancel}.geojson")})
        jobs.append({"id": f"tour-{cancel}", "alg": "omplfield:tour", "cancel": cancel,
                     "params": dict(tour, REFINE=False, LEGS=tmp / f"legs-{cancel}.geojson",
                                    STOPS=tmp / f"stops-{cancel}.geojson")})
    jobs.append({"id": "styled", "alg": "omplfield:tour", "load": True,
                 "params": dict(tour, LEGS="TEMPORARY_OUTPUT", STOPS="TEMPORARY_OUTPUT")})
    jobs.append({"id": "styled-route", "alg": "omplfield:energyroute", "load": True,
                 "params": dict(jobs[0]["params"], OUTPUT="TEMPORARY_OUTPUT")})
    a = data["utm"]["A"]
    jobs.append({"id": "surface-barriers", "alg": "omplfield:costsurface",
                 "params": {"DEM": d / "dem.tif", "LANDCOVER": d / "lc.tif", "SOURCE": f"{a[0]!r},{a[1]!r} [EPSG:32616]",
                            "BARRIERS": d / "barrier.geojson", "OUTPUT": tmp / "surface-barriers.tif"}})
    bad = bad_input_jobs(data, tmp)
    jobs += [dict(job, id=key) for key, (job, _) in bad.items()]
    records = processing_run(qgis, jobs, tmp)
    records["expected"] = {key: line for key, (_, line) in bad.items()}
    return records, tmp


@needs_qgis
@pytest.mark.slow
@pytest.mark.parametrize("case", ["utm", "lonlat"])
def test_route_through_processing_run_equals_the_cli(qgis, data, processing_records, case):
    records, tmp = processing_records
    rec = records[f"route-{case}"]
    assert "result" in rec, rec
    ref = check_route_equals_cli(qgis, route_cases(data)[case], tmp / f"route-{case}.geojson")
    assert rec["result"]["ENERGY_J"] == pytest.approx(ref["energy_j"], rel=1e-9, abs=0)


@needs_qgis
@pytest.mark.slow
def test_route_options_map_to_the_cli_flags(qgis, data, processing_records):
    records, tmp = processing_records
    assert "result" in records["route-options"], records["route-options"]
    props = features(tmp / "route-options.geojson")[0]["properties"]
    assert (props["vehicle"], props["objective"]) == ("large", "surface")
    check_route_equals_cli(qgis, route_cases(data)["utm"], tmp / "route-options.geojson", "--vehicle", "large",
                           "--moves", "16", "--objective", "surface")


@needs_qgis
@pytest.mark.slow
def test_tour_through_processing_run_equals_the_cli(qgis, data, processing_records, tmp_path):
    records, tmp = processing_records
    assert "result" in records["tour"], records["tour"]
    check_tour_equals_cli(qgis, data, tmp / "legs.geojson", tmp / "stops.geojson", tmp_path)


@needs_qgis
@pytest.mark.slow
@pytest.mark.parametrize("alg", ["route90", "tour"])
def test_cancel_stops_the_run(processing_records, alg):
    records, tmp = processing_records
    ran, cancelled = records[f"{alg}-False"], records[f"{alg}-True"]
    assert "result" in ran, ran
    assert "result" not in cancelled and cancelled["exception"] == "cancelled", cancelled
    # the search stopped at its next check: not the reports of a whole run (which has several)
    assert ran["calls"] >= 3 and cancelled["calls"] < ran["calls"], (ran, cancelled)
    assert cancelled["after_cancel"] <= 2, cancelled
    out = tmp / ("route90-True.geojson" if alg == "route90" else "legs-True.geojson")
    assert not out.exists() or not features(out)


@needs_qgis
@pytest.mark.slow
def test_every_parameter_has_a_help_text(processing_records):
    assert processing_records[0]["help"]["missing"] == []


@needs_qgis
@pytest.mark.slow
def test_outputs_load_styled(processing_records):
    records, _ = processing_records
    tour_layers, route_layers = records["styled"]["layers"], records["styled-route"]["layers"]
    legs = tour_layers["Tour legs"]
    assert legs["renderer"] == "categorizedSymbol" and legs["categories"] == 3 and len(legs["colours"]) == 3
    assert legs["labels"] and "energy_mj" in legs["label"]
    assert tour_layers["Tour targets"]["labels"] and "visit" in tour_layers["Tour targets"]["label"]
    route = route_layers["Route"]
    assert route["labels"] and "energy_mj" in route["label"]


#: stderr lines of qgis_process that are not the algorithm's: Qt's and PyQt's notices,
#: nanobind's report of OMPL's objects at interpreter exit
NOISE = ("QStandardPaths:", "<string>:1: DeprecationWarning: setapi()", "nanobind:", " - ")


def one_error_line(done):
    """The algorithm's error as qgis_process reports it: exit 1, one distinct line on
    stderr (QGIS repeats it: its log and the run's result), no traceback anywhere."""
    assert done.returncode == 1, (done.stdout, done.stderr)
    assert "Traceback" not in done.stdout + done.stderr, done.stderr
    lines = {ln.removeprefix("ERROR:").strip() for ln in done.stderr.splitlines()
             if ln.strip() and not ln.startswith(NOISE)}
    assert len(lines) == 1, done.stderr
    return lines.pop()


@needs_qgis
@pytest.mark.slow
def test_bad_inputs_are_one_line(qgis, data, tmp_path):
    d = data["dir"]
    a, b = data["utm"]["A"], data["utm"]["B"]
    base = {"DEM": d / "dem.tif", "LANDCOVER": d / "lc.tif", "START": f"{a[0]},{a[1]} [EPSG:32616]",
            "GOAL": f"{b[0]},{b[1]} [EPSG:32616]", "OUTPUT": tmp_path / "r.geojson"}
    # a start outside the raster: the library's message, with the bounds in the point's CRS
    line = one_error_line(qgis_process(qgis, "energyroute", dict(base, START="-98.0,20.0 [EPSG:4326]")))
    assert line.startswith("start (-98.000000, 20.000000) in EPSG:4326 is outside the raster bounds lon ["), line
    # a landcover raster that does not overlap the DEM (the lon/lat one lies elsewhere)
    line = one_error_line(qgis_process(qgis, "energyroute", dict(base, LANDCOVER=d / "lc-lonlat.tif")))
    assert "lc-lonlat.tif" in line, line
    # a points layer as barriers
    line = one_error_line(qgis_process(qgis, "energyroute", dict(base, BARRIERS=d / "barrier-points.geojson")))
    assert line == "barriers layer 'barrier-points': feature 0 is a Point; a barrier must be a line or a polygon", line
    assert not (tmp_path / "r.geojson").exists()


def bad_input_jobs(data, tmp):
    """(job, the one line expected) of bad layers and names, for processing.run."""
    d = data["dir"]
    three, twice = tmp / "three.geojson", tmp / "twice.geojson"
    three.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Point", "coordinates": [-98.3, 33.2 + i / 100]}}
        for i in range(3)]}))
    twice.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "X"}, "geometry": {"type": "Point", "coordinates": [-98.3, y]}}
        for y in (33.2, 33.3)]}))
    import ompl_field as of

    bounds = ", ".join(f"{v:.1f}" for v in of.FieldModel.from_files(d / "dem.tif", d / "lc.tif").bounds)
    twice_line = tmp / "twice-line.geojson"  # a line far from the raster (near the equator)
    twice_line.write_text(json.dumps({"type": "Feature", "properties": {}, "geometry": {
        "type": "LineString", "coordinates": [[-98.3, 1.0], [-98.2, 1.1]]}}))
    route = {"DEM": d / "dem.tif", "LANDCOVER": d / "lc.tif", "OUTPUT": tmp / "bad-route.geojson"}
    tour = {"DEM": d / "dem.tif", "LANDCOVER": d / "lc.tif", "LEGS": tmp / "bad-legs.geojson",
            "STOPS": tmp / "bad-stops.geojson"}
    return {
        "bad-three": ({"alg": "omplfield:energyroute", "params": dict(route, ENDS=three)},
                      "points layer: a route needs exactly two points (start, goal), the layer has 3"),
        "bad-no-points": ({"alg": "omplfield:energyroute", "params": route},
                          "give the Start and the Goal points, or a points layer of the two"),
        "bad-names": ({"alg": "omplfield:tour", "params": dict(tour, TARGETS=twice)},
                      "targets layer: two targets are named 'X' (name)"),
        "bad-start": ({"alg": "omplfield:tour", "params": dict(tour, TARGETS=d / "targets.geojson", START="Z")},
                      "start 'Z' is not a target (targets: A, B, C, D)"),
        "bad-barriers-points": ({"alg": "omplfield:energyroute",
                                 "params": dict(route, ENDS=three, BARRIERS=d / "barrier-points.geojson")},
                                "barriers layer 'barrier-points': feature 0 is a Point; a barrier must be a line or "
                                "a polygon"),
        "bad-barriers-outside": ({"alg": "omplfield:tour",
                                  "params": dict(tour, TARGETS=d / "targets.geojson", BARRIERS=twice_line)},
                                 f"barriers layer 'twice-line': feature 0 (LineString) lies outside the raster "
                                 f"(bounds {bounds} in the working CRS)"),
    }


@needs_qgis
@pytest.mark.slow
def test_bad_layers_through_processing_run_are_one_line(processing_records):
    records, tmp = processing_records
    for key, expected in records["expected"].items():
        assert records[key].get("exception") == expected, records[key]
    assert not list(tmp.glob("bad-*.geojson"))


@needs_qgis
def test_without_the_library_the_run_says_how_to_install_it(qgis, data, tmp_path):
    env = dict(qgis["env"])
    del env["PYTHONPATH"]  # QGIS's Python alone: Debian's site-packages, no ompl-field
    d = data["dir"]
    a, b = data["utm"]["A"], data["utm"]["B"]
    line = one_error_line(qgis_process(qgis, "energyroute", {
        "DEM": d / "dem.tif", "LANDCOVER": d / "lc.tif", "START": f"{a[0]},{a[1]} [EPSG:32616]",
        "GOAL": f"{b[0]},{b[1]} [EPSG:32616]", "OUTPUT": tmp_path / "r.geojson"}, env=env))
    assert line.startswith("ompl-field is not importable from QGIS's Python") and "PYTHONPATH" in line, line
