"""The turning model at every cell size (ompl_field.turning): bend primitives on fine
cells, the paper's ring rule at its cell sizes, one turn measure for every component."""

import math

import networkx as nx
import numpy as np
import pytest

import ompl_field as of

from conftest import seeded_field as _seeded_field
from ompl_field import lattice as L
from ompl_field.physics import Physics
from ompl_field.search import field_search
from ompl_field.fillet import bend_pair_run_m
from ompl_field.turning import (BEND_RUN_FACTOR, bend_runs, fillet_radii, primitive_runs, tightest_turn_m,
                               uses_primitives)

VEHICLES = list(of.VEHICLES)


# ------------------------------------------------------------------ the measure

def _fillet_fits(xs, ys, r):
    """Independent check: arcs of radius r tangent to both segments of every corner fit,
    each taking r tan(phi/2) of its segments, the first and last segments free."""
    pts = np.column_stack([xs, ys]).astype(float)
    keep = [0]
    for i in range(1, len(pts) - 1):  # drop collinear vertices
        a, b = pts[keep[-1]], pts[i]
        c = pts[i + 1]
        if abs((b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])) > 1e-9:
            keep.append(i)
    keep.append(len(pts) - 1)
    p = pts[keep]
    need = np.zeros(len(p) - 1)  # per segment: what the fillets at its ends take
    for i in range(1, len(p) - 1):
        u, v = p[i] - p[i - 1], p[i + 1] - p[i]
        phi = math.acos(np.clip(u @ v / np.linalg.norm(u) / np.linalg.norm(v), -1, 1))
        t = r * math.tan(phi / 2)
        need[i - 1] += t if i - 1 > 0 else 0.0
        need[i] += t if i < len(p) - 2 else 0.0
    lens = np.linalg.norm(np.diff(p, axis=0), axis=1)
    return bool(np.all(need <= lens * (1 + 1e-9)))


def test_fillet_radius_is_the_largest_radius_whose_fillets_fit():
    rng = np.random.default_rng(4)
    for _ in range(200):
        n = int(rng.integers(4, 9))
        xs, ys = np.cumsum(rng.normal(0, 5, n)), np.cumsum(rng.normal(0, 5, n))
        r = tightest_turn_m(xs, ys)
        assert _fillet_fits(xs, ys, r * (1 - 1e-7))
        assert not _fillet_fits(xs, ys, r * (1 + 1e-6))


def test_fillet_radii_of_lattice_bends():
    # E, NE for 2 diagonal cells, E: two 45 deg bends 2 sqrt(2) s apart -> s sqrt(2) / tan(22.5)/2
    s = 2.0
    xs = np.array([0, 1, 2, 3, 4, 5]) * s
    ys = np.array([0, 0, 1, 2, 2, 2]) * s
    want = 2 * math.sqrt(2) * s / (2 * math.tan(math.pi / 8))
    assert fillet_radii(xs, ys) == pytest.approx([want, want])
    # E, N, W on successive cells: a U-turn in one cell, radius s / 2
    assert tightest_turn_m([0, s, s, 0], [0, 0, s, s]) == pytest.approx(s / 2)
    assert tightest_turn_m([0, s, 0], [0, 0, 0]) == 0.0  # a reversal
    assert tightest_turn_m([0, s, 2 * s], [0, 0, s]) == math.inf  # one corner: both ends free


def test_regimes_and_runs():
    assert bend_runs(5.28, 1.0) == (5, 4) and bend_runs(5.28, 2.0) == (3, 2)
    for name, v in of.VEHICLES.items():
        r = v.min_turning_radius_m
        for cs in (1.0, 2.0, 3.0):
            assert uses_primitives(r, cs), name
        for cs in (6.0, 30.0, 90.0):
            assert not uses_primitives(r, cs), name
        # the boundary: the primitives below 6 m and wherever two 45 deg bends on
        # successive straight cells would fillet tighter than r
        for cs in np.linspace(0.5, 12.0, 93):
            assert uses_primitives(r, cs) == (cs < 6.0 or BEND_RUN_FACTOR * r > cs * (1 + 1e-12)), (name, cs)
            if not uses_primitives(r, cs):
                assert tightest_turn_m([0, cs, 2 * cs, 3 * cs], [0, 0, cs, cs]) >= r * (1 - 1e-9)
    assert uses_primitives(5.28, 1.0, moves=16) and uses_primitives(5.28, 1.0, moves=32)  # (every move set)
    assert uses_primitives(4.76, 4.0) and bend_runs(4.76, 4.0) == (1, 1)  # Rover Evoque at 4 m: 45 deg a cell
    assert uses_primitives(9.0, 6.0) and bend_runs(9.0, 6.0) == (2, 1)  # a user's wide vehicle at 6 m


@pytest.mark.parametrize("cell", [6.0, 30.0, 90.0])
def test_paper_cell_sizes_keep_todays_tables(cell):
    for name, v in of.VEHICLES.items():
        rule = L.TurnRule(v, cell, 6.0)
        assert not rule.primitives, name
        assert np.array_equal(rule.table, L.allowed_turn_table(v.inner_ring_m, v.outer_ring_m, cell, 6.0)), name
        assert np.array_equal(v.allowed_turns(cell, 6.0), rule.table), name
        for a in range(8):
            for b in range(8):
                assert rule.lattice_ok(a, b) == bool(rule.table[a, b])


# ------------------------------------------------------------------ crafted fields

def _wall_field(n, cell, gap_col, gap=3):
    z = np.zeros((n, n))
    lc = np.full((n, n), 2)
    lc[n // 2, :] = 6
    lc[n // 2, gap_col:gap_col + gap] = 2
    return of.FieldModel.from_arrays(z, lc, cell)


def _hairpin_field(n, cell):
    """Two long water walls: the route goes up one side and back down the other."""
    z = np.zeros((n, n))
    lc = np.full((n, n), 2)
    lc[n // 3, : n - n // 4] = 6
    lc[2 * n // 3, n // 4:] = 6
    return of.FieldModel.from_arrays(z, lc, cell)


def _crafted(cell):
    n = 60
    yield "wall-gap", _wall_field(n, cell, n - 12), (8, 8), (n - 8, 8)
    yield "hairpin", _hairpin_field(n, cell), (5, 5), (n - 5, n - 5)
    yield "two-gaps", _two_gaps(n, cell), (5, n // 2), (n - 5, n // 2)


def _two_gaps(n, cell):
    z = np.zeros((n, n))
    lc = np.full((n, n), 2)
    lc[n // 3, :] = 6
    lc[n // 3, 6:10] = 2
    lc[2 * n // 3, :] = 6
    lc[2 * n // 3, n - 10:n - 6] = 2
    return of.FieldModel.from_arrays(z, lc, cell)


def _route_xy(f, res):
    rows, cols, _ = res.paths[0]
    return f.cell_to_world(rows, cols)


@pytest.mark.parametrize("cell", [1.0, 2.0, 3.0, 4.0, 6.0])
def test_every_route_drivable_on_crafted_fields(cell):
    found = 0
    for name in VEHICLES:
        v = of.vehicle(name)
        for what, f, s, g in _crafted(cell):
            phys = Physics(f, v)
            res = field_search(phys, s, [g])
            rule = L.TurnRule(v, cell, 6.0)
            if not np.isfinite(res.costs[0]):
                assert rule.primitives, (name, what)  # (the ring rule finds these at 4-6 m)
                continue
            found += 1
            xs, ys = _route_xy(f, res)
            assert rule.violations(xs, ys) == 0, (name, what)
            # (at 6 m the ring rule with run counters: tests/test_run_counters.py)
            assert tightest_turn_m(xs, ys) >= v.min_turning_radius_m * (1 - 1e-9), (name, what)
            rr, cc, _ = res.paths[0]  # the route is given cell by cell
            assert (np.maximum(np.abs(np.diff(rr)), np.abs(np.diff(cc))) == 1).all()
    assert found >= 2 * len(VEHICLES)


@pytest.mark.parametrize("cell", [1.0, 2.0])
def test_corridor_that_needs_turns_is_found(cell):
    # the field: 80x80, a water wall with a 3-cell gap off the straight line
    f = _wall_field(80, cell, 60)
    for name in ("medium", "large"):
        v = of.vehicle(name)
        ss = of.make_setup(f, v, start=f.cell_to_world(10, 10), goal=f.cell_to_world(70, 10))
        ss.setPlanner(of.EnergyAStar(ss.getSpaceInformation()))
        assert ss.solve(60.0).asString() == "Exact solution", name
        route = of.Route.from_setup(ss)
        assert route.turn_violations == 0 and route.tightest_turn_m >= v.min_turning_radius_m * (1 - 1e-9)
        assert route.stats()["tightest_turn_m"] == pytest.approx(route.tightest_turn_m)


def test_turn_violations_count_compounded_bends():
    # E, N, W on successive 2 m cells: each bend is allowed by the single-bend rule, the
    # U-turn they make (radius 1 m) is not drivable by any preset vehicle
    f = of.FieldModel.from_arrays(np.zeros((10, 10)), np.full((10, 10), 2), 2.0)
    phys = Physics(f, of.vehicle("medium"))
    xs, ys = f.cell_to_world(np.array([5, 5, 5, 4, 4, 4]), np.array([2, 3, 4, 4, 3, 2]))
    route = of.Route.from_points(phys, xs, ys)
    assert route.tightest_turn_m == pytest.approx(1.0)
    assert route.turn_violations == 2 and not route.passable


# ------------------------------------------------------------------ optimality

# (at 6 m, where the ring rule runs with run counters: tests/test_run_counters.py)
@pytest.mark.parametrize("cell", [1.0, 2.0, 3.0, 30.0])
def test_optimal_vs_networkx_primitive_graph(cell):
    from conftest import heading_graph

    veh = of.vehicle("medium")
    compared = 0
    for seed in range(8):
        f = _seeded_field(seed, 16, cell)
        phys = Physics(f, veh)
        cells = np.argwhere(f.passable)
        rng = np.random.default_rng(seed)
        s, g = (tuple(int(v) for v in x) for x in cells[rng.choice(len(cells), 2, replace=False)])
        if uses_primitives(veh.min_turning_radius_m, cell):
            G = primitive_graph(phys, s, bend_runs(veh.min_turning_radius_m, cell))
        else:
            G = heading_graph(phys, veh.allowed_turns(cell, 6.0), s)
        for h in range(8):
            G.add_edge((g[0], g[1], h), "T", weight=0.0)
        try:
            want = nx.dijkstra_path_length(G, "S", "T")
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            want = math.inf
        for kw in (dict(), dict(relax=False), dict(costs="lattice")):
            res = field_search(phys, s, [g], **kw)
            if math.isinf(want):
                assert math.isinf(res.costs[0]), (seed, kw)
                continue
            assert res.costs[0] == pytest.approx(want, rel=1e-9), (seed, kw)
            xs, ys = f.cell_to_world(*res.paths[0][:2])
            assert phys.cost(xs, ys) == pytest.approx(want, rel=1e-9)
        compared += not math.isinf(want)
    assert compared >= 3


# ------------------------------------------------------------------ the other components

@pytest.mark.parametrize("moves", [8, 16, 32])
def test_refinement_keeps_fillets(moves):
    f = _wall_field(40, 2.0, 28)
    v = of.vehicle("medium")
    phys = Physics(f, v)
    res = field_search(phys, (6, 6), [(34, 6)], moves=moves)
    xs, ys = _route_xy(f, res)
    from ompl_field.refine import refine_route

    rule = L.TurnRule(v, 2.0)
    ref = refine_route(phys, xs, ys, rule, time_limit=2.0)
    assert rule.violations(ref.xs, ref.ys) == 0
    assert tightest_turn_m(ref.xs, ref.ys) >= v.min_turning_radius_m * (1 - 1e-9)


def test_motion_validator_allows_45_degree_lattice_bends_on_fine_cells():
    rule = L.TurnRule(of.vehicle("medium"), 1.0)
    assert rule.lattice_ok(0, 1) and rule.lattice_ok(0, 7) and rule.lattice_ok(0, 0)
    assert not rule.lattice_ok(0, 2)


# ------------------------------------------------------------------ the larger move sets

def test_primitive_runs_of_the_larger_sets():
    # by hand, 16 moves, the medium vehicle (r = 5.28 m) at 1 m: E's neighbours (the
    # knight moves ENE, ESE) are 26.57 deg away, 2 r tan(13.28 deg) = 2.49 m: 3 cells; a
    # knight move (sqrt 5 = 2.24 m) has 26.57 deg on one side: 2; NE, 18.43 deg either
    # side, 2 r tan(9.22 deg) = 1.71 m over 1.41 m: 2
    runs = primitive_runs(5.28, 1.0, 16)
    assert runs[:4] == (3, 2, 2, 2) and runs == runs[:4] * 4
    assert primitive_runs(5.28, 1.0, 8) == bend_runs(5.28, 1.0)
    for moves in (16, 32):
        ux, uy, step = L.move_set(moves)[2:]
        for name, v in of.VEHICLES.items():
            r = v.min_turning_radius_m
            for cell in (1.0, 2.0, 3.0, 4.0):
                runs = primitive_runs(r, cell, moves)
                assert len(runs) == moves
                for h in range(moves):
                    turns = [math.degrees(math.acos(min(1.0, ux[h] * ux[j] + uy[h] * uy[j])))
                             for j in ((h + 1) % moves, (h - 1) % moves)]
                    # the run holds the fillets of the bend into h and of the next, either way
                    need = max(bend_pair_run_m(r, a, b) for a in turns for b in turns)
                    have = runs[h] * step[h] * cell
                    assert have >= need * (1 - 1e-12), (name, cell, h)
                    assert runs[h] == 1 or have - step[h] * cell < need, (name, cell, h)


@pytest.mark.parametrize("moves", [16, 32])
@pytest.mark.parametrize("cell", [1.0, 2.0, 3.0, 4.0])
def test_larger_sets_routes_drivable_on_crafted_fields(cell, moves):
    # (issue 26) before: the 16- and 32-move sets kept the single-bend ring rule on fine
    # cells, whose bends on successive cells compound: tightest turns of 1.2-6.4 m for
    # r = 4.76-6.95 m at 1-4 m. On their bend primitives every route drives.
    found = 0
    dr, dc = L.move_set(moves)[:2]
    for name in VEHICLES:
        v = of.vehicle(name)
        rule = L.TurnRule(v, cell, 6.0)
        for what, f, s, g in _crafted(cell):
            res = field_search(Physics(f, v), s, [g], moves=moves)
            assert res.extra["primitives"] == primitive_runs(v.min_turning_radius_m, cell, moves)
            if not np.isfinite(res.costs[0]):
                continue
            found += 1
            xs, ys = _route_xy(f, res)
            assert tightest_turn_m(xs, ys) >= v.min_turning_radius_m * (1 - 1e-9), (name, what)
            assert rule.violations(xs, ys) == 0, (name, what)
            rr, cc, hh = res.paths[0]  # single move by single move, with the set's headings
            assert (np.diff(rr) == dr[hh[1:]]).all() and (np.diff(cc) == dc[hh[1:]]).all()
    assert found >= 2 * len(VEHICLES)


def test_ring_pairs_bind_is_counters_bind_on_8_moves_and_the_pruned_tables_never_bind():
    from ompl_field.fillet import counters_bind, drivable_ring_table, ring_pairs_bind

    def by_hand(t, r, cell):  # some h0 -> h -> h1, both bends allowed, needing more than one step in h
        for h in range(8):
            run = cell * (math.sqrt(2.0) if h % 2 else 1.0)
            for h0 in range(8):
                for h1 in range(8):
                    turns = [45 * min((b - a) % 8, 8 - (b - a) % 8) for a, b in ((h0, h), (h, h1))]
                    if (h0 != h != h1 and t[h0, h] and t[h, h1]
                            and bend_pair_run_m(r, *turns) > run * (1 + 1e-9)):
                        return True
        return False

    binds = set()
    for name, v in of.VEHICLES.items():
        r = v.min_turning_radius_m
        for cell in (6.0, 10.0, 30.0, 90.0):
            t8 = v.allowed_turns(cell, 6.0)
            assert counters_bind(t8, r, cell) == by_hand(t8, r, cell), (name, cell)
            binds.add(by_hand(t8, r, cell))
            for moves in (16, 32):
                ux, uy, step = L.move_set(moves)[2:]
                t = v.allowed_turns(cell, 6.0, moves=moves)
                d = drivable_ring_table(t, ux, uy, step * cell, r)
                assert not ring_pairs_bind(d, ux, uy, step * cell, r), (name, cell, moves)
                assert (d <= t).all() and d.diagonal().all()  # only bends removed, straight on kept
                # by hand: a kept turn's fillet fits in half of each move beside it
                for h0, h1 in zip(*np.nonzero(d & ~np.eye(moves, dtype=bool))):
                    phi = math.acos(max(-1.0, min(1.0, ux[h0] * ux[h1] + uy[h0] * uy[h1])))
                    assert r * math.tan(phi / 2) <= 0.5 * cell * min(step[h0], step[h1]) * (1 + 1e-9)
    assert binds == {True, False}  # both outcomes among the presets and cells


@pytest.mark.parametrize("moves", [16, 32])
@pytest.mark.parametrize("cell", [6.0, 10.0])
def test_larger_sets_ring_rule_routes_drivable_on_crafted_fields(cell, moves):
    # on the ring rule's cells the 16- and 32-move sets have no run counters: their table
    # keeps no bend whose fillet needs more than half a move, so their hairpins drive too
    found = 0
    for name in VEHICLES:
        v = of.vehicle(name)
        for what, f, s, g in _crafted(cell):
            res = field_search(Physics(f, v), s, [g], moves=moves)
            if not np.isfinite(res.costs[0]):
                continue
            found += 1
            xs, ys = _route_xy(f, res)
            assert tightest_turn_m(xs, ys) >= v.min_turning_radius_m * (1 - 1e-9), (name, what)
            if what == "hairpin":  # the planner searches the same table (its setup at that cell)
                ss = of.make_setup(f, v, f.cell_to_world(*s), f.cell_to_world(*g))
                ss.setPlanner(of.EnergyAStar(ss.getSpaceInformation(), moves=moves))
                ss.solve(60.0)
                r = of.Route.from_setup(ss)
                assert r.energy_j == pytest.approx(res.costs[0], rel=1e-9), name
                assert r.tightest_turn_m >= v.min_turning_radius_m * (1 - 1e-9), name
                of.release_setup(ss)
    assert found >= 2 * len(VEHICLES)


def primitive_graph(phys, start, runs, moves=8):
    """The (cell, heading) bend-primitive lattice of the ``moves``-heading set as an
    explicit networkx graph: a single move on in the heading, or a bend to an angularly
    adjacent heading (45 degrees on 8) followed by the run of n(h') single moves (each
    allowed: its stored cost finite), costing their stored costs summed; the start's first
    move a single move in any heading the vehicle may stand in there. ``runs``: one per
    heading, or (n_s, n_d) on 8 moves."""
    if len(runs) == 2 and moves == 8:
        runs = tuple(runs[h % 2] for h in range(8))
    rows, cols = phys.field.shape
    cube = phys.move_lattice(moves, "energy", True)  # (rows, cols, moves)
    dr, dc = L.move_set(moves)[:2]
    G = nx.DiGraph()
    ok0 = phys.start_headings(start, moves)
    r0, c0 = start
    for k in range(moves):
        if ok0[k] and np.isfinite(cube[r0, c0, k]):
            G.add_edge("S", (r0 + dr[k], c0 + dc[k], k), weight=cube[r0, c0, k])

    def run_cost(r, c, h, n):
        tot = 0.0
        for i in range(n):
            rr, cc = r + i * dr[h], c + i * dc[h]
            if not (0 <= rr < rows and 0 <= cc < cols) or not np.isfinite(cube[rr, cc, h]):
                return math.inf
            tot += cube[rr, cc, h]
        return tot

    for r in range(rows):
        for c in range(cols):
            for h in range(moves):
                if np.isfinite(cube[r, c, h]):
                    G.add_edge((r, c, h), (r + dr[h], c + dc[h], h), weight=cube[r, c, h])
                for h2 in ((h + 1) % moves, (h - 1) % moves):
                    n = runs[h2]
                    w = run_cost(r, c, h2, n)
                    if np.isfinite(w):
                        G.add_edge((r, c, h), (r + n * dr[h2], c + n * dc[h2], h2), weight=w)
    return G


@pytest.mark.parametrize("moves", [16, 32])
@pytest.mark.parametrize("cell", [1.0, 2.0, 4.0])
def test_larger_sets_optimal_vs_networkx_primitive_graph(cell, moves):
    veh = of.vehicle("medium")
    runs = primitive_runs(veh.min_turning_radius_m, cell, moves)
    compared = 0
    for seed in range(10):
        f = _seeded_field(seed, 16, cell)
        phys = Physics(f, veh)
        cells = np.argwhere(f.passable)
        rng = np.random.default_rng(seed)
        s, g = (tuple(int(v) for v in x) for x in cells[rng.choice(len(cells), 2, replace=False)])
        G = primitive_graph(phys, s, runs, moves)
        for h in range(moves):
            G.add_edge((g[0], g[1], h), "T", weight=0.0)
        try:
            want = nx.dijkstra_path_length(G, "S", "T")
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            want = math.inf
        for kw in (dict(), dict(relax=False), dict(costs="lattice")):
            res = field_search(phys, s, [g], moves=moves, **kw)
            if math.isinf(want):
                assert math.isinf(res.costs[0]), (seed, kw)
                continue
            assert res.costs[0] == pytest.approx(want, rel=1e-9), (seed, kw)
            xs, ys = f.cell_to_world(*res.paths[0][:2])
            assert phys.cost(xs, ys) == pytest.approx(want, rel=1e-9)
            assert tightest_turn_m(xs, ys) >= veh.min_turning_radius_m * (1 - 1e-9)
        compared += not math.isinf(want)
    assert compared >= 3


def test_energy_astar_and_the_cli_on_the_larger_sets_on_fine_cells(tmp_path):
    import json

    from ompl_field.via import plan_via

    from conftest import run_cli

    z = np.zeros((30, 30))
    lc = np.full((30, 30), 2)
    lc[15, :24] = 6  # a wall with a gap at its east end: the route turns through it
    f = of.FieldModel.from_arrays(z, lc, 2.0, crs="EPSG:32616")
    v = of.vehicle("medium")
    a, b = f.cell_to_world(5, 5), f.cell_to_world(25, 5)
    for moves in (16, 32):
        ss = of.make_setup(f, v, start=a, goal=b)
        try:
            ss.setPlanner(of.EnergyAStar(ss.getSpaceInformation(), moves=moves))
            assert ss.solve(30.0).asString() == "Exact solution"
            route = of.Route.from_setup(ss)
            assert route.turn_violations == 0 and route.tightest_turn_m >= v.min_turning_radius_m * (1 - 1e-9)
        finally:
            of.release_setup(ss)
    # through a via point: the next leg leaves it straight on (a single move in the arrival heading)
    via = plan_via(f, v, [a, f.cell_to_world(8, 15), b], moves=16)
    assert via.tightest_turn_m >= v.min_turning_radius_m * (1 - 1e-9) and via.turn_violations == 0
    f.to_geotiffs(tmp_path / "d.tif", tmp_path / "l.tif")
    r = run_cli("plan", "--dem", tmp_path / "d.tif", "--landcover", tmp_path / "l.tif", "--start", f"{a[0]},{a[1]}",
                "--goal", f"{b[0]},{b[1]}", "--moves", "16", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["turn_violations"] == 0 and out["tightest_turn_m"] >= v.min_turning_radius_m * (1 - 1e-9)
