"""Via points (issue 30): legs joined in order, the turn at a via point within the
vehicle's turning model."""

import json
import math

import numpy as np
import pytest

import ompl_field as of
from ompl_field.route import Route
from ompl_field.search import field_search
from ompl_field.via import plan_via

from conftest import run_cli


def _naive(f, pts):
    """The legs planned each on its own (free first move) and joined."""
    ph = of.Physics(f, of.vehicle("medium"))
    cells = [f.world_to_cell(*p) for p in pts]
    rr, cc = [], []
    for i in range(len(cells) - 1):
        r, c, _ = field_search(ph, cells[i], [cells[i + 1]]).paths[0]
        rr += list(r[0 if i == 0 else 1:])
        cc += list(c[0 if i == 0 else 1:])
    xs, ys = f.cell_to_world(np.array(rr), np.array(cc))
    return Route.from_points(ph, xs, ys)


@pytest.mark.parametrize("cell_size,n", [(30.0, 20), (2.0, 24)])  # the ring rule; the bend primitives
def test_a_hairpin_through_a_via_point_turns_as_the_vehicle_can(cell_size, n):
    """Out to a via point and back: the legs joined as planned alone reverse at the via
    point (a turn the vehicle cannot make); plan_via's second leg leaves it in a heading
    the turning model allows after the arrival, so the whole route has no turn violation.
    The route passes through the via point's cell centre and costs its legs' sum."""
    f = of.datasets.synthetic_field(n, n, cell_size=cell_size, seed=5, relief_m=2.0 * cell_size / 30.0)
    ph = of.Physics(f, of.vehicle("medium"))
    a = tuple(float(v) for v in f.cell_to_world(n // 2, 2))
    v = tuple(float(v) for v in f.cell_to_world(n // 2, n - 3))
    b = tuple(float(v) for v in f.cell_to_world(n // 2 + 1, 2))
    if cell_size >= 6:  # (on the primitives the first leg may itself arrive from a loop)
        assert _naive(f, [a, v, b]).turn_violations > 0
    r = plan_via(f, "medium", [a, v, b])
    assert r.turn_violations == 0 and r.slope_violations == 0
    assert any(math.isclose(x, v[0]) and math.isclose(y, v[1]) for x, y in zip(r.xs, r.ys))
    legs = r.extra["legs_energy_j"]
    assert math.isclose(r.energy_j, sum(legs), rel_tol=1e-9)
    c = [f.world_to_cell(*p) for p in (a, v, b)]
    assert math.isclose(legs[0], field_search(ph, c[0], [c[1]]).costs[0], rel_tol=1e-12)
    assert legs[1] >= field_search(ph, c[1], [c[2]]).costs[0] * (1 - 1e-12)  # a constrained departure
    if cell_size < 6:
        assert r.tightest_turn_m >= of.vehicle("medium").min_turning_radius_m - 1e-9


def test_plan_via_on_the_command_line(tmp_path):
    out = tmp_path / "v.geojson"
    r = run_cli("plan", "--demo", "--start", "A", "--goal", "B", "--via", "C", "--via", "D", "--out", out, "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert len(d["via"]) == 2 and len(d["legs_energy_j"]) == 3 and d["turn_violations"] == 0
    assert math.isclose(d["energy_j"], sum(d["legs_energy_j"]), rel_tol=1e-9)
    f = of.datasets.demo_field(90.0)
    pts = of.datasets.demo_points(f)
    from rasterio.warp import transform

    lon, lat = zip(*[p[:2] for p in json.loads(out.read_text())["features"][0]["geometry"]["coordinates"]])
    xs, ys = transform("EPSG:4326", f.crs, list(lon), list(lat))
    for name in "CD":
        assert min(math.hypot(x - pts[name][0], y - pts[name][1]) for x, y in zip(xs, ys)) < 1.0
    bad = run_cli("plan", "--demo", "--start", "A", "--goal", "B", "--via", "C", "--planner", "paper-astar",
                  "--out", tmp_path / "w.geojson")
    assert bad.returncode == 2 and "--via" in bad.stderr and not (tmp_path / "w.geojson").exists()
    bad = run_cli("plan", "--demo", "--start", "A", "--goal", "B", "--via", "nowhere")
    assert bad.returncode == 2 and "--via" in bad.stderr


def test_a_hairpin_under_the_run_counters_keeps_its_bends_apart():
    """At 6 m (the run counters bind for the medium vehicle) the leg after a via point
    goes on from the labelled move the route arrived in: the whole route has no turn
    violation (the ring rule and the fillet between bends, counted by Route), where the
    legs planned alone and joined reverse at the via point."""
    from ompl_field.search_sources import turning_moves

    n = 30
    f = of.datasets.synthetic_field(n, n, cell_size=6.0, seed=5, relief_m=0.4)
    ph = of.Physics(f, of.vehicle("medium"))
    assert turning_moves(ph, 8, True, None, 6.0).labels is not None
    a = tuple(float(v) for v in f.cell_to_world(n // 2, 2))
    v = tuple(float(v) for v in f.cell_to_world(n // 2, n - 3))
    b = tuple(float(v) for v in f.cell_to_world(n // 2 + 1, 2))
    assert _naive(f, [a, v, b]).turn_violations > 0
    r = plan_via(f, "medium", [a, v, b])
    assert r.turn_violations == 0 and r.slope_violations == 0
    assert any(math.isclose(x, v[0]) and math.isclose(y, v[1]) for x, y in zip(r.xs, r.ys))
    assert math.isclose(r.energy_j, sum(r.extra["legs_energy_j"]), rel_tol=1e-9)
