"""Cost surfaces (issue 30): exact against networkx's Dijkstra on the explicit (cell,
heading) graph, both directions, several sources, binding turn tables; routes read back
from a surface cost what EnergyAStar's optimum costs."""

import math

import networkx as nx
import numpy as np
import pytest

import ompl_field as of
from ompl_field.lattice import DC, DR
from ompl_field.planner import plan_configs

from conftest import heading_graph, random_field


def _tables():
    gentle = np.zeros((8, 8), dtype=bool)  # straight on or 45 degrees: binds on every field
    for h in range(8):
        for d in (0, 1, 7):
            gentle[h, (h + d) % 8] = True
    return {"gentle": gentle, "straight-or-90": np.array([[(k - h) % 8 in (0, 2, 6) for k in range(8)]
                                                          for h in range(8)])}


def _graph(phys, table):
    """The (cell, heading) states and their moves (no start node): the oracle's graph."""
    G = heading_graph(phys, table, (0, 0))
    G.remove_node("S")
    return G


def _forward(phys, table, sources):
    """min over sources and arrival headings of networkx's Dijkstra from each source."""
    rows, cols = phys.field.shape
    lat = phys.lattice("energy").cost
    G = _graph(phys, table)
    out = np.full((rows, cols), np.inf)
    for r0, c0 in sources:
        H = G.copy()
        ok0 = phys.start_headings((r0, c0))
        for k in range(8):
            if ok0[k] and np.isfinite(lat[k, r0, c0]):
                H.add_edge("S", (r0 + DR[k], c0 + DC[k], k), weight=lat[k, r0, c0])
        d = nx.single_source_dijkstra_path_length(H, "S") if "S" in H else {}
        for node, v in d.items():
            if node != "S":
                out[node[0], node[1]] = min(out[node[0], node[1]], v)
        out[r0, c0] = 0.0
    return out


def _backward(phys, table, sources):
    """From every cell: its first move k (a heading it may stand in), then the graph to any
    state of a source cell; networkx's Dijkstra on the reversed graph from a sink."""
    rows, cols = phys.field.shape
    lat = phys.lattice("energy").cost
    G = _graph(phys, table)
    for r0, c0 in sources:
        for h in range(8):
            G.add_edge((r0, c0, h), "T", weight=0.0)
    d = nx.single_source_dijkstra_path_length(G.reverse(copy=True), "T")
    out = np.full((rows, cols), np.inf)
    for r in range(rows):
        for c in range(cols):
            ok = phys.start_headings((r, c))
            for k in range(8):
                q = (r + DR[k], c + DC[k], k)
                if ok[k] and np.isfinite(lat[k, r, c]) and q in d:
                    out[r, c] = min(out[r, c], lat[k, r, c] + d[q])
    for r0, c0 in sources:
        out[r0, c0] = 0.0
    return out


def _passable_cells(f, n, seed):
    cells = [tuple(map(int, rc)) for rc in np.argwhere(f.passable)]
    rng = np.random.default_rng(seed)
    return [cells[i] for i in rng.choice(len(cells), n, replace=False)]


@pytest.mark.parametrize("seed", [3, 7])
@pytest.mark.parametrize("table", ["gentle", "straight-or-90"])
@pytest.mark.parametrize("to", [False, True])
def test_surfaces_equal_networkx_on_the_heading_graph(seed, table, to):
    f = random_field(seed, n=7, water=0.15)
    phys = of.Physics(f, of.vehicle("medium"))
    t = _tables()[table]
    for n_src in (1, 3):
        srcs = _passable_cells(f, n_src, seed)
        xy = [tuple(float(v) for v in f.cell_to_world(r, c)) for r, c in srcs]
        s = of.cost_surface(f, "medium", xy, to=to, table=t)
        ref = (_backward if to else _forward)(phys, t, srcs)
        assert np.array_equal(np.isfinite(s.energy), np.isfinite(ref))
        fin = np.isfinite(ref)
        np.testing.assert_allclose(s.energy[fin], ref[fin], rtol=1e-12, atol=1e-6)
        # the table binds: without it some cell costs less
        free = of.cost_surface(f, "medium", xy, to=to, table=np.ones((8, 8), dtype=bool))
        assert (free.energy[fin] < s.energy[fin] - 1e-6).any()


@pytest.mark.parametrize("to", [False, True])
def test_up_and_down_differ(to):
    f = random_field(5, n=7, water=0.0)
    a = of.cost_surface(f, "medium", [tuple(map(float, f.cell_to_world(3, 3)))], to=False)
    b = of.cost_surface(f, "medium", [tuple(map(float, f.cell_to_world(3, 3)))], to=True)
    assert not np.allclose(a.energy, b.energy)


@pytest.mark.parametrize("moves", [8, 16])
@pytest.mark.parametrize("to", [False, True])
@pytest.mark.parametrize("turning", [True, False])
def test_route_to_is_energy_astars_optimum(moves, to, turning):
    """Every reached cell's cost is EnergyAStar's lattice optimum between it and the source
    (planned on its own, unrefined), and route_to's route costs it, at 1e-9."""
    f = of.datasets.synthetic_field(14, 14, cell_size=30.0, seed=4, relief_m=60.0)
    src = tuple(float(v) for v in f.cell_to_world(*np.argwhere(f.passable)[0]))
    s = of.cost_surface(f, "medium", [src], to=to, moves=moves, turning=turning)
    cells = np.argwhere(np.isfinite(s.energy))
    rng = np.random.default_rng(0)
    checked = 0
    for r, c in cells[rng.choice(len(cells), 6, replace=False)]:
        xy = tuple(float(v) for v in f.cell_to_world(r, c))
        if xy == src:
            continue
        a, b = (xy, src) if to else (src, xy)
        cfg = dict(objective="energy", heuristic="admissible", turning=turning, moves=moves)
        ref = plan_configs(f, "medium", a, b, [("energy-astar", cfg)])[0][1]
        route = s.route_to(*xy)
        assert math.isclose(s.energy[r, c], ref.energy_j, rel_tol=1e-9)
        assert math.isclose(route.energy_j, ref.energy_j, rel_tol=1e-9)
        assert (route.xs[0], route.ys[0]) == (a if to else src)
        checked += 1
    assert checked >= 5


def _assert_surface_is_energy_astar(f, source, cells, moves=8):
    """From and to the source cell, the medium vehicle's surface at each cell and its
    route_to equal EnergyAStar's optimum (turning on) at 1e-9, and the route drives."""
    src = tuple(float(v) for v in f.cell_to_world(*source))
    for to in (False, True):
        s = of.cost_surface(f, "medium", [src], to=to, moves=moves)
        for r, c in cells:
            xy = tuple(float(v) for v in f.cell_to_world(r, c))
            a, b = (xy, src) if to else (src, xy)
            cfg = dict(objective="energy", turning=True, moves=moves)
            ref = plan_configs(f, "medium", a, b, [("energy-astar", cfg)])[0][1]
            route = s.route_to(*xy)
            assert math.isclose(s.energy[r, c], ref.energy_j, rel_tol=1e-9)
            assert math.isclose(route.energy_j, ref.energy_j, rel_tol=1e-9)
            assert route.turn_violations == 0


@pytest.mark.parametrize("moves", [8, 16, 32])
def test_the_turning_models_bend_primitives_on_fine_cells(moves):
    """At 2 m the search runs on the bend primitives (of the move set's headings): the
    surface still equals EnergyAStar's optimum (forward and to), and the routes keep the
    vehicle's turning radius."""
    f = of.datasets.synthetic_field(16, 16, cell_size=2.0, seed=2, relief_m=3.0)
    _assert_surface_is_energy_astar(f, (8, 8), [(1, 14), (15, 2), (8, 1)], moves)


def test_budget_stops_the_sweep_and_keeps_the_costs_under_it():
    f = of.datasets.synthetic_field(20, 20, cell_size=30.0, seed=1, relief_m=40.0)
    src = tuple(float(v) for v in f.cell_to_world(10, 10))
    full = of.cost_surface(f, "medium", [src])
    b = float(np.nanmax(np.where(np.isfinite(full.energy), full.energy, np.nan))) / 4
    part = of.cost_surface(f, "medium", [src], budget=b)
    assert part.status == "budget" and full.status == "exhausted"
    inside = np.isfinite(full.energy) & (full.energy <= b)
    assert np.array_equal(np.isfinite(part.energy), inside)
    np.testing.assert_array_equal(part.energy[inside], full.energy[inside])
    assert part.expansions < full.expansions


def test_the_run_counters_where_they_bind():
    """At 6 m the medium vehicle's ring table needs the run counters (bends kept far enough
    apart to drive, :mod:`ompl_field.run_counters`): the surface is swept on that lattice
    too, so it equals EnergyAStar's optimum (forward and to) and its routes drive."""
    from ompl_field.search_sources import turning_moves

    f = of.datasets.synthetic_field(16, 16, cell_size=6.0, seed=3, relief_m=4.0)
    phys = of.Physics(f, of.vehicle("medium"))
    assert turning_moves(phys, 8, True, None, 6.0).labels is not None
    _assert_surface_is_energy_astar(f, (8, 8), [(1, 14), (15, 2), (8, 1), (2, 3)])


def test_grid_sweep_equals_networkx_on_the_weight_grid():
    """search_sweep.grid_sweep (benchmark_reach's isotropic sweep) against networkx's Dijkstra
    on the 8-connected grid, a move costing (w_p + w_q) / 2 * length; inf weights impassable;
    the budget keeps exactly the cells under it."""
    from ompl_field.search_sweep import grid_sweep

    rng = np.random.default_rng(1)
    w = rng.uniform(1.0, 10.0, (9, 11))
    w[rng.random(w.shape) < 0.15] = np.inf
    w[4, 5] = 2.0
    G = nx.DiGraph()
    rows, cols = w.shape
    for r in range(rows):
        for c in range(cols):
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    q = (r + dr, c + dc)
                    if (dr or dc) and 0 <= q[0] < rows and 0 <= q[1] < cols and np.isfinite(w[r, c] + w[q]):
                        G.add_edge((r, c), q, weight=0.5 * (w[r, c] + w[q]) * math.hypot(dr, dc) * 3.0)
    d = nx.single_source_dijkstra_path_length(G, (4, 5))
    ref = np.full(w.shape, np.inf)
    for node, v in d.items():
        ref[node] = v
    cost, _ = grid_sweep(w, (4, 5), cell_size=3.0)
    assert np.array_equal(np.isfinite(cost), np.isfinite(ref))
    np.testing.assert_allclose(cost[np.isfinite(ref)], ref[np.isfinite(ref)], rtol=1e-12)
    b = float(np.median(ref[np.isfinite(ref)]))
    part, _ = grid_sweep(w, (4, 5), cell_size=3.0, budget=b)
    assert np.array_equal(np.isfinite(part), np.isfinite(ref) & (ref <= b))


def _weight_grid_dijkstra(w, src, cell_size):
    G = nx.DiGraph()
    rows, cols = w.shape
    for r in range(rows):
        for c in range(cols):
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    q = (r + dr, c + dc)
                    if (dr or dc) and 0 <= q[0] < rows and 0 <= q[1] < cols and np.isfinite(w[r, c] + w[q]):
                        G.add_edge((r, c), q, weight=0.5 * (w[r, c] + w[q]) * math.hypot(dr, dc) * cell_size)
    ref = np.full(w.shape, np.inf)
    for node, v in nx.single_source_dijkstra_path_length(G, src).items():
        ref[node] = v
    return ref


@pytest.mark.parametrize("spread", ["buckets", "heap"])
def test_grid_sweeps_two_queues_equal_networkx_and_each_other(spread, monkeypatch):
    """grid_sweep's ring of buckets (positive weights within MAX_BUCKETS of each other) and
    its heap (a larger spread, or the buckets turned off) give networkx's costs, and the
    same floats as each other, with budgets too."""
    from ompl_field import search_sweep
    from ompl_field.search_sweep import grid_sweep

    rng = np.random.default_rng(8)
    w = rng.uniform(1.0, 10.0, (10, 13)) if spread == "buckets" else rng.choice([0.5, 4000.0], (10, 13))
    w[rng.random(w.shape) < 0.15] = np.inf
    w[3, 4] = 2.0
    ref = _weight_grid_dijkstra(w, (3, 4), 7.0)
    fin = np.isfinite(ref)
    cost, _ = grid_sweep(w, (3, 4), cell_size=7.0)
    np.testing.assert_allclose(cost[fin], ref[fin], rtol=1e-12)
    assert np.array_equal(np.isfinite(cost), fin)
    for b in (np.inf, float(np.median(ref[fin])), float(ref[fin].max()) / 3):
        part, _ = grid_sweep(w, (3, 4), cell_size=7.0, budget=b)
        monkeypatch.setattr(search_sweep, "MAX_BUCKETS", 0)  # the heap on the same grid
        heap, _ = grid_sweep(w, (3, 4), cell_size=7.0, budget=b)
        monkeypatch.undo()
        assert np.array_equal(part, heap)
        assert np.array_equal(np.isfinite(part), fin & (ref <= b))


def test_route_to_where_the_costs_cannot_tell_the_route():
    """A sweep over cells keeps each cell's arrival move, not its parent, and reads its
    routes back from the costs; on flat ground of friction 0 every move costs 0, which
    defeats that (no step lowers the cost or goes downhill), so route_to reads the route
    from the same sweep run again keeping parents: a route of the grid's moves, from the
    source to the cell, costing 0 as the surface says."""
    f = of.FieldModel.from_arrays(np.zeros((6, 6)), np.full((6, 6), 2), 10.0, friction={2: 0.0})
    s = of.cost_surface(f, "medium", [(5.0, 55.0)], turning=False)
    assert s.reached == 36 and float(s.energy.max()) == 0.0
    r = s.route_to(55.0, 5.0)
    assert s.sweeps[0]._kept is not None  # (the read-back from the costs gave up)
    assert (r.xs[0], r.ys[0]) == (5.0, 55.0) and (r.xs[-1], r.ys[-1]) == (55.0, 5.0)
    steps = np.hypot(np.diff(r.xs), np.diff(r.ys))
    assert np.all((np.isclose(steps, 10.0)) | np.isclose(steps, 10.0 * math.sqrt(2)))
    assert r.energy_j == 0.0


@pytest.mark.parametrize("moves", [8, 16])
def test_a_sweeps_arrival_moves_are_its_parents_moves(moves):
    """The arrival moves a sweep over cells keeps (1 byte a cell) are the moves from the
    parents the same sweep keeps with ``parents`` (4 bytes a cell), and the costs equal."""
    from ompl_field.search_sweep import field_sweep

    f = of.datasets.synthetic_field(18, 15, cell_size=30.0, seed=6, relief_m=50.0)
    phys = of.Physics(f, of.vehicle("medium"))
    cell = tuple(int(v) for v in np.argwhere(f.passable)[7])
    lean = field_sweep(phys, cell, turning=False, moves=moves)
    kept = field_sweep(phys, cell, turning=False, moves=moves, parents=True)
    assert lean.store.parent is not None and lean.store.parent.dtype == np.int8
    assert kept.store.parent is not None and kept.store.parent.dtype.itemsize >= 4
    c1, m1 = lean.cell_costs()
    c2, m2 = kept.cell_costs()
    assert np.array_equal(c1, c2) and np.array_equal(m1, m2)
    assert ((m1 >= 0) == (np.isfinite(c1) & (np.arange(c1.size) != lean.cell))).all()
    c3, m3 = lean.cell_costs(consume=True)  # (in place)
    assert np.array_equal(c3, c1) and np.array_equal(m3, m1)
