"""Points in the user's CRS (issue 14): a lon/lat DEM is planned on in its UTM zone, points
are read in the DEM's own CRS or ``--crs``, GeoJSON targets are RFC 7946 lon/lat; pyproj
is the oracle for every coordinate."""

import json
import subprocess
import sys

import numpy as np
import pytest
from affine import Affine
from pyproj import Transformer

import ompl_field as of
from ompl_field.crs import utm_crs_for

from conftest import run_cli, write_tif

#: 40x40 cells of 0.0005 degrees (about 45 x 55 m) near Jacksboro, Tennessee (UTM 16N)
LON0, LAT0, STEP, N = -84.30, 36.52, 0.0005, 40


run = run_cli


@pytest.fixture(scope="module")
def lonlat(tmp_path_factory):
    """A lon/lat DEM (a gentle ramp) and all-soil landcover, and two points in lon/lat."""
    d = tmp_path_factory.mktemp("lonlat")
    r, c = np.mgrid[0:N, 0:N]
    z = (300.0 + 2.0 * c + 0.5 * r).astype("float32")
    tf = Affine(STEP, 0, LON0, 0, -STEP, LAT0)
    write_tif(d / "dem.tif", z, crs="EPSG:4326", transform=tf)
    write_tif(d / "lc.tif", np.full((N, N), 2, dtype="int16"), crs="EPSG:4326", transform=tf)
    a = (LON0 + 5.5 * STEP, LAT0 - 5.5 * STEP)
    b = (LON0 + 33.5 * STEP, LAT0 - 30.5 * STEP)
    return d, a, b


def to_utm(lon, lat):
    return Transformer.from_crs(4326, 32616, always_xy=True).transform(lon, lat)


@pytest.mark.parametrize("lon, lat, epsg", [
    (-84.2, 36.3, 32616),   # Tennessee
    (-84.2, -36.3, 32716),  # southern hemisphere
    (5.5, 60.5, 32632),     # south-west Norway: zone 32V, not 31
    (15.0, 78.0, 32633),    # Svalbard: zone 33X
    (7.0, 78.0, 32631),     # Svalbard: zone 31X spans 0..9 E
])
def test_utm_zone(lon, lat, epsg):
    assert utm_crs_for(lon, lat).to_epsg() == epsg


def test_field_remembers_the_source_crs(lonlat):
    d, a, _ = lonlat
    f = of.FieldModel.from_files(d / "dem.tif", d / "lc.tif")
    assert f.crs.to_epsg() == 32616 and f.source_crs.to_epsg() == 4326
    assert f.resampled(100.0).source_crs.to_epsg() == 4326


def _route_figures(route):
    return {k: v for k, v in route.stats().items() if "second" not in k}


def test_a_pickled_field_has_the_same_crs_transform_and_routes(lonlat):
    # what a process pool, a Dask worker or the demo cache reads back: the CRS and the
    # transform are kept as their own pickles until first use (rasterio CRS, affine.Affine)
    import pickle

    from rasterio.crs import CRS

    from ompl_field.crs import crs_label, field_crs_label
    from ompl_field.planner import plan_configs

    d, a, b = lonlat
    f = of.FieldModel.from_files(d / "dem.tif", d / "lc.tif")
    back = pickle.loads(pickle.dumps(f))
    assert back.bounds == f.bounds  # read before the transform is made
    assert field_crs_label(back) == "EPSG:32616" and field_crs_label(back, "source_crs") == "EPSG:4326"
    assert isinstance(back.crs, CRS) and isinstance(back.source_crs, CRS) and isinstance(back.transform, Affine)
    assert (back.crs, back.source_crs, back.transform) == (f.crs, f.source_crs, f.transform)
    assert back.crs.to_wkt() == f.crs.to_wkt() and back.source_crs.to_wkt() == f.source_crs.to_wkt()
    assert repr(back) == repr(f) and back.fingerprint == f.fingerprint
    assert crs_label(back.crs) == field_crs_label(back)
    assert crs_label(back.source_crs) == field_crs_label(f, "source_crs")
    twice = pickle.loads(pickle.dumps(pickle.loads(pickle.dumps(back))))  # made or not, the same again
    assert (twice.crs, twice.source_crs, twice.transform) == (f.crs, f.source_crs, f.transform)
    ua, ub = to_utm(*a), to_utm(*b)
    (_, want, _), = plan_configs(f, "medium", ua, ub, ["energy-astar"])
    (_, got, _), = plan_configs(pickle.loads(pickle.dumps(f)), "medium", ua, ub, ["energy-astar"])
    assert _route_figures(got) == _route_figures(want)
    assert np.array_equal(got.xs, want.xs) and np.array_equal(got.ys, want.ys)
    # copies share one object, made once; a default source CRS is the CRS, also unpickled
    dup = pickle.loads(pickle.dumps(of.datasets.synthetic_field(8, 8, seed=1)))
    import copy

    twin = copy.copy(dup)
    assert twin.crs is dup.crs and dup.source_crs is dup.crs and dup.crs == CRS.from_epsg(32616)
    twin.crs = "EPSG:4326"  # a plain attribute as before: rebinding one copy's leaves the other's
    assert twin.crs == "EPSG:4326" and dup.crs == CRS.from_epsg(32616) and twin.source_crs is dup.crs
    twin.transform = Affine(30.0, 0.0, 10.0, 0.0, -30.0, 20.0)
    assert twin.bounds == (10.0, -220.0, 250.0, 20.0) and dup.bounds == (0.0, 0.0, 240.0, 240.0)


def test_an_unpickled_field_makes_its_crs_and_transform_only_when_asked(lonlat, tmp_path):
    import pickle

    d, a, b = lonlat
    f = of.FieldModel.from_files(d / "dem.tif", d / "lc.tif")
    f._crs_label("crs")  # labels known before pickling travel with it (the demo cache's are)
    f._crs_label("source_crs")
    (tmp_path / "f.pickle").write_bytes(pickle.dumps(f))
    child = f"""
import json, pickle, sys
from ompl_field.crs import field_crs_label
with open({str(tmp_path / "f.pickle")!r}, "rb") as fh:
    f = pickle.load(fh)
out = {{"bounds": list(f.bounds), "labels": [field_crs_label(f), field_crs_label(f, "source_crs")],
       "cell": list(f.world_to_cell(*f.cell_to_world(3, 4))),
       "lazy": not any(m in sys.modules for m in ("rasterio", "rasterio.crs", "affine"))}}
out.update(crs=f.crs.to_wkt(), source_crs=f.source_crs.to_wkt(), transform=list(f.transform)[:6],
           made="rasterio.crs" in sys.modules and "affine" in sys.modules)
print(json.dumps(out))
"""
    p = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["lazy"] and out["made"]
    assert out["bounds"] == list(f.bounds) and out["labels"] == ["EPSG:32616", "EPSG:4326"]
    assert out["cell"] == [3, 4]
    assert (out["crs"], out["source_crs"]) == (f.crs.to_wkt(), f.source_crs.to_wkt())
    assert out["transform"] == list(f.transform)[:6]


def test_a_pickle_of_the_earlier_layout_still_loads():
    # FieldModel's state as it was before the CRS and transform were kept as pickles
    f = of.datasets.synthetic_field(8, 8, seed=2)
    state = f.__getstate__()
    for key in ("_crs", "_source_crs", "_transform", "_origin"):
        del state[key]
    state.update(transform=f.transform, crs=f.crs, source_crs=f.crs)
    old = object.__new__(of.FieldModel)
    old.__setstate__(state)
    assert (old.crs, old.transform, old.bounds) == (f.crs, f.transform, f.bounds) and old.source_crs is old.crs
    assert old.fingerprint == f.fingerprint


def test_make_setup_and_plan_tour_take_points_in_another_crs(lonlat):
    d, a, b = lonlat
    f = of.FieldModel.from_files(d / "dem.tif", d / "lc.tif")
    ss = of.make_setup(f, "medium", a, b, crs="EPSG:4326")
    ref = of.make_setup(f, "medium", to_utm(*a), to_utm(*b))
    assert ss.field_problem.start_cell == ref.field_problem.start_cell == f.world_to_cell(*to_utm(*a))
    assert ss.field_problem.goal_cell == ref.field_problem.goal_cell
    t = of.plan_tour(f, "medium", {"a": a, "b": b, "m": ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)}, start="a",
                     crs=f.source_crs)
    t_ref = of.plan_tour(f, "medium", {"a": to_utm(*a), "b": to_utm(*b),
                                       "m": to_utm((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)}, start="a")
    assert t.order == t_ref.order and t.energy_j == pytest.approx(t_ref.energy_j)
    with pytest.raises(of.OutOfBoundsError, match=r"in EPSG:4326 is outside the raster bounds lon \[-84\.3"):
        of.make_setup(f, "medium", (-80.0, 36.5), b, crs="EPSG:4326")


def test_plan_reads_lonlat_points_of_a_lonlat_dem(lonlat):
    d, a, b = lonlat
    F = ["--dem", str(d / "dem.tif"), "--landcover", str(d / "lc.tif")]
    r = run("plan", *F, "--start", f"{a[0]},{a[1]}", "--goal", f"{b[0]},{b[1]}", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["command"] == "plan"
    assert out["field"]["crs"] == "EPSG:32616" and out["field"]["source_crs"] == "EPSG:4326"
    assert out["field"]["points_crs"] == "EPSG:4326"
    assert out["start"] == pytest.approx(list(to_utm(*a)), abs=1e-6)
    # the same points in the working CRS with --crs: the same route
    ua, ub = to_utm(*a), to_utm(*b)
    r2 = run("plan", *F, "--crs", "EPSG:32616", "--start", f"{ua[0]},{ua[1]}", "--goal", f"{ub[0]},{ub[1]}",
             "-v", "--json")
    assert r2.returncode == 0, r2.stderr
    assert json.loads(r2.stdout)["energy_j"] == pytest.approx(out["energy_j"])
    # the summary names the working CRS
    r3 = run("plan", *F, "--start", f"{a[0]},{a[1]}", "--goal", f"{b[0]},{b[1]}")
    assert "working CRS EPSG:32616" in r3.stdout and "points in EPSG:4326" in r3.stdout


def test_out_of_bounds_shows_the_bounds_in_the_users_crs(lonlat):
    d, a, b = lonlat
    F = ["--dem", str(d / "dem.tif"), "--landcover", str(d / "lc.tif")]
    r = run("plan", *F, "--start", "-80,36.5", "--goal", f"{b[0]},{b[1]}")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--start (-80.000000, 36.500000) in EPSG:4326 is outside the raster bounds lon [-84.3" in r.stderr
    r = run("plan", *F, "--crs", "EPSG:nope", "--start", "1,1", "--goal", "2,2")
    assert r.returncode == 2 and "--crs must name a coordinate reference system" in r.stderr


def test_geojson_targets_are_lonlat_unless_the_file_names_a_crs(lonlat, tmp_path):
    d, a, b = lonlat
    F = ["--dem", str(d / "dem.tif"), "--landcover", str(d / "lc.tif")]
    m = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
    pts = {"a": a, "m": m, "b": b}

    def fc(coords, crs=None):
        feats = [{"type": "Feature", "properties": {"name": n}, "geometry": {"type": "Point", "coordinates": list(xy)}}
                 for n, xy in coords.items()]
        return json.dumps({"type": "FeatureCollection", **({"crs": crs} if crs else {}), "features": feats})

    (tmp_path / "ll.geojson").write_text(fc(pts))
    (tmp_path / "utm.geojson").write_text(fc({n: to_utm(*xy) for n, xy in pts.items()},
                                             {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32616"}}))
    (tmp_path / "t.csv").write_text("name,x,y\n" + "".join(f"{n},{x},{y}\n" for n, (x, y) in pts.items()))
    outs = []
    for f in ("ll.geojson", "utm.geojson", "t.csv"):
        r = run("tour", *F, "--targets", str(tmp_path / f), "--start", "a", "--json")
        assert r.returncode == 0, (f, r.stderr)
        outs.append(json.loads(r.stdout))
    assert outs[0]["field"]["points_crs"] == "EPSG:4326" and outs[1]["field"]["points_crs"] == "EPSG:32616"
    assert outs[2]["field"]["points_crs"] == "EPSG:4326"  # a CSV: the DEM's own CRS
    assert outs[0]["order"] == outs[1]["order"] == outs[2]["order"]
    assert outs[0]["energy_j"] == pytest.approx(outs[1]["energy_j"]) == pytest.approx(outs[2]["energy_j"])


def test_tour_demo_takes_point_names():
    r = run("tour", "--demo", "--cell-size", "300", "--targets", "a,C,E", "--start", "c", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["command"] == "tour" and sorted(out["order"]) == ["A", "C", "E"] and out["order"][0] == "C"
    r = run("tour", "--demo", "--targets", "A,Z")
    assert r.returncode == 2 and "Z not a demo point" in r.stderr


def test_verbose_anywhere():
    for args in (("-v", "vehicles"), ("vehicles", "-v"), ("vehicles", "--verbose", "--json")):
        r = run(*args)
        assert r.returncode == 0, (args, r.stderr)


def test_route_figures_say_distance_or_elevation(tmp_path):
    """A 30 m grid rising 10 m per column (18.4 deg): east over 5 cells and back."""
    from ompl_field.physics import Physics
    from ompl_field.route import Route, route_table

    z = np.tile(10.0 * np.arange(8), (8, 1))
    f = of.FieldModel.from_arrays(z, np.full((8, 8), 2), 30.0, crs="EPSG:32616")
    x0, y = f.cell_to_world(4, 1)
    xs = x0 + 30.0 * np.array([0, 1, 2, 3, 4, 5, 4, 3, 2, 1, 0])
    r = Route.from_points(Physics(f, of.vehicle("medium")), xs, np.full(xs.shape, y))
    assert r.elevation_gain_m == pytest.approx(50.0) and r.elevation_loss_m == pytest.approx(50.0)
    assert r.uphill_distance_m == pytest.approx(150.0) and r.downhill_distance_m == pytest.approx(150.0)
    assert r.flat_distance_m == pytest.approx(0.0)
    s = r.stats()
    assert "ascent_m" not in s and s["elevation_gain_m"] == pytest.approx(50.0)
    with pytest.deprecated_call():
        assert r.ascent_m == r.uphill_distance_m
    table = route_table([("out-and-back", r, 0.0)])
    assert "gain m" in table and "uphill m" in table and "elevation climbed" in table
    from ompl_field.export import write_csv

    write_csv(f, [("r", r)], tmp_path / "r.csv")
    last = (tmp_path / "r.csv").read_text().splitlines()[-1].split(",")
    assert last[-3:] == ["300.0", "50.0", "50.0"]


def test_one_planner_registry_and_help_for_every_flag():
    """plan and bench take the same names (issue 14: plan --planner energy-astar vs bench
    --planners EnergyAStar); every flag of every command has a help text."""
    import argparse

    from ompl_field.benchmark import PLAN_PLANNERS, canonical_planner, check_planners, planner_rows
    from ompl_field.cli import build_parser

    assert canonical_planner("energy-astar") == canonical_planner("energyastar") == "EnergyAStar"
    assert check_planners("energy-astar,rrtstar,EnergyAStar") == ["EnergyAStar", "RRTstar"]
    ap = build_parser()
    for alias in ("energy-astar", "EnergyAStar", "PAPER-astar"):
        args = ap.parse_args(["plan", "--demo", "--start", "A", "--goal", "B", "--planner", alias])
        assert args.planner in PLAN_PLANNERS
    rows = {r["name"]: r for r in planner_rows()}
    assert rows["EnergyAStar"]["aliases"] == ["energy-astar"] and rows["RRTstar"]["commands"] == ["bench"]
    sub = next(a for a in ap._actions if isinstance(a, argparse._SubParsersAction))
    for name, p in sub.choices.items():
        for act in p._actions:
            assert act.help, (name, act.option_strings)
    r = run("plan", "--demo", "--start", "A", "--goal", "B", "--objective", "fastest")
    assert r.returncode == 2 and "invalid choice: 'fastest'" in r.stderr


def test_readme_worked_example_runs_as_written(tmp_path):
    """The README's commands for a lon/lat GeoTIFF and a GeoJSON point file (issue 14:
    "the README commands run on a fresh clone"), run as they are written, in a fresh folder."""
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text = (root / "README.md").read_text()
    section = text[text.index("## Your own data"):]
    block = section[section.index("```bash") + 7:]
    block = block[:block.index("```")].replace("\\\n", " ")
    cmds = [ln.split() for ln in block.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    assert [c[0] for c in cmds] == ["python", "ompl-field", "ompl-field"]
    for c in cmds:
        argv = ([sys.executable, str(root / c[1]), *c[2:]] if c[0] == "python"
                else [sys.executable, "-m", "ompl_field.cli", *c[1:]])
        r = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, (c, r.stderr)
    out = tmp_path / "lonlat-example"
    assert "working CRS EPSG:32613" in r.stdout and "order  : A -> C -> B" in r.stdout
    for f in ("route.geojson", "route.csv", "route.png", "tour.geojson", "tour.png"):
        assert (out / f).exists(), f
    props = json.loads((out / "tour.geojson").read_text())["features"][0]["properties"]
    assert props["working_crs"] == "EPSG:32613"  # stored in the outputs
    # the route starts where the GeoJSON's point A is (pyproj oracle, within one cell)
    pts = {f["properties"]["name"]: f["geometry"]["coordinates"]
           for f in json.loads((out / "points.geojson").read_text())["features"]}
    start = json.loads((out / "route.geojson").read_text())["features"][0]["geometry"]["coordinates"][0]
    tr = Transformer.from_crs(4326, 32613, always_xy=True)
    (x0, y0), (x1, y1) = tr.transform(*pts["A"]), tr.transform(*start[:2])
    assert np.hypot(x1 - x0, y1 - y0) < 50.0
    assert re.search(r"--start ([-\d.]+),([-\d.]+)", block).groups() == tuple(map(str, pts["A"]))


def test_maps_have_a_scale_bar_north_arrow_and_one_colour_per_leg(tmp_path, monkeypatch):
    """What the route and tour maps show (issue 14, point 5), read off the figure itself."""
    import matplotlib

    matplotlib.use("Agg")
    from ompl_field import export, maps
    from ompl_field.maps import nice_length as _nice_length, route_colours as _route_colours

    assert [_nice_length(v) for v in (3400.0, 29000.0, 260.0)] == [500.0, 5000.0, 50.0]
    assert len(set(_route_colours(12))) == 12 and len(set(_route_colours(30))) == 30
    seen = {}
    monkeypatch.setattr(maps, "save_figure", lambda fig, dest, **kw: seen.setdefault("fig", fig) and str(dest))
    f = of.datasets.demo_field(300.0)
    pts = of.datasets.demo_points(f)
    t = of.plan_tour(f, "medium", {k: pts[k] for k in "ACE"}, start="C")
    export.write_png(f, [(f"{l['from']}->{l['to']}", l["route"]) for l in t.legs], tmp_path / "t.png",
                     title="tour", points={k: pts[k] for k in "ACE"}, total_energy=True)
    ax = seen["fig"].axes[0]
    labels = [h.get_label() for h in ax.get_legend().legend_handles]
    assert labels[0].startswith("C->") and "target (name)" in labels and "road (1)" in labels
    legs = [ln for ln in ax.get_lines() if "->" in ln.get_label()]
    assert len({str(ln.get_color()) for ln in legs}) == len(legs) == 2  # one colour per leg
    assert {"0", "km"} & {t.get_text().split(" ")[-1] for t in ax.texts}  # the scale bar's labels
    assert "N" in [t.get_text() for t in ax.texts] and {"A", "C", "E"} <= {t.get_text() for t in ax.texts}
    assert "vehicle medium, energy" in ax.get_title() and "e6" not in ax.yaxis.get_offset_text().get_text()
    ticks = [t.get_text() for t in ax.get_yticklabels()]
    assert len(set(ticks)) == len(ticks)  # no repeated km labels


def test_errors_show_a_lonlat_dems_own_bounds_and_hint_at_swapped_coordinates(lonlat):
    """The working grid (UTM) reaches beyond the lon/lat file's edges: a point there is
    outside the raster (it was "a nodata DEM cell"), and the bounds shown are the file's."""
    from ompl_field.problem import check_point

    d, a, b = lonlat
    F = ["--dem", str(d / "dem.tif"), "--landcover", str(d / "lc.tif")]
    left, right, bottom, top = LON0, LON0 + N * STEP, LAT0 - N * STEP, LAT0
    f = of.FieldModel.from_files(d / "dem.tif", d / "lc.tif")
    wl, wb, wr, wt = f.bounds
    # a point just beyond the file's west edge, inside the reprojected grid's box
    lon, lat = left - 0.1 * STEP, (bottom + top) / 2
    assert f.contains(*to_utm(lon, lat)) and not np.isfinite(f.elevation[f.world_to_cell(*to_utm(lon, lat))])
    want = f"lon [{left:.6f}, {right:.6f}], lat [{bottom:.6f}, {top:.6f}]"
    r = run("plan", *F, "--start", f"{lon},{lat}", "--goal", f"{b[0]},{b[1]}")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert f"--start ({lon:.6f}, {lat:.6f}) in EPSG:4326 is outside the raster bounds {want}" in r.stderr
    r = run("plan", *F, "--start", f"{a[1]},{a[0]}", "--goal", f"{b[0]},{b[1]}")  # lat, lon
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert (f"--start ({a[1]:.6f}, {a[0]:.6f}) in EPSG:4326 is outside the raster bounds {want}; swapped, "
            f"({a[0]:.6f}, {a[1]:.6f}) is inside: give lon, lat, in that order") in r.stderr
    # the same point in the working CRS: outside too
    with pytest.raises(of.OutOfBoundsError, match="is outside the raster bounds"):
        check_point(f, to_utm(lon, lat), "goal")
    # metres in full (they were %g: "4.04137e+06")
    ux, uy = to_utm(*a)
    with pytest.raises(of.OutOfBoundsError, match=rf"^goal \({ux + 1e5:.1f}, {uy:.1f}\) is outside the raster "
                                                  rf"bounds x \[{wl:.1f}, {wr:.1f}\], y \[{wb:.1f}, {wt:.1f}\]$"):
        check_point(f, (ux + 1e5, uy), "goal")


def test_campaign_points_are_in_the_dems_crs_unless_a_crs_key_or_points_file_names_another(lonlat, tmp_path):
    # a lon/lat DEM: [X, Y] in lon/lat by default (as plan, tour and bench read them), in
    # a problem's or field's crs, or in the CRS a GeoJSON points file names (lon/lat unless
    # its crs member names another); every way gives the same cells
    import json

    from ompl_field.benchmark.campaign import load_config

    d, a, b = lonlat
    ua, ub = to_utm(*a), to_utm(*b)
    fc = {"type": "FeatureCollection", "crs": {"type": "name", "properties": {"name": "EPSG:32616"}},
          "features": [{"type": "Feature", "properties": {"name": n}, "geometry": {"type": "Point",
                                                                                  "coordinates": list(xy)}}
                       for n, xy in (("a", ua), ("b", ub))]}
    (tmp_path / "pts.geojson").write_text(json.dumps(fc))
    text = (f'planners = ["EnergyAStar"]\n[fields.ll]\ndem = "{d / "dem.tif"}"\nlandcover = "{d / "lc.tif"}"\n'
            f'[fields.utm]\ndem = "{d / "dem.tif"}"\nlandcover = "{d / "lc.tif"}"\ncrs = "EPSG:32616"\n'
            f'[problems.lonlat]\nfield = "ll"\nstart = [{a[0]}, {a[1]}]\ngoal = [{b[0]}, {b[1]}]\n'
            f'[problems.keyed]\nfield = "ll"\ncrs = "EPSG:32616"\nstart = [{ua[0]}, {ua[1]}]\ngoal = [{ub[0]}, {ub[1]}]\n'
            f'[problems.fieldkey]\nfield = "utm"\nstart = [{ua[0]}, {ua[1]}]\ngoal = [{ub[0]}, {ub[1]}]\n'
            f'[problems.file]\nfield = "ll"\npoints = "pts.geojson"\npairs = "all"\n')
    (tmp_path / "c.toml").write_text(text)
    cfg = load_config(tmp_path / "c.toml")
    f = of.FieldModel.from_files(d / "dem.tif", d / "lc.tif")
    cell = {p.name.split("/")[0]: (f.world_to_cell(*p.start), f.world_to_cell(*p.goal)) for p in cfg.problems}
    want = (f.world_to_cell(*ua), f.world_to_cell(*ub))
    assert cell["lonlat"] == cell["keyed"] == cell["fieldkey"] == cell["file:a-b"] == want
    (tmp_path / "bad.toml").write_text(text.replace('crs = "EPSG:32616"\nstart', 'crs = "EPSG:99999"\nstart', 1))
    p = run("campaign", tmp_path / "bad.toml", "--list")
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "problems.keyed.crs" in p.stderr, p.stderr
