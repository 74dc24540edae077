"""Barriers (issue 30) and the corner-cutting rule: no lattice move of any move set crosses
an impassable cell or passes between two impassable cells that share a corner."""

import json
from fractions import Fraction
import math

import numpy as np
import pytest

import ompl_field as of
from ompl_field.lattice import move_set
from ompl_field.physics import move_cost_grid
from ompl_field.search import field_search

from conftest import random_field, run_cli


def _wall_field(n, cell_size, anti):
    """Flat soil with a one-cell diagonal wall of water from corner to corner (its cells
    touch only at their corners), and the cells on either side."""
    lc = np.full((n, n), 2)
    for i in range(n):
        lc[i, n - 1 - i if anti else i] = 6
    f = of.FieldModel.from_arrays(np.zeros((n, n)), lc, cell_size)
    return f, ((0, 0), (n - 1, n - 1)) if anti else ((0, n - 1), (n - 1, 0))


@pytest.mark.parametrize("cell_size", [10.0, 2.0])  # 2 m: the turning model's bend primitives (of every move set)
@pytest.mark.parametrize("anti", [True, False])
@pytest.mark.parametrize("moves", [8, 16, 32])
@pytest.mark.parametrize("turning", [False, True])
def test_a_one_cell_diagonal_wall_stops_every_move_set(cell_size, anti, moves, turning):
    """Before: the diagonal moves (and the 32-move set's (1, 3) moves, through a corner at
    their midpoint) slipped between the wall's cells: a route was found."""
    f, (s, g) = _wall_field(12, cell_size, anti)
    ph = of.Physics(f, of.vehicle("medium"))
    for costs in ("field", "lattice"):
        res = field_search(ph, s, [g], moves=moves, turning=turning, costs=costs)
        assert res.status == "exhausted" and not np.isfinite(res.costs[0]), (costs, res.costs)
    # with a gap of one cell in the wall the route goes through the gap
    lc = np.array(f.landcover)
    lc[6, 5 if anti else 6] = 2
    g2 = of.FieldModel.from_arrays(np.zeros(f.shape), lc, cell_size)
    res = field_search(of.Physics(g2, of.vehicle("medium")), s, [g], moves=moves, turning=turning)
    assert np.isfinite(res.costs[0])


def _corner_cut(passable, r, c, dr, dc):
    """Independent: whether the segment between the centres of (r, c) and (r + dr, c + dc)
    passes through a cell corner whose two cells beside the segment are impassable
    (exact rationals: the corner's cells, the ones the segment enters just before and
    after it, and the other two)."""
    for i in range(1, 2 * max(abs(dr), abs(dc))):
        t = Fraction(i, 2 * max(abs(dr), abs(dc)))
        y, x = Fraction(2 * r + 1, 2) + dr * t, Fraction(2 * c + 1, 2) + dc * t
        if y.denominator != 1 or x.denominator != 1:
            continue
        eps = Fraction(1, 1000)
        entered = {(math.floor(y + s * eps * dr), math.floor(x + s * eps * dc)) for s in (-1, 1)}
        around = {(int(y) - a, int(x) - b) for a in (0, 1) for b in (0, 1)}
        sides = around - entered
        if len(sides) == 2 and not any(passable[q] for q in sides):
            return True
    return False


def _crossed(r, c, dr, dc):
    """Independent: the cells whose inside the segment passes through (dense sampling)."""
    ts = (np.arange(4000) + 0.5) / 4000  # (never a corner: those are at t = k / 2, k / 4, k / 6)
    return set(zip(np.floor(r + 0.5 + dr * ts).astype(int), np.floor(c + 0.5 + dc * ts).astype(int))) | {
        (r, c), (r + dr, c + dc)}


@pytest.mark.parametrize("moves", [8, 16, 32])
@pytest.mark.parametrize("seed", [1, 2])
def test_the_lattice_allows_exactly_the_moves_that_neither_cross_nor_cut_an_impassable_corner(moves, seed):
    """Every move of the stored lattices (the search's costs, the same functions) against
    an independent rule: inside the raster, every crossed cell passable, no corner between
    two impassable cells. Before: the corner-cutting moves were allowed."""
    f = random_field(seed, n=9, water=0.3)
    ph = of.Physics(f, of.vehicle("medium"))
    cost = ph.lattice("energy", constraints=False).cost if moves == 8 else move_cost_grid(ph, moves, "energy", False)
    dr, dc = move_set(moves)[:2]
    rows, cols = f.shape
    cut = 0
    for k in range(moves):
        for r in range(rows):
            for c in range(cols):
                rq, cq = r + int(dr[k]), c + int(dc[k])
                ok = 0 <= rq < rows and 0 <= cq < cols
                if ok:
                    ok = all(f.passable[q] for q in _crossed(r, c, int(dr[k]), int(dc[k])))
                    if ok and _corner_cut(f.passable, r, c, int(dr[k]), int(dc[k])):
                        ok = False
                        cut += 1
                assert np.isfinite(cost[k, r, c]) == ok, (k, r, c)
    assert cut > 0  # the fields have such corners


def _lonlat(field, xs, ys):
    from rasterio.warp import transform

    lon, lat = transform(field.crs, "EPSG:4326", list(xs), list(ys))
    return [[a, b] for a, b in zip(lon, lat)]


def _fc(*geoms):
    return {"type": "FeatureCollection",
            "features": [{"type": "Feature", "properties": {}, "geometry": g} for g in geoms]}


@pytest.fixture(scope="module")
def demo():
    f = of.datasets.demo_field(90.0)
    return f, of.datasets.demo_points(f)


def test_plan_with_a_barrier_file_on_the_demo_goes_round_it(demo, tmp_path):
    """A fence drawn as a line across the straight way from A to B, with one end free,
    on the demo's real DEM: the route avoids every cell the line touches, and costs more
    than without it; the same fence closed into a ring round A leaves no route (exit 3)."""
    from ompl_field.barriers import barrier_mask

    f, pts = demo
    (ax, ay), (bx, by) = pts["A"], pts["B"]
    mx, my = (ax + bx) / 2, (ay + by) / 2
    ux, uy = -(by - ay), bx - ax  # across the way
    n = math.hypot(ux, uy)
    ux, uy = ux / n, uy / n
    half = 0.3 * math.hypot(bx - ax, by - ay)
    line = {"type": "LineString", "coordinates": _lonlat(f, [mx - half * ux, mx + half * ux],
                                                         [my - half * uy, my + half * uy])}
    path = tmp_path / "fence.geojson"
    path.write_text(json.dumps(_fc(line)))
    common = ["plan", "--demo", "--start", "A", "--goal", "B", "--no-refine", "--json"]
    plain = run_cli(*common)
    fenced = run_cli(*common, "--barriers", path, "--out", tmp_path / "r.geojson")
    assert plain.returncode == 0 and fenced.returncode == 0, fenced.stderr
    e0, e1 = json.loads(plain.stdout)["energy_j"], json.loads(fenced.stdout)["energy_j"]
    assert e1 > e0
    mask = barrier_mask(f, [line])
    assert mask.sum() > 5
    feat = json.loads((tmp_path / "r.geojson").read_text())["features"][0]
    from rasterio.warp import transform

    lon, lat = zip(*[p[:2] for p in feat["geometry"]["coordinates"]])
    xs, ys = transform("EPSG:4326", f.crs, list(lon), list(lat))
    rows, cols, _ = f.cells_of(np.array(xs), np.array(ys))
    assert not mask[rows, cols].any()
    # the straight way crossed the fence's cells before: the plain route does
    r0 = run_cli(*common[:-1], "--out", tmp_path / "p.geojson")
    assert r0.returncode == 0
    feat0 = json.loads((tmp_path / "p.geojson").read_text())["features"][0]
    lon, lat = zip(*[p[:2] for p in feat0["geometry"]["coordinates"]])
    xs, ys = transform("EPSG:4326", f.crs, list(lon), list(lat))
    rows, cols, _ = f.cells_of(np.array(xs), np.array(ys))
    assert mask[rows, cols].any()
    # a ring round A: no way out
    ring = [(ax + 400 * math.cos(a), ay + 400 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 33)]
    ring_line = {"type": "LineString", "coordinates": _lonlat(f, *zip(*ring))}
    rp = tmp_path / "ring.geojson"
    rp.write_text(json.dumps(_fc(ring_line)))
    r = run_cli(*common, "--barriers", rp)
    assert r.returncode == 3, r.stderr


def test_a_polygon_barrier_covers_its_inside(demo):
    from ompl_field.barriers import barrier_mask

    f, pts = demo
    ax, ay = pts["C"]
    sq = [(ax - 500, ay - 500), (ax + 500, ay - 500), (ax + 500, ay + 500), (ax - 500, ay + 500), (ax - 500, ay - 500)]
    poly = {"type": "Polygon", "coordinates": [_lonlat(f, *zip(*sq))]}
    m = barrier_mask(f, [poly])
    r, c = f.world_to_cell(ax, ay)
    assert m[r, c] and m.sum() >= (1000 / 90) ** 2
    g = of.with_barriers(f, [poly])
    assert not g.passable[m].any() and (g.passable[~m] == f.passable[~m]).all()
    assert np.array_equal(g.z_filled, f.z_filled)  # the ground is the same


@pytest.mark.parametrize("case,text", [
    ("notjson", "not GeoJSON"),
    ("notgeojson", "not GeoJSON"),
    ("point", "is a Point; a barrier must be one of"),
    ("outside", "lies outside the raster"),
    ("start", "--start"),
])
def test_bad_barrier_files_are_one_line_exit_2_and_nothing_written(demo, tmp_path, case, text):
    f, pts = demo
    ax, ay = pts["A"]
    p = tmp_path / "b.geojson"
    if case == "notjson":
        p.write_text("this is no json {")
    elif case == "notgeojson":
        p.write_text(json.dumps([1, 2, 3]))
    elif case == "point":
        p.write_text(json.dumps(_fc({"type": "Point", "coordinates": _lonlat(f, [ax], [ay])[0]})))
    elif case == "outside":
        p.write_text(json.dumps(_fc({"type": "LineString", "coordinates": [[10.0, 50.0], [10.1, 50.1]]})))
    else:  # a barrier through the start
        p.write_text(json.dumps(_fc({"type": "LineString", "coordinates": _lonlat(f, [ax - 200, ax + 200], [ay, ay])})))
    out = tmp_path / "r.geojson"
    r = run_cli("plan", "--demo", f"--start={ax:.3f},{ay:.3f}", "--goal", "B", "--barriers", p, "--out", out)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith(("nanobind", " - ", "See"))]
    assert r.returncode == 2 and len(lines) == 1 and text in lines[0], r.stderr
    assert sorted(x.name for x in tmp_path.iterdir()) == ["b.geojson"]


def test_tour_and_bench_take_barriers(demo, tmp_path):
    """A ring of fence round target C: the tour has legs it cannot drive (exit 3, naming C);
    bench reads the same flag (a file that is not GeoJSON: exit 2)."""
    f, pts = demo
    cx, cy = pts["C"]
    ring = [(cx + 400 * math.cos(a), cy + 400 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 33)]
    rp = tmp_path / "ring.geojson"
    rp.write_text(json.dumps(_fc({"type": "LineString", "coordinates": _lonlat(f, *zip(*ring))})))
    r = run_cli("tour", "--demo", "--targets", "A,C,E", "--barriers", rp, "--no-refine")
    assert r.returncode == 3 and "C" in r.stderr, r.stderr
    assert run_cli("tour", "--demo", "--targets", "A,C,E", "--no-refine").returncode == 0
    bad = tmp_path / "bad.geojson"
    bad.write_text('{"type": "FeatureCollection"}')
    r = run_cli("bench", "--demo", "--start", "A", "--goal", "B", "--planners", "EnergyAStar", "--runs", "1",
                "--barriers", bad)
    assert r.returncode == 2 and "not GeoJSON" in r.stderr, r.stderr


def test_a_campaign_fields_barriers(tmp_path):
    """``barriers = FILE`` in a campaign's field: its tasks' fields have the cells burnt in,
    the file is one of the campaign's inputs; a missing file names the key."""
    from ompl_field.barriers import barrier_mask
    from ompl_field.benchmark.campaign import CampaignConfigError, load_config
    from ompl_field.benchmark.campaign.task import load_field

    f = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
    f.to_geotiffs(tmp_path / "dem.tif", tmp_path / "lc.tif")
    cells = np.argwhere(f.passable)
    s, g = f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1])
    x0, _, x1, _ = f.bounds
    ym = (f.bounds[1] + f.bounds[3]) / 2
    line = {"type": "LineString", "coordinates": _lonlat(f, [x0 + 30, x1 - 100], [ym, ym])}
    (tmp_path / "b.geojson").write_text(json.dumps(_fc(line)))
    text = ("seed = 1\nruns = 1\ntime_limits = [0.5]\nplanners = [\"EnergyAStar\"]\n"
            "[fields.syn]\ndem = \"dem.tif\"\nlandcover = \"lc.tif\"\nbarriers = \"b.geojson\"\n\n"
            f"[problems.d]\nfield = \"syn\"\nstart = [{s[0]}, {s[1]}]\ngoal = [{g[0]}, {g[1]}]\n")
    (tmp_path / "c.toml").write_text(text)
    cfg = load_config(tmp_path / "c.toml")
    spec = cfg.tasks()[0]
    burnt = load_field(spec["field"])
    mask = barrier_mask(f, [line])
    assert mask.any() and not burnt.passable[mask].any()
    assert str((tmp_path / "b.geojson").resolve()) in cfg.inputs
    (tmp_path / "c.toml").write_text(text.replace("b.geojson", "missing.geojson"))
    with pytest.raises(CampaignConfigError, match="barriers"):
        load_config(tmp_path / "c.toml")
