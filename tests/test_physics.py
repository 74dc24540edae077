"""One physics: hand-computed segment energies agree across physics, lattice and objective."""

import math

import numpy as np
import pytest

import ompl_field as of
from ompl_field.physics import DC, DR, Physics, v_theta

S = 10.0
M = 1000.0
G = 9.80665


def plane_field(gx=0.0, gy=0.0, lc=2, rows=5, cols=5, edit=None):
    """z = 100 + gx * x + gy * y on a 5x5 grid of 10 m cells (x east, y north)."""
    r, c = np.mgrid[0:rows, 0:cols]
    x = (c + 0.5) * S
    y = (rows - r - 0.5) * S
    z = 100.0 + gx * x + gy * y
    land = np.full((rows, cols), lc)
    if edit:
        edit(z, land)
    return of.FieldModel.from_arrays(z, land, S)


def veh(cross=30.0):
    return of.Vehicle("test", 45.0, 50.0, cross, 0.0, 0.0, 1.0, M)


def three_ways(field, vehicle, r, c, k):
    """Energy of the lattice move (r, c) -> k from physics, lattice arrays and motionCost."""
    ph = Physics(field, vehicle)
    x0, y0 = field.cell_to_world(r, c)
    x1, y1 = field.cell_to_world(r + DR[k], c + DC[k])
    e_phys = ph.cost([x0, x1], [y0, y1], "energy")
    e_lat = ph.lattice("energy").cost[k, r, c]
    ss = of.make_setup(field, vehicle, (float(x0), float(y0)), (float(x1), float(y1)))
    obj = ss.getOptimizationObjective()
    si = ss.getSpaceInformation()
    a, b = si.allocState(), si.allocState()
    a.setX(float(x0)); a.setY(float(y0)); a.setYaw(0.0)
    b.setX(float(x1)); b.setY(float(y1)); b.setYaw(0.0)
    e_obj = obj.motionCost(a, b).value()
    return e_phys, e_lat, e_obj, ss


# (gx, gy, heading, hand-computed energy / (m g), vehicle cross limit), one row per case
CASES = [
    (0.1, 0.0, 0, 0.4 * 10 + 1.0, 30),  # climb east 1 m over 10 m on soil, no cross slope: V = 1
    (0.1, 0.0, 4, 0.4 * 10 - 1.0, 30),  # descend west: 4 - 1 = 3
    (0.5, 0.0, 4, 0.0, 30),  # steep descent: 0.4*10 - 5 < 0 is clamped to 0
    (0.0, math.tan(math.radians(10)), 0, 1 * 4.0, 30),  # cross slope 10 deg: V = 1
    (0.0, math.tan(math.radians(20)), 0, 2 * 4.0, 30),  # cross slope 20 deg: V = 2
    (0.0, math.tan(math.radians(35)), 0, 3 * 4.0, 45),  # cross slope 35 deg: V = 3 (vehicle allows 45)
    (0.1, 0.0, 1, 0.4 * 10 * math.sqrt(2) + 1.0, 30),  # diagonal NE on the east slope, cross 4.04 deg
]


@pytest.mark.parametrize("gx,gy,k,expected,cross", CASES)
def test_segment_energy_hand_computed_and_identical(gx, gy, k, expected, cross):
    f = plane_field(gx, gy)
    e_phys, e_lat, e_obj, _ = three_ways(f, veh(cross), 2, 2, k)
    assert e_phys == pytest.approx(expected * M * G, rel=1e-9, abs=1e-9)
    assert e_lat == pytest.approx(e_phys, rel=1e-9, abs=1e-9)
    assert e_obj == pytest.approx(e_phys, rel=1e-9, abs=1e-9)


def test_cross_slope_at_30_is_impassable_for_paper_vehicles():
    f = plane_field(0.0, math.tan(math.radians(31)))
    ph = Physics(f, of.vehicle("medium"))
    assert np.isinf(ph.lattice("energy").cost[0, 2, 2])
    assert not ph.segment_valid(*[np.array(v) for v in zip(f.cell_to_world(2, 2), f.cell_to_world(2, 3))])


def test_v_theta_bands():
    assert list(v_theta([0, 14.99, 15, 29.99, 30, 45])) == [1, 1, 2, 2, 3, 3]


def test_water_and_nodata_cells_block():
    def edit(z, land):
        land[2, 3] = 6  # water east of the centre
        z[1, 2] = np.nan  # nodata north of the centre

    f = plane_field(0.01, 0.0, edit=edit)
    ph = Physics(f, of.vehicle("medium"))
    lat = ph.lattice("energy").cost
    assert np.isinf(lat[0, 2, 2]) and np.isinf(lat[2, 2, 2])  # into water, into nodata
    assert np.isfinite(lat[6, 2, 2])  # south is fine
    assert not f.passable[2, 3] and not f.passable[1, 2]
    x0, y0 = f.cell_to_world(2, 2)
    x1, y1 = f.cell_to_world(2, 3)
    assert not ph.segment_valid([x0, x1], [y0, y1])


def test_ascent_limit_of_large_vehicle():
    f = plane_field(math.tan(math.radians(27)), 0.0)  # 27 deg climb east: medium yes, large no
    assert np.isfinite(Physics(f, of.vehicle("medium")).lattice("energy").cost[0, 2, 2])
    assert np.isinf(Physics(f, of.vehicle("large")).lattice("energy").cost[0, 2, 2])
    assert np.isfinite(Physics(f, of.vehicle("large")).lattice("energy").cost[4, 2, 2])  # 27 deg descent < 30


def test_long_segment_is_sum_of_lattice_moves():
    f = plane_field(0.03, 0.01, rows=7, cols=7)
    ph = Physics(f, of.vehicle("medium"))
    x0, y0 = f.cell_to_world(3, 0)
    x1, y1 = f.cell_to_world(3, 6)
    lat = ph.lattice("energy").cost
    assert ph.cost([x0, x1], [y0, y1]) == pytest.approx(sum(lat[0, 3, c] for c in range(6)), rel=1e-9)


def test_mass_scales_energy_not_route():
    f = plane_field(0.05, 0.02)
    a = Physics(f, veh()).lattice("energy").cost
    b = Physics(f, veh().with_mass(2 * M)).lattice("energy").cost
    fin = np.isfinite(a)
    assert np.allclose(b[fin], 2 * a[fin])


@pytest.mark.parametrize("gx,gy,k", [(0.1, 0.0, 0), (0.5, 0.0, 4), (0.0, math.tan(math.radians(20)), 0),
                                     (0.1, 0.0, 1)])
def test_energy_no_terrain_is_planar_friction_work(gx, gy, k):
    # Fig. 9b: landcover without the terrain factor is mu m g d whatever the slope: no
    # climbing term, no clamp, no cross-slope factor (soil, mu = 0.4)
    f = plane_field(gx, gy)
    v = veh(45)
    ph = Physics(f, v)
    x0, y0 = f.cell_to_world(2, 2)
    x1, y1 = f.cell_to_world(2 + DR[k], 2 + DC[k])
    d = S * (math.sqrt(2) if k % 2 else 1.0)
    want = 0.4 * d * M * G
    assert ph.cost([x0, x1], [y0, y1], "energy-no-terrain") == pytest.approx(want, rel=1e-12)
    assert ph.lattice("energy-no-terrain").cost[k, 2, 2] == pytest.approx(want, rel=1e-12)
    ss = of.make_setup(f, v, (float(x0), float(y0)), (float(x1), float(y1)), objective="energy-no-terrain")
    si = ss.getSpaceInformation()
    a, b = si.allocState(), si.allocState()
    a.setX(float(x0)); a.setY(float(y0)); a.setYaw(0.0)
    b.setX(float(x1)); b.setY(float(y1)); b.setYaw(0.0)
    obj = ss.getOptimizationObjective()
    assert obj.motionCost(a, b).value() == pytest.approx(want, rel=1e-12)
    assert obj.motionCostHeuristic(a, b).value() <= want * (1 + 1e-12)  # admissible


def test_vectorised_states_ok_equals_state_ok():
    f = of.datasets.synthetic_field(30, 30, cell_size=30.0, seed=4, relief_m=150.0)
    ph = Physics(f, of.vehicle("large"))
    rng = np.random.default_rng(0)
    left, bottom, right, top = f.bounds
    xs = rng.uniform(left - 50, right + 50, 3000)
    ys = rng.uniform(bottom - 50, top + 50, 3000)
    yaws = rng.uniform(-math.pi, math.pi, 3000)
    # points on the raster's edges and cell boundaries (state_ok has a one-point path of its own)
    xs[:40], ys[40:80], xs[80:120], ys[120:160] = left, top, right, bottom
    xs[160:200] = left + f.cell_size * rng.integers(0, f.shape[1], 40)
    ys[200:240] = top - f.cell_size * rng.integers(0, f.shape[0], 40)
    want = np.array([ph.state_ok(x, y, w) for x, y, w in zip(xs, ys, yaws)])
    assert 0.2 < want.mean() < 0.95  # both outcomes are well represented
    assert np.array_equal(ph.states_ok(xs, ys, yaws), want)
    assert not ph.state_ok(math.nan, ys[0], 0.0) and not ph.state_ok(xs[500], math.inf, 0.0)
    # and both follow the rule as stated: inside, passable, slope along the yaw and
    # across it within the large vehicle's limits (25 / 30 / < 30 degrees)
    gx, gy = f.gradient
    col = np.floor((xs - left) / f.cell_size).astype(int)
    row = np.floor((top - ys) / f.cell_size).astype(int)
    inside = (col >= 0) & (col < f.shape[1]) & (row >= 0) & (row < f.shape[0])
    r, c = np.clip(row, 0, f.shape[0] - 1), np.clip(col, 0, f.shape[1] - 1)
    along = gx[r, c] * np.cos(yaws) + gy[r, c] * np.sin(yaws)
    cross = np.degrees(np.arctan(np.abs(gy[r, c] * np.cos(yaws) - gx[r, c] * np.sin(yaws))))
    rule = (inside & f.passable[r, c] & (along <= math.tan(math.radians(25.0)) + 1e-12)
            & (-along <= math.tan(math.radians(30.0)) + 1e-12) & (cross < 30.0))
    assert np.mean(rule == want) > 0.999


def test_pieces_valid_is_the_pieces_validity():
    f = of.datasets.synthetic_field(30, 30, cell_size=30.0, seed=4, relief_m=150.0)
    ph = Physics(f, of.vehicle("large"))
    rng = np.random.default_rng(1)
    left, bottom, right, top = f.bounds
    for _ in range(200):
        xs = rng.uniform(left - 30, right + 30, 2)
        ys = rng.uniform(bottom - 30, top + 30, 2)
        xs, ys = ph.subdivide(xs, ys)
        assert np.array_equal(ph.pieces_valid(xs, ys), ph.pieces(xs, ys).valid)


@pytest.mark.parametrize("cell", [1.0, 30.0])
def test_compiled_segment_is_cost_and_validity_of_the_subdivided_motion(cell):
    # Physics.segment (what a sampler's straight motions cost and whether they are valid)
    # against the numpy path it stands for: cost(subdivide=True) under every objective,
    # and faults == 0 exactly when every piece is valid and every later vertex a stance
    f = of.datasets.synthetic_field(30, 30, cell_size=cell, seed=4, relief_m=5.0 * cell)
    left, bottom, right, top = f.bounds
    rng = np.random.default_rng(int(cell))
    seen = set()
    for vname in ("medium", "large"):
        ph = Physics(f, of.vehicle(vname))
        for kind in of.OBJECTIVES:
            for _ in range(150):
                x0, x1 = rng.uniform(left - 2 * cell, right + 2 * cell, 2)
                y0, y1 = rng.uniform(bottom - 2 * cell, top + 2 * cell, 2)
                if rng.random() < 0.2:  # along a lattice heading from a cell centre
                    x0, y0 = f.cell_to_world(int(rng.integers(0, 30)), int(rng.integers(0, 30)))
                    k = int(rng.integers(0, 8))
                    x1, y1 = x0 + cell * DC[k] * 3, y0 - cell * DR[k] * 3
                cost, faults = ph.segment(x0, y0, x1, y1, kind)
                xs, ys = ph.subdivide(np.array([x0, x1]), np.array([y0, y1]))
                want = ph.cost(xs, ys, kind, subdivide=False)
                assert cost == pytest.approx(want, rel=1e-12, abs=1e-9) or (math.isinf(cost) and math.isinf(want))
                yaw = math.atan2(y1 - y0, x1 - x0)
                ok = bool(ph.pieces_valid(xs, ys).all()) and bool(ph.states_ok(xs[1:], ys[1:],
                                                                               np.full(len(xs) - 1, yaw)).all())
                assert (faults == 0) == ok, (vname, kind, x0, y0, x1, y1)
                seen.add(ok)
    assert seen == {True, False}


def test_rise_is_the_difference_of_elevation_at():
    # the compiled one-pair path (a sampler's cost-to-go bound) against the vectorised
    # elevations: inside, at the edges and outside (clamped), at cell centres, bit for bit
    f = of.datasets.synthetic_field(30, 40, cell_size=30.0, seed=4, relief_m=150.0)
    ph = Physics(f, of.vehicle("medium"))
    left, bottom, right, top = f.bounds
    rng = np.random.default_rng(5)
    xs = rng.uniform(left - 100, right + 100, 2000)
    ys = rng.uniform(bottom - 100, top + 100, 2000)
    xs[:40], ys[:40] = f.cell_to_world(rng.integers(0, 30, 40), rng.integers(0, 40, 40))
    xs[40:60], ys[60:80] = left, top
    z = f.elevation_at(xs, ys)
    got = np.array([ph.rise(xs[i], ys[i], xs[i + 1], ys[i + 1]) for i in range(len(xs) - 1)])
    assert np.array_equal(got, z[1:] - z[:-1])
    r, c = f.world_to_cell(xs[0], ys[0])
    assert z[0] == float(f.z_filled[r, c])  # exact at a centre


def test_a_physics_subclass_keeps_its_own_segment_physics():
    class Steeper(Physics):  # a stance rule of its own: the compiled segment would not know it
        def _state_ok_cells(self, row, col, ux, uy):
            return np.zeros(np.shape(row), dtype=bool)

    f = plane_field()
    assert Steeper(f, veh()).segment(5.0, 5.0, 25.0, 5.0) is None
    assert Physics(f, veh()).segment(5.0, 5.0, 25.0, 5.0) is not None


def test_lattice_is_shared_by_content_and_bounded(monkeypatch):
    import pickle

    import ompl_field.physics as P

    f = of.datasets.synthetic_field(20, 20, cell_size=30.0, seed=8)
    twin = pickle.loads(pickle.dumps(f))  # what a worker process receives
    v = of.vehicle("medium")
    a = Physics(f, v).lattice("energy")
    assert Physics(twin, v).lattice("energy") is a
    heavier = of.vehicle("medium", mass_kg=3000.0)
    b = Physics(f, heavier).lattice("energy")
    assert b is not a and np.allclose(b.cost[np.isfinite(b.cost)], a.cost[np.isfinite(a.cost)] * 3000 / 2200)
    other = of.datasets.synthetic_field(20, 20, cell_size=30.0, seed=9)
    assert Physics(other, v).lattice("energy") is not a
    with pytest.raises(ValueError):
        a.cost[0, 0, 0] = 1.0  # shared arrays are read-only
    monkeypatch.setattr(P, "LATTICE_CACHE_BYTES", a.cost.nbytes)  # room for one
    Physics(f, v).lattice("planar")
    assert P.lattice_cache_info().lattices == 1
