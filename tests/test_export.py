"""Maps: drawn from the raster sampled down to the figure's pixels (bounded memory)."""

from pathlib import Path

import numpy as np

import ompl_field as of
from ompl_field.export import MAP_SAMPLES, display_grid, write_png


def test_display_grid_samples_a_large_raster_down_without_copying_it():
    z = np.zeros((3001, 2500))
    z[:10] = np.nan  # a nodata strip
    f = of.FieldModel.from_arrays(z, np.full(z.shape, 2), cell_size=1.0)
    zs, lc, k, (left, right, bottom, top) = display_grid(f)
    assert k == 5 and max(zs.shape) <= MAP_SAMPLES  # ceil(3001 / 640) = 5: block centres 2, 7, ... 2997
    assert zs.shape == (600, 500) and lc.shape == zs.shape
    assert np.shares_memory(zs, f.elevation)  # a view, no copy
    # the samples' codes, looked up: the whole-grid landcover is never made
    assert "landcover" not in f._lazy and lc.size == zs.size and np.array_equal(lc, f.landcover[2::5, 2::5])
    assert np.isnan(zs[:2]).all() and np.isfinite(zs[2:]).all()
    fl, fb, fr, ft = f.bounds
    assert (left, top) == (fl, ft) and right == fl + 500 * 5 and bottom == ft - 600 * 5  # the last, partial block is not drawn


def test_a_small_raster_is_drawn_cell_for_cell(tmp_path):
    f = of.datasets.synthetic_field(20, 30, cell_size=30.0, seed=2)
    zs, lc, k, extent = display_grid(f)
    assert k == 1 and zs.shape == (20, 30) and extent == (f.bounds[0], f.bounds[2], f.bounds[1], f.bounds[3])
    write_png(f, [], tmp_path / "m.png", title="t")
    assert (tmp_path / "m.png").read_bytes()[:4] == b"\x89PNG"


# ---------------------------------------------------------------- what a map shows (issue 29)
import colorsys
import json
import math
import xml.etree.ElementTree as ET

import pytest
from matplotlib.colors import to_rgb

from ompl_field import maps
from ompl_field.physics import Physics
from ompl_field.route import Route

GPX = "{http://www.topografix.com/GPX/1/1}"


def _drawn(monkeypatch, field, routes, **kw):
    """The axes write_png draws (its figure kept, not saved) and the figure drawn once."""
    import matplotlib

    matplotlib.use("Agg")
    seen = {}
    monkeypatch.setattr(maps, "save_figure", lambda fig, dest, **k: seen.setdefault("fig", fig) and str(dest))
    write_png(field, routes, "unused.png", **kw)
    fig = seen["fig"]
    fig.canvas.draw()
    return fig.axes[0]


def _field():
    return of.datasets.synthetic_field(40, 60, cell_size=30.0, seed=4)


def _route(field, pts, name="r"):
    xs, ys = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
    return name, Route.from_points(Physics(field, of.vehicle("medium")), xs, ys)


def _inside(ax, artist):
    a, b = ax.get_window_extent(), artist.get_window_extent()
    return a.x0 <= b.x0 and b.x1 <= a.x1 and a.y0 <= b.y0 and b.y1 <= a.y1


def test_the_north_arrow_and_its_n_sit_inside_the_map_frame(monkeypatch):
    f = _field()
    ax = _drawn(monkeypatch, f, [_route(f, [(100, 100), (1500, 1000)])])
    north = [t for t in ax.texts if t.get_text() == "N"]
    arrows = [t for t in ax.texts if getattr(t, "arrow_patch", None) is not None]
    assert north and arrows
    assert all(_inside(ax, t) for t in north) and all(_inside(ax, a.arrow_patch) for a in arrows)


def test_the_scale_bar_has_four_segments_and_ticks_labelled_0_half_and_its_length(monkeypatch):
    from matplotlib.patches import Rectangle

    f = _field()
    ax = _drawn(monkeypatch, f, [_route(f, [(100, 100), (1500, 1000)])])
    left, _, right, _ = f.bounds
    length = maps.nice_length(right - left)  # 1800 m wide: 200 m
    labels = {t.get_text(): t.get_position()[0] for t in ax.texts}
    assert {"0", f"{length / 2:g}", f"{length:g} m"} <= set(labels)
    assert labels[f"{length:g} m"] - labels["0"] == pytest.approx(length)
    assert labels[f"{length / 2:g}"] - labels["0"] == pytest.approx(length / 2)
    segs = [p for p in ax.patches if isinstance(p, Rectangle) and p.get_width() == pytest.approx(length / 4)]
    assert len(segs) == 4 and len({tuple(p.get_facecolor()) for p in segs}) == 2  # alternating black and white
    assert all(_inside(ax, p) for p in segs)


def test_a_route_under_an_identical_one_still_shows(monkeypatch):
    """Two routes along the same cells: the one drawn first shows either side of the other."""
    f = _field()
    pts = [(100, 100), (900, 600), (1500, 1000)]
    ax = _drawn(monkeypatch, f, [_route(f, pts, "under"), _route(f, pts, "over")])
    box = ax.get_window_extent()
    img = np.asarray(ax.figure.canvas.buffer_rgba())[:, :, :3].astype(int)
    h = img.shape[0]
    img = img[int(h - box.y1):int(h - box.y0), int(box.x0):int(box.x1)]  # the map only, not the legend
    for colour in maps.route_colours(2):
        rgb = np.array(to_rgb(colour)) * 255
        assert (np.abs(img - rgb).max(axis=2) <= 6).sum() > 50, colour


def test_start_and_goal_are_labelled_with_their_names_and_the_title_has_the_energy(monkeypatch):
    f = _field()
    a, b = _route(f, [(100, 100), (1500, 1000)], "one"), _route(f, [(100, 100), (800, 100), (1500, 1000)], "two")
    ax = _drawn(monkeypatch, f, [a, b], ends=("A", "B"))
    at = {t.get_text(): t.xy for t in ax.texts if hasattr(t, "xy") and t.get_text() in ("A", "B")}
    assert at["A"] == pytest.approx((100, 100)) and at["B"] == pytest.approx((1500, 1000))
    best = min(a[1].energy_j, b[1].energy_j) / 1e6
    assert f"{best:.1f} MJ" in ax.get_title()  # the least of the two routes' energies
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "start (A)" in labels and "goal (B)" in labels


def test_stone_does_not_read_as_snow_and_impassable_classes_say_so(monkeypatch):
    z = np.tile(np.linspace(100, 130, 12), (12, 1))
    lc = np.repeat(np.arange(1, 7), 24).reshape(12, 12)  # all six paper classes
    f = of.FieldModel.from_arrays(z, lc, cell_size=30.0, crs="EPSG:32616")
    ax = _drawn(monkeypatch, f, [])
    patches = {t.get_text(): p for t, p in zip(ax.get_legend().get_texts(), ax.get_legend().legend_handles)}
    r, g, b = to_rgb(patches["stone (4)"].get_facecolor()[:3])
    assert colorsys.rgb_to_hls(r, g, b)[1] < 0.6 and r >= b  # darker than snow, warm rather than icy
    assert "water (6), impassable" in patches and patches["water (6), impassable"].get_hatch()
    assert not any("impassable" in k for k in patches if not k.startswith("water"))


def test_route_colours_are_neither_green_nor_grey():
    for n in (1, 8, 10, 12, 30):
        for c in maps.route_colours(n):
            h, s, v = colorsys.rgb_to_hsv(*to_rgb(c))
            assert s >= 0.5 and v >= 0.3, c  # not grey or black: the road class
            assert not 70 <= h * 360 <= 170, c  # not green: vegetation


@pytest.fixture(scope="module")
def closed_tour():
    f = of.datasets.demo_field(300.0)
    pts = of.datasets.demo_points(f)
    return f, of.plan_tour(f, "medium", {k: pts[k] for k in "ACE"}, start="C", closed=True)


def test_a_closed_tours_stops_title_and_markers_include_the_return(monkeypatch, closed_tour):
    f, t = closed_tour
    assert t.stops[0] == t.stops[-1] == "C" and len(t.stops) == 4 and t.summary()["order"] == t.stops
    seen = {}
    monkeypatch.setattr(maps, "save_figure", lambda fig, dest, **k: seen.setdefault("fig", fig) and str(dest))
    from ompl_field import export

    monkeypatch.setattr(export, "write_geojson", lambda *a, **k: None)
    monkeypatch.setattr(export, "write_csv", lambda *a, **k: None)
    monkeypatch.setattr(export, "write_gpx", lambda *a, **k: None)
    import ompl_field.profile as prof

    monkeypatch.setattr(prof, "write_profile", lambda *a, **k: None)
    t.write("unused.geojson")
    ax = seen["fig"].axes[0]
    assert " -> ".join(t.stops) in ax.get_title()
    texts = {x.get_text() for x in ax.texts}
    assert "C (1, 4)" in texts and {f"{t.stops[1]} (2)", f"{t.stops[2]} (3)"} <= texts
    markers = {ln.get_marker() for ln in ax.get_lines() if len(ln.get_xdata()) == 1}
    assert "^" in markers and "o" in markers  # the start unlike the other targets
    assert "start C (and end: closed tour)" in [x.get_text() for x in ax.get_legend().get_texts()]


def test_an_open_tours_start_and_end_are_marked_apart_from_the_other_targets(monkeypatch):
    f = of.datasets.demo_field(300.0)
    pts = {k: of.datasets.demo_points(f)[k] for k in "ACE"}
    t = of.plan_tour(f, "medium", pts, start="C", end="E")
    ax = _drawn(monkeypatch, f, [(f"{l['from']}->{l['to']}", l["route"]) for l in t.legs], points=pts,
                stops=t.stops, total_energy=True)
    by_marker = {ln.get_marker(): (ln.get_xdata()[0], ln.get_ydata()[0]) for ln in ax.get_lines()
                 if len(ln.get_xdata()) == 1}
    assert by_marker["^"] == pytest.approx(pts["C"]) and by_marker["s"] == pytest.approx(pts["E"])
    assert by_marker["o"] == pytest.approx(pts["A"])
    assert {"C (1)", "A (2)", "E (3)"} <= {x.get_text() for x in ax.texts}
    labels = [x.get_text() for x in ax.get_legend().get_texts()]
    assert "start C" in labels and "end E" in labels


def test_the_tour_geojson_and_gpx_hold_the_targets_with_their_visit_order(tmp_path, closed_tour):
    f, t = closed_tour
    files = t.write(tmp_path / "t.geojson")
    assert sorted(Path(p).name for p in files) == ["t.csv", "t.geojson", "t.gpx", "t.png", "t.profile.png"]
    feats = json.loads((tmp_path / "t.geojson").read_text())["features"]
    lines = [x for x in feats if x["geometry"]["type"] == "LineString"]
    points = {x["properties"]["name"]: x for x in feats if x["geometry"]["type"] == "Point"}
    assert len(lines) == 3 and set(points) == {"A", "C", "E"}
    assert points["C"]["properties"]["visit_order"] == [1, 4] and points["C"]["properties"]["role"] == "start and end"
    for i, n in enumerate(t.stops[1:-1], start=2):
        assert points[n]["properties"]["visit_order"] == [i] and points[n]["properties"]["role"] == "target"
    # the point is where the legs leave it: the first vertex of its leg
    leg = next(x for x in lines if x["properties"]["name"].startswith("C->"))
    assert points["C"]["geometry"]["coordinates"][:2] == pytest.approx(leg["geometry"]["coordinates"][0][:2])
    root = ET.parse(tmp_path / "t.gpx").getroot()
    assert root.tag == f"{GPX}gpx" and root.get("version") == "1.1"
    assert [w.findtext(f"{GPX}name") for w in root.findall(f"{GPX}wpt")] == ["C", t.stops[1], t.stops[2]]


def test_a_friction_table_file_names_its_classes_for_legend_and_errors(tmp_path, monkeypatch):
    from ompl_field.errors import ImpassablePointError
    from ompl_field.problem import check_point

    p = tmp_path / "f.toml"
    p.write_text('11 = {mu = "impassable", name = "open water"}\n42 = {mu = 0.9, name = "evergreen forest"}\n'
                 '71 = 0.5\n')
    z = np.tile(np.linspace(100, 130, 10), (10, 1))
    lc = np.full((10, 10), 42)
    lc[:, :3] = 11
    lc[0, -1] = 71
    f = of.FieldModel.from_arrays(z, lc, cell_size=30.0, friction=str(p), crs="EPSG:32616")
    assert f.class_names == {11: "open water", 42: "evergreen forest", 71: "class71"}
    ax = _drawn(monkeypatch, f, [])
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "open water (11), impassable" in labels and "evergreen forest (42)" in labels
    with pytest.raises(ImpassablePointError, match="open water"):
        check_point(f, (15.0, 150.0), "--start")
    p.write_text('11 = {mu = 0.2, label = "x"}\n')
    with pytest.raises(of.FrictionError, match="label"):
        of.friction.load_friction(p)


def test_the_nlcd_preset_names_its_classes_and_blocks_water_and_wetlands():
    t = of.friction.load_friction("nlcd")
    assert sorted(t) == [11, 12, 21, 22, 23, 24, 31, 41, 42, 43, 51, 52, 71, 72, 73, 74, 81, 82, 90, 95]
    assert t[11] is None and t[12] is None and t[90] is None and t[95] is None
    assert t[22] == 0.1 and t[31] == 0.8 and t[42] == 0.9 and t[71] == 0.5 and t[82] == 0.4
    z = np.tile(np.linspace(100, 130, 4), (4, 1))
    f = of.FieldModel.from_arrays(z, np.array([[11, 42, 42, 82]] * 4), cell_size=30.0, friction="nlcd")
    assert f.class_names[11] == "open water" and f.describe_cell(0, 3) == "a crops cell (class 82)"


def test_the_elevation_profile_follows_the_terrain_with_pieces_coloured_by_slope(tmp_path, monkeypatch):
    """On a plane rising 0.1 m per metre eastwards: an eastward leg climbs at atan(0.1),
    a northward one is flat, a westward one descends."""
    from matplotlib.collections import LineCollection

    import ompl_field.profile as prof

    z = np.tile(np.arange(30) * 3.0, (30, 1))  # 30 m cells: 0.1 m/m east
    f = of.FieldModel.from_arrays(z, np.full((30, 30), 2), cell_size=30.0, crs="EPSG:32616")
    r = _route(f, [(105, 105), (705, 105), (705, 705), (405, 705)], "zigzag")
    seen = {}
    monkeypatch.setattr(prof, "save_figure", lambda fig, dest, **k: seen.setdefault("fig", fig) and str(dest))
    prof.write_profile(f, [r], tmp_path / "p.png")
    ax = seen["fig"].axes[0]
    lc = next(c for c in ax.collections if isinstance(c, LineCollection))
    segs, slopes = lc.get_segments(), np.asarray(lc.get_array())
    assert segs[-1][1][0] == pytest.approx(r[1].length_m / 1000)  # km, horizontal
    assert segs[0][0][1] == pytest.approx(f.elevation_at(105.0, 105.0))
    mid_x = np.array([(s[0][0] + s[1][0]) / 2 for s in segs]) * 1000
    up, flat, down = slopes[mid_x < 600], slopes[(mid_x > 600) & (mid_x < 1200)], slopes[mid_x > 1200]
    assert up == pytest.approx(math.degrees(math.atan(0.1)), abs=1e-6)
    assert flat == pytest.approx(0.0, abs=1e-6) and down == pytest.approx(-math.degrees(math.atan(0.1)), abs=1e-6)
    assert ax.get_xlabel().startswith("distance (km") and ax.get_ylabel() == "elevation (m)"


def test_gpx_holds_a_track_per_route_with_lon_lat_and_elevations(tmp_path):
    from ompl_field.export import to_lonlat, write_gpx

    f = _field()
    name, r = _route(f, [(100, 100), (900, 600), (1500, 1000)], "energy-astar")
    write_gpx(f, [(name, r)], tmp_path / "r.gpx", waypoints={"A": (100.0, 100.0), "B": (1500.0, 1000.0)})
    root = ET.parse(tmp_path / "r.gpx").getroot()
    assert root.tag == f"{GPX}gpx" and root.get("version") == "1.1" and root.get("creator")
    assert [c.tag for c in root][:3] == [f"{GPX}metadata", f"{GPX}wpt", f"{GPX}wpt"]  # the schema's order
    wpts = {w.findtext(f"{GPX}name"): w for w in root.findall(f"{GPX}wpt")}
    lon, lat = to_lonlat(f, [100.0], [100.0])
    assert float(wpts["A"].get("lon")) == pytest.approx(lon[0], abs=1e-7)
    assert float(wpts["A"].get("lat")) == pytest.approx(lat[0], abs=1e-7)
    (trk,) = root.findall(f"{GPX}trk")
    assert trk.findtext(f"{GPX}name") == "energy-astar"
    pts = trk.findall(f"{GPX}trkseg/{GPX}trkpt")
    lon, lat = to_lonlat(f, r.xs, r.ys)
    assert len(pts) == len(r.xs)
    assert [float(p.get("lon")) for p in pts] == pytest.approx(lon, abs=1e-7)
    assert [float(p.get("lat")) for p in pts] == pytest.approx(lat, abs=1e-7)
    assert [float(p.findtext(f"{GPX}ele")) for p in pts] == pytest.approx(f.elevation_at(r.xs, r.ys), abs=0.006)
