"""The ring rule with run counters (ompl_field.run_counters): where two bends the paper's
ring rule allows on successive cells fillet below the vehicle's radius (6 m for every
preset, 30 m for the large class), every route is drivable, optimal over the ring rule's
drivable routes; elsewhere the search is the ring rule's as it was."""

import math

import networkx as nx
import numpy as np
import pytest

import ompl_field as of
from ompl_field import lattice as L
from ompl_field.lattice import DC, DR
from ompl_field.physics import Physics
from ompl_field.search import field_search
from ompl_field.turning import tightest_turn_m, uses_primitives

from conftest import counter_graph, seeded_field as _seeded_field

VEHICLES = list(of.VEHICLES)


# (vehicle, cell): where the counters bind (every preset at 6 m, the large class at 30 m)
@pytest.mark.parametrize("veh,cell", [("medium", 6.0), ("large", 6.0), ("large", 30.0)])
def test_optimal_vs_networkx_counter_graph(veh, cell):
    from ompl_field.fillet import counters_bind

    v = of.vehicle(veh)
    table = v.allowed_turns(cell, 6.0)
    assert counters_bind(table, v.min_turning_radius_m, cell) and not uses_primitives(v.min_turning_radius_m, cell)
    compared = 0
    for seed in range(8):
        f = _seeded_field(seed, 14, cell)
        phys = Physics(f, v)
        cells = np.argwhere(f.passable)
        rng = np.random.default_rng(seed)
        s, g = (tuple(int(x) for x in p) for p in cells[rng.choice(len(cells), 2, replace=False)])
        G = counter_graph(phys, table, s)
        for node in list(G.nodes):
            if node != "S" and node[:2] == g:
                G.add_edge(node, "T", weight=0.0)
        try:
            want = nx.dijkstra_path_length(G, "S", "T")
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            want = math.inf
        for kw in (dict(), dict(relax=False), dict(costs="lattice"), dict(heuristic="none")):
            res = field_search(phys, s, [g], **kw)
            if math.isinf(want):
                assert math.isinf(res.costs[0]), (seed, kw)
                continue
            assert res.costs[0] == pytest.approx(want, rel=1e-9), (seed, kw)
            assert "run_counters" in res.extra
            rows, cols, heads = res.paths[0]
            xs, ys = f.cell_to_world(rows, cols)
            assert phys.cost(xs, ys) == pytest.approx(want, rel=1e-9)
            assert tightest_turn_m(xs, ys) >= v.min_turning_radius_m * (1 - 1e-9), (seed, kw)
            assert L.TurnRule(v, cell).violations(xs, ys) == 0
            assert (np.maximum(np.abs(np.diff(rows)), np.abs(np.diff(cols))) == 1).all()
        compared += not math.isinf(want)
    assert compared >= 3


def _crafted(cell, n=60):
    z = np.zeros((n, n))
    lc = np.full((n, n), 2)
    lc[n // 2, :] = 6
    lc[n // 2, n - 12:n - 9] = 2
    yield "wall-gap", of.FieldModel.from_arrays(z, lc, cell), (8, 8), (n - 8, 8)
    lc = np.full((n, n), 2)
    lc[n // 3, : n - n // 4] = 6
    lc[2 * n // 3, n // 4:] = 6
    yield "hairpin", of.FieldModel.from_arrays(z, lc, cell), (5, 5), (n - 5, n - 5)
    lc = np.full((n, n), 2)
    lc[n // 3, :] = 6
    lc[n // 3, 6:10] = 2
    lc[2 * n // 3, :] = 6
    lc[2 * n // 3, n - 10:n - 6] = 2
    yield "two-gaps", of.FieldModel.from_arrays(z, lc, cell), (5, n // 2), (n - 5, n // 2)


@pytest.mark.parametrize("cell", [6.0, 30.0])
def test_every_preset_route_drivable_on_crafted_fields(cell):
    # before the run counters the ring rule's routes of the large class, the foam fire truck
    # and the antiriot water tank truck turned 90 deg beside a 45 deg bend at 6 m: fillet
    # radius 6.0 m, under their 6.95 m and 6.03 m (README "The turning model at every cell size")
    for name in VEHICLES:
        v = of.vehicle(name)
        rule = L.TurnRule(v, cell, 6.0)
        for what, f, s, g in _crafted(cell):
            phys = Physics(f, v)
            res = field_search(phys, s, [g])
            ring = field_search(phys, s, [g], table=v.allowed_turns(cell, 6.0))  # the ring rule alone
            assert np.isfinite(res.costs[0]), (name, what)
            assert res.costs[0] == pytest.approx(ring.costs[0], rel=1e-12), (name, what)  # (here: no dearer)
            xs, ys = f.cell_to_world(*res.paths[0][:2])
            assert tightest_turn_m(xs, ys) >= v.min_turning_radius_m * (1 - 1e-9), (name, what)
            assert rule.violations(xs, ys) == 0


def test_planner_routes_drivable_at_6m():
    # the planner takes the vehicle's rule (run counters) and its path width
    _, f, s, g = next(_crafted(6.0))  # the wall with a gap
    for name in ("large", "antiriot-water-tank-truck"):
        v = of.vehicle(name)
        ss = of.make_setup(f, v, start=f.cell_to_world(*s), goal=f.cell_to_world(*g))
        ss.setPlanner(of.EnergyAStar(ss.getSpaceInformation()))
        assert ss.solve(60.0).asString() == "Exact solution", name
        route = of.Route.from_setup(ss)
        assert route.turn_violations == 0 and route.tightest_turn_m >= v.min_turning_radius_m * (1 - 1e-9), name


def test_where_counters_do_not_bind_the_lattice_is_the_ring_table():
    from ompl_field.fillet import counters_bind
    from ompl_field.run_counters import counter_lattice, turning_counters

    for name, v in of.VEHICLES.items():
        r = v.min_turning_radius_m
        for cell in (30.0, 90.0):
            table = v.allowed_turns(cell, 6.0)
            binds = counters_bind(table, r, cell)
            assert binds == (cell == 30.0 and name in ("large", "foam-fire-truck")), (name, cell)
            if not binds:
                assert turning_counters(table, r, cell) is None
                lat = counter_lattice(table, r, cell)  # built anyway: one label a heading, the ring table itself
                assert lat.n_moves == 8 and (lat.turn_table == table).all()
        assert counters_bind(v.allowed_turns(6.0, 6.0), r, 6.0), name


def test_counter_lattice_layout():
    from ompl_field.run_counters import counter_lattice

    v = of.vehicle("medium")
    lat = counter_lattice(v.allowed_turns(6.0, 6.0), v.min_turning_radius_m, 6.0)
    nd, half = lat.n_moves, lat.n_moves // 2
    assert nd == 32 and lat.labels == 4
    dr, dc = lat.kernel_moves[:2]
    k = np.arange(nd)
    assert (dr[(k + half) % nd] == -dr).all() and (dc[(k + half) % nd] == -dc).all()  # the kernel's reversal
    assert (lat.heading == k // 4).all()
    # the free label leads everywhere the ring table does; straight on from the run-1 label
    # after a 90 deg corner the medium may not bend 45 deg (7.47 m > 6 m), after 2 cells it may
    t = v.allowed_turns(6.0, 6.0)
    free = lat.next_move[0]
    assert ((free >= 0) == t[0]).all()
    after90 = lat.next_move[0 * 4, 2]  # E then N: the 90 deg corner, one cell of N behind
    assert lat.heading[after90] == 2
    assert lat.next_move[after90, 1] < 0 and lat.next_move[after90, 3] < 0
    two = lat.next_move[after90, 2]
    assert lat.next_move[two, 1] >= 0 and lat.next_move[two, 3] >= 0
    # two 90 deg corners one straight cell apart (10.56 m > 6 m) are refused; two cells apart, kept
    assert lat.from_single((np.zeros(5), np.zeros(5), np.array([0, 0, 2, 0, 0]))) is None
    kept = lat.from_single((np.zeros(5), np.zeros(5), np.array([0, 0, 2, 2, 0])))
    assert kept is not None and (lat.expand(kept)[2] == [0, 0, 2, 2, 0]).all()


def test_turn_violations_count_ring_and_fillet_at_6m():
    # a 90 deg turn between diagonals (the ring rule allows
    # it at 6 m for the large class) beside a 45 deg bend fillets at 6.0 m < 6.95 m
    f = of.FieldModel.from_arrays(np.zeros((12, 12)), np.full((12, 12), 2), 6.0)
    v = of.vehicle("large")
    rule = L.TurnRule(v, 6.0)
    assert rule.counters and rule.fillets and not rule.primitives
    rows = np.array([10, 10, 9, 8, 7, 6])
    cols = np.array([1, 2, 3, 2, 1, 0])  # E, NE, NW, NW, NW: 45 deg then 90 deg, one diagonal apart
    xs, ys = f.cell_to_world(rows, cols)
    assert rule.table[1, 3] and rule.table[0, 1]  # each bend on its own: allowed
    assert tightest_turn_m(xs, ys) == pytest.approx(6.0 * math.sqrt(2) / (1 + math.tan(math.pi / 8)))
    assert rule.violations(xs, ys) == 2
    route = of.Route.from_points(Physics(f, v), xs, ys)
    assert route.turn_violations == 2


def test_kernel_limits_are_checked():
    from ompl_field.labelled_moves import single_step_kernel_moves

    with pytest.raises(ValueError, match="power of two"):
        single_step_kernel_moves(np.repeat(np.arange(8), 3))
    with pytest.raises(ValueError, match="power of two"):
        single_step_kernel_moves(np.repeat(np.arange(8), 8))
    with pytest.raises(ValueError, match="opposite"):
        single_step_kernel_moves(np.array([0, 1, 2, 3, 4, 5, 6, 7] * 2)[np.r_[0:8, 9:16, 8]])


def test_too_many_labels_leave_out_the_widest_bends():
    # at 7 m the Range Rover's 135 deg bends would need 5 labels a heading (64 moves)
    from ompl_field.run_counters import labels_needed, turning_counters

    v = of.vehicle("range-rover")
    table = v.allowed_turns(7.0, 6.0)
    assert labels_needed(table, v.min_turning_radius_m, 7.0) == 8
    lat = turning_counters(table, v.min_turning_radius_m, 7.0)
    assert lat.n_moves <= 32 and lat.info["run_counters"]["dropped_turn_deg"] == [135]


@pytest.mark.parametrize("cell", [30.0, 90.0])
def test_where_counters_do_not_bind_routes_are_the_ring_rules(cell):
    # the demo's legs from A: the same costs and cells as the ring table's own search
    f = of.datasets.demo_field(cell)
    pts = of.datasets.demo_points(f)
    names = sorted(pts)
    cells = [tuple(int(x[0]) for x in f.cells_of(np.array([pts[n][0]]), np.array([pts[n][1]]))[:2]) for n in names]
    for name, v in of.VEHICLES.items():
        phys = Physics(f, v)
        if L.TurnRule(v, f.cell_size).counters:
            continue  # (the large class at 30 m: test_optimal_vs_networkx_counter_graph)
        a = field_search(phys, cells[0], cells[1:])
        b = field_search(phys, cells[0], cells[1:], table=v.allowed_turns(f.cell_size, 6.0))
        assert "run_counters" not in a.extra
        assert np.array_equal(a.costs, b.costs), name
        for pa, pb in zip(a.paths, b.paths):
            assert all(np.array_equal(x, y) for x, y in zip(pa, pb)), name
