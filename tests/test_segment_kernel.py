"""The compiled physics of a long lattice move equals the continuous segment physics (issue 12)."""

import math

import numpy as np
import pytest

import ompl_field as of
from ompl_field import lattice as L
from ompl_field.physics import move_cost_grid, physics_move_costs
from ompl_field.objective_kinds import OBJECTIVES
from ompl_field.physics import Physics


def _fields():
    yield "demo", of.datasets.demo_field()
    for seed, cell in ((0, 30.0), (1, 6.0), (2, 90.0)):
        yield f"synthetic{seed}", of.datasets.synthetic_field(40, 48, cell_size=cell, seed=seed, relief_m=400.0)


FIELDS = dict(_fields())


def _expected_valid(ph, r, c, dr, dc, constraints):
    """The segment physics' validity of the move plus every crossed cell: passable, and
    with constraints a valid stance facing the move in each one after the first."""
    f = ph.field
    x, y = f.cell_to_world(np.array([r, r + dr]), np.array([c, c + dc]))
    pieces = ph.pieces(*ph.subdivide(x, y))
    ok = bool(pieces.passable.all()) and (not constraints or bool(pieces.slope_ok.all()))
    cells = np.array([(r + a, c + b) for a, b in L.crossed_cells(dr, dc)])
    ok &= bool(f.passable[cells[:, 0], cells[:, 1]].all())
    if constraints:
        cx, cy = f.cell_to_world(cells[1:, 0], cells[1:, 1])
        ok &= bool(ph.states_ok(cx, cy, np.full(len(cx), math.atan2(-dr, dc))).all())
    return ok, x, y


@pytest.mark.parametrize("name", list(FIELDS))
@pytest.mark.parametrize("vehicle", ["medium", "large"])
def test_the_eight_lattice_moves_are_the_lattice_bit_for_bit(name, vehicle):
    ph = Physics(FIELDS[name], of.vehicle(vehicle))
    for kind in OBJECTIVES:
        for constraints in (True, False):
            want = ph.lattice(kind, constraints, cache=False).cost
            assert np.array_equal(move_cost_grid(ph, 8, kind, constraints), want), (kind, constraints)
    # the paper moves of the larger sets are the same moves
    want = ph.lattice("energy").cost
    for n in (16, 32):
        p = L.paper_indices(n)
        rows, cols = ph.field.shape
        m, r, c = np.meshgrid(p, np.arange(rows), np.arange(cols), indexing="ij")
        assert np.array_equal(physics_move_costs(ph, r, c, m, n), want)


@pytest.mark.parametrize("name", list(FIELDS))
@pytest.mark.parametrize("n", [16, 32])
def test_long_moves_are_the_segment_physics(name, n):
    f = FIELDS[name]
    rng = np.random.default_rng(12)
    tab = L.move_table(n)
    rows, cols = f.shape
    cells = rng.integers(0, [rows, cols], size=(24, 2))
    r = np.repeat(cells[:, 0], n)
    c = np.repeat(cells[:, 1], n)
    m = np.tile(np.arange(n), len(cells))
    dr, dc = tab.dr[m], tab.dc[m]
    inside = (r + dr >= 0) & (r + dr < rows) & (c + dc >= 0) & (c + dc < cols)
    valid_seen = 0
    worst = 0.0
    for vehicle in ("medium", "large"):
        ph = Physics(f, of.vehicle(vehicle))
        for constraints in (True, False):
            costs = {kind: physics_move_costs(ph, r, c, m, n, kind, constraints) for kind in OBJECTIVES}
            assert np.isinf(costs["energy"][~inside]).all()
            for i in np.flatnonzero(inside):
                ok, x, y = _expected_valid(ph, r[i], c[i], int(dr[i]), int(dc[i]), constraints)
                for kind, got in costs.items():
                    assert np.isfinite(got[i]) == ok, (vehicle, kind, constraints, r[i], c[i], m[i])
                    if ok and constraints:  # the costs do not depend on the constraints
                        want = ph.cost(x, y, kind, subdivide=True)
                        assert got[i] == pytest.approx(want, rel=1e-9, abs=1e-9)
                        if want > 0:
                            worst = max(worst, abs(got[i] - want) / want)
                valid_seen += ok
    assert valid_seen > inside.sum()  # most of each field is passable and gentle enough
    assert worst < 1e-9


def test_a_valid_long_move_passes_the_motion_validators_checks():
    # the motion validator checks the pieces and the stance at every vertex after the
    # first; a move the kernel allows passes those checks
    f = FIELDS["demo"]
    ph = Physics(f, of.vehicle("medium"))
    rows, cols = f.shape
    rng = np.random.default_rng(3)
    for n in (16, 32):
        tab = L.move_table(n)
        r = rng.integers(3, rows - 3, 400)
        c = rng.integers(3, cols - 3, 400)
        m = rng.integers(0, n, 400)
        got = physics_move_costs(ph, r, c, m, n)
        for i in np.flatnonzero(np.isfinite(got)):
            x, y = f.cell_to_world(np.array([r[i], r[i] + tab.dr[m[i]]]), np.array([c[i], c[i] + tab.dc[m[i]]]))
            xs, ys = ph.subdivide(x, y)
            yaw = math.atan2(y[1] - y[0], x[1] - x[0])
            assert ph.segment_valid(x, y)
            assert ph.states_ok(xs[1:], ys[1:], np.full(len(xs) - 1, yaw)).all()


def _flat(lc):
    lc = np.asarray(lc)
    z = np.full(lc.shape, 100.0)
    return of.FieldModel.from_arrays(z, lc, cell_size=10.0, friction={1: 0.4, 7: None})


@pytest.mark.parametrize("dr,dc,water", [
    (-2, 3, (0, 1)), (-2, 3, (-2, 2)),   # crossed, but no piece end point lies in it
    (-1, 2, (0, 1)), (-1, 2, (-1, 1)),   # a knight move's middle cells: one holds its midpoint
    (2, -3, (2, -2)), (1, 2, (1, 1)),
])
def test_no_cutting_through_water(dr, dc, water):
    lc = np.ones((7, 9), dtype=np.int64)
    r, c = 3, 4
    lc[r + water[0], c + water[1]] = 7
    f = _flat(lc)
    ph = Physics(f, of.vehicle("medium"))
    n = 32 if max(abs(dr), abs(dc)) == 3 else 16
    tab = L.move_table(n)
    m = next(i for i in range(n) if (tab.dr[i], tab.dc[i]) == (dr, dc))
    assert np.isinf(physics_move_costs(ph, r, c, m, n))
    assert np.isinf(physics_move_costs(ph, r, c, m, n, constraints=False))
    if max(abs(dr), abs(dc)) == 3:  # no piece end point in the water: the pieces alone would cut through
        x, y = f.cell_to_world(np.array([r, r + dr]), np.array([c, c + dc]))
        assert ph.segment_valid(x, y)
    # without the water cell the move costs the flat segment's friction work
    ph_dry = Physics(_flat(np.ones((7, 9), dtype=np.int64)), of.vehicle("medium"))
    want = ph_dry.weight * 0.4 * 10.0 * math.hypot(dr, dc)
    assert physics_move_costs(ph_dry, r, c, m, n) == pytest.approx(want, rel=1e-12)


def test_no_cutting_through_a_too_steep_cell():
    # a flat field with one raised cell, (6, 6), that steepens Horn's gradient only in the
    # cells around it: of the cells the (-2, 3) move from (5, 4) crosses, only (5, 5),
    # which holds no piece end point. The segment physics and the motion validator's
    # stances (at the piece end points) accept the move; the kernel refuses it
    rows, cols = 9, 11
    z = np.full((rows, cols), 100.0)
    z[6, 6] = 160.0
    f = of.FieldModel.from_arrays(z, np.ones((rows, cols), dtype=np.int64), cell_size=10.0, friction={1: 0.4})
    ph = Physics(f, of.vehicle("large"))
    r, c = 5, 4
    x, y = f.cell_to_world(np.array([r, r - 2]), np.array([c, c + 3]))
    xs, ys = ph.subdivide(x, y)
    assert ph.segment_valid(x, y)
    assert ph.states_ok(xs[1:], ys[1:], np.full(len(xs) - 1, math.atan2(2.0, 3.0))).all()
    cx, cy = f.cell_to_world(np.array([5]), np.array([5]))
    assert not ph.states_ok(cx, cy, np.array([math.atan2(2.0, 3.0)]))[0]
    tab = L.move_table(32)
    m = next(i for i in range(32) if (tab.dr[i], tab.dc[i]) == (-2, 3))
    assert np.isinf(physics_move_costs(ph, r, c, m, 32))
    assert physics_move_costs(ph, r, c, m, 32, constraints=False) == pytest.approx(ph.cost(x, y), rel=1e-12)


def test_bad_move_index():
    ph = Physics(FIELDS["demo"], of.vehicle("medium"))
    with pytest.raises(ValueError, match="0..15"):
        physics_move_costs(ph, 0, 0, 16, 16)


def test_a_class_index_layout_gives_the_same_costs():
    # the lean field's layout (uint8 class index, friction and passability by lookup)
    # and per-cell arrays (dense_layout) feed the same kernel to the same numbers
    from ompl_field._segment_kernel import dense_layout, move_costs

    f = FIELDS["synthetic0"]
    ph = Physics(f, of.vehicle("medium"))
    key = np.where(f.passable, f.friction, -1.0)
    vals, inv = np.unique(key, return_inverse=True)
    ci = inv.reshape(f.shape).astype(np.uint8)
    mu_lut = np.where(vals >= 0, vals, ph.uniform_mu)
    pass_lut = vals >= 0
    rows, cols = f.shape
    tab = L.move_table(32)
    m, r, c = (a.reshape(-1) for a in np.meshgrid(np.arange(32), np.arange(rows), np.arange(cols), indexing="ij"))
    left, _, _, top = f.bounds
    uniform, terrain, mc = ph._objective_codes("energy")
    outs = []
    for layout in ((ci, mu_lut, pass_lut), dense_layout(f.friction, f.passable, ph.uniform_mu)):
        out = np.empty(len(m))
        move_costs(f.z_filled, *layout, r, c, m, tab.dr, tab.dc, tab.ux, tab.uy, tab.step, tab.pieces, tab.cross,
                   tab.n_cross, f.cell_size, left, top, ph.weight, ph.uniform_mu, ph.tan_asc, ph.tan_desc,
                   ph.tan_cross, float(ph.max_cross), uniform, terrain, mc, True, out)
        outs.append(out)
    assert np.array_equal(outs[0], outs[1])
    assert np.array_equal(outs[1], physics_move_costs(ph, r, c, m, 32))
