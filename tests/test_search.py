"""EnergyAStar: optimality against independent oracles, statuses, the paper baselines."""

import math

import networkx as nx
import numpy as np
import ompl.base as ob
import pytest

import ompl_field as of
from conftest import PATIENCE_S, heading_graph, random_field
from ompl_field.physics import DC, DR, Physics
from ompl_field.search import field_search, grid_search, lattice_search


def networkx_heading_cost(phys, table, start, goal, start_allowed=None):
    """Dijkstra by networkx on the explicitly built (cell, heading) graph; the first move
    limited to ``start_allowed`` (as well as to the vehicle's stance) when given."""
    G = heading_graph(phys, table, start)
    if start_allowed is not None:
        for k in range(8):
            first = ("S", (start[0] + int(DR[k]), start[1] + int(DC[k]), k))
            if not start_allowed[k] and G.has_edge(*first):
                G.remove_edge(*first)
    for h in range(8):
        G.add_edge((goal[0], goal[1], h), "T", weight=0.0)
    try:
        return nx.dijkstra_path_length(G, "S", "T")
    except (nx.NetworkXNoPath, nx.NodeNotFound):
        return math.inf


def assert_route(res, table, lat, want, seed):
    """``res`` costs ``want`` and its route obeys ``table`` and sums to it move by move;
    returns the route's headings (None when ``want`` is inf: then ``res`` has no route)."""
    if math.isinf(want):
        assert math.isinf(res.costs[0]), seed
        return None
    assert res.costs[0] == pytest.approx(want, rel=1e-9), seed
    rows, cols, heads = res.paths[0]
    assert table[heads[1:-1], heads[2:]].all()  # the route obeys the turn table
    moves = [lat.cost[heads[i + 1], rows[i], cols[i]] for i in range(len(rows) - 1)]
    assert sum(moves) == pytest.approx(want, rel=1e-9), seed
    return heads


def check_block_vs_networkx(block, table=None):
    """50 seeded terrains, slope limits and the turning rule on; returns how many searches
    needed the heading search after the relaxation."""
    veh = of.vehicle("large")
    reachable = fallback = 0
    for seed in range(block * 50, block * 50 + 50):
        f = random_field(seed)
        phys = Physics(f, veh)
        if table is None:
            table = veh.allowed_turns(f.cell_size, 6.0)
        cells = np.argwhere(f.passable)
        rng = np.random.default_rng(seed)
        s, g = cells[rng.choice(len(cells), 2, replace=False)]
        lat = phys.lattice("energy")
        ok0 = phys.start_headings(s)
        kw = dict(cell_size=f.cell_size, z=f.z_filled, allowed=table, h_a=lat.h_a, h_b=lat.h_b, start_allowed=ok0)
        res = lattice_search(lat.cost, tuple(s), [tuple(g)], **kw)
        full = lattice_search(lat.cost, tuple(s), [tuple(g)], relax=False, **kw)
        fallback += res.extra.get("heading_goals", 0)
        want = networkx_heading_cost(phys, table, tuple(s), tuple(g))
        for r in (res, full):
            assert_route(r, table, lat, want, seed)
        reachable += not math.isinf(want)
    assert reachable >= 35  # the oracle must compare real routes, not only "no route"
    return fallback


@pytest.mark.parametrize("block", range(4))
def test_optimal_vs_networkx_on_200_random_terrains(block):
    # 4 blocks x 50 = 200 terrains with the large vehicle's own turn table
    check_block_vs_networkx(block)


def test_relaxation_fallback_vs_networkx_with_a_binding_turn_table():
    # only 0 and 45 degree turns: relaxed routes often break this, so the heading search runs
    h = np.arange(8)
    tight = np.abs((h[None, :] - h[:, None] + 4) % 8 - 4) <= 1
    assert check_block_vs_networkx(4, tight) >= 10


def random_heading_case(veh, seed, rng_base, field_base, densities, keep):
    """A seeded terrain with a random turn table (of density ``densities[seed % 3]``), two
    passable cells and the start headings the vehicle allows, each kept with probability
    ``keep``: ``(phys, lattice, table, start, goal, start_allowed)``."""
    rng = np.random.default_rng(rng_base + seed)
    f = random_field(field_base + seed)
    phys = Physics(f, veh)
    lat = phys.lattice("energy")
    table = rng.random((8, 8)) < densities[seed % 3]
    cells = np.argwhere(f.passable)
    s, g = (tuple(int(v) for v in c) for c in cells[rng.choice(len(cells), 2, replace=False)])
    return phys, lat, table, s, g, phys.start_headings(s) & (rng.random(8) < keep)


def test_full_heading_search_with_any_turn_table_vs_networkx(monkeypatch):
    # the full search skips a state whose allowed moves cheaper states of its cell have
    # all taken (or will take): exact for any table, asymmetric and sparse ones included,
    # with the moves priced in the kernel (the vehicle's start) and stored (a random start).
    # On the field it keeps no parents: the route is read back from the costs (no search again)
    import ompl_field._astar_kernel as K

    read = []
    real = K.descend_headings
    monkeypatch.setattr(K, "descend_headings", lambda *a: read.append(len(real(*a))) or real(*a))
    veh = of.vehicle("large")
    reachable = kernel_routes = 0
    for seed in range(40):
        phys, lat, table, s, g, ok0 = random_heading_case(veh, seed, 1000, 300, (0.3, 0.5, 0.8), 0.7)
        f = phys.field
        kernel = field_search(phys, s, [g], table=table, relax=False)
        stored = lattice_search(lat.cost, s, [g], cell_size=f.cell_size, z=f.z_filled, allowed=table, h_a=lat.h_a,
                                h_b=lat.h_b, start_allowed=ok0, relax=False)
        for res, first in ((kernel, None), (stored, ok0)):
            heads = assert_route(res, table, lat, networkx_heading_cost(phys, table, s, g, start_allowed=first), seed)
            reachable += heads is not None
            kernel_routes += heads is not None and res is kernel
            assert heads is None or first is None or first[heads[1]]  # a first move the start allows
    assert reachable >= 40
    # read back, once a side (a route found from both ends has two halves; the stored lattice keeps parents)
    assert kernel_routes <= len(read) <= 2 * kernel_routes and kernel_routes >= 15 and min(read) > 0


def test_full_heading_search_from_both_ends_vs_networkx_and_one_way(monkeypatch):
    # one goal, no relaxation: a forward search and one on the reversed lattice (reversed
    # turn table) meet; any table (asymmetric, sparse), a start that allows some headings
    # only, and unreachable goals. Costs as networkx's and as the one-way search's; the
    # route is joined from both halves (each move a real move of its heading, the turns
    # allowed); the meeting of the two sides, not only a goal settled by the forward
    # side, must be what ends many of them
    import ompl_field._astar_kernel as K
    import ompl_field.search_bidir as S

    walks = []
    real = K.descend_headings
    monkeypatch.setattr(K, "descend_headings", lambda *a: walks.append(a[-1]) or real(*a))
    veh = of.vehicle("large")
    reachable = 0
    for seed in range(40):
        phys, lat, table, s, g, ok0 = random_heading_case(veh, seed, 2000, 500, (0.35, 0.55, 0.85), 0.75)
        monkeypatch.setattr(phys, "start_headings", lambda *a, ok0=ok0, **k: ok0)
        monkeypatch.setattr(S, "BIDIRECTIONAL_HEADINGS", True)
        monkeypatch.setattr(S, "HEADING_BIDIR_CHUNK", 32)  # (short turns on these small grids: the sides meet)
        both = field_search(phys, s, [g], table=table, relax=False)
        monkeypatch.setattr(S, "BIDIRECTIONAL_HEADINGS", False)
        one = field_search(phys, s, [g], table=table, relax=False)
        want = networkx_heading_cost(phys, table, s, g, start_allowed=ok0)
        heads = assert_route(both, table, lat, want, seed)
        assert_route(one, table, lat, want, seed)
        if heads is None:
            continue
        reachable += 1
        assert both.costs[0] == pytest.approx(one.costs[0], rel=1e-12)
        rows, cols, _ = both.paths[0]
        assert (rows[0], cols[0]) == s and (rows[-1], cols[-1]) == g
        assert (np.diff(rows) == DR[heads[1:]]).all() and (np.diff(cols) == DC[heads[1:]]).all(), seed
        assert ok0[heads[1]]  # a first move the start allows
    assert reachable >= 25
    assert sum(walks) >= 10  # routes read back on the backward side too (the two sides met)


def test_no_heading_start_restriction_vs_networkx():
    # the first move obeys start_allowed; the start cell reached again later is free
    veh = of.vehicle("medium")
    for seed in range(40):
        f = random_field(seed)
        phys = Physics(f, veh)
        lat = phys.lattice("energy").cost
        rows, cols = f.shape
        cells = np.argwhere(f.passable)
        rng = np.random.default_rng(seed)
        s, g = (tuple(map(int, v)) for v in cells[rng.choice(len(cells), 2, replace=False)])
        ok0 = rng.random(8) < 0.4
        G = nx.DiGraph()
        for k in range(8):
            if ok0[k] and np.isfinite(lat[k, s[0], s[1]]):
                G.add_edge("S", (s[0] + DR[k], s[1] + DC[k]), weight=lat[k, s[0], s[1]])
        for r in range(rows):
            for c in range(cols):
                for k in range(8):
                    if np.isfinite(lat[k, r, c]):
                        G.add_edge((r, c), (r + DR[k], c + DC[k]), weight=lat[k, r, c])
        try:
            want = nx.dijkstra_path_length(G, "S", g)
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            want = math.inf
        got = lattice_search(lat, s, [g], cell_size=f.cell_size, start_allowed=ok0, heuristic="none").costs[0]
        assert got == pytest.approx(want, rel=1e-9) if np.isfinite(want) else math.isinf(got), seed


def test_isotropic_no_heading_equals_skimage_mcp():
    from skimage.graph import MCP_Geometric

    for seed in range(10):
        rng = np.random.default_rng(seed)
        w = rng.uniform(1.0, 10.0, (40, 50))
        w[rng.random(w.shape) < 0.1] = np.inf
        cost = np.full((8,) + w.shape, np.inf)
        for k in range(8):
            dr, dc = int(DR[k]), int(DC[k])
            L = math.sqrt(2) if k % 2 else 1.0
            for r in range(max(0, -dr), w.shape[0] - max(0, dr)):
                for c in range(max(0, -dc), w.shape[1] - max(0, dc)):
                    cost[k, r, c] = 0.5 * (w[r, c] + w[r + dr, c + dc]) * L
        free = np.argwhere(np.isfinite(w))
        s, g = free[0], free[-1]
        mcp = MCP_Geometric(w, fully_connected=True)
        cum, _ = mcp.find_costs([tuple(s)], [tuple(g)])
        res = lattice_search(cost, tuple(s), [tuple(g)], cell_size=1.0, heuristic="admissible",
                             h_a=float(w[np.isfinite(w)].min()), h_b=0.0)
        assert res.costs[0] == pytest.approx(cum[tuple(g)], rel=1e-9)
        # the same model computed in the kernel as it relaxes each move (no stored costs)
        for h in ("admissible", "none"):
            on_the_fly = grid_search(w, tuple(s), [tuple(g)], heuristic=h)
            assert on_the_fly.costs[0] == pytest.approx(cum[tuple(g)], rel=1e-9)
        w32 = w.astype(np.float32)
        cum32, _ = MCP_Geometric(w32.astype(np.float64), fully_connected=True).find_costs([tuple(s)], [tuple(g)])
        assert grid_search(w32, tuple(s), [tuple(g)]).costs[0] == pytest.approx(cum32[tuple(g)], rel=1e-9)


@pytest.mark.parametrize("vehicle", ["medium", "large"])
def test_costs_computed_in_the_kernel_equal_the_stored_lattice(vehicle, monkeypatch):
    # the kernel prices each move with the compiled physics Physics.lattice stores: the
    # same costs and expansions (and routes, up to ties), with and without the relaxation
    # (forward and backward first), a binding table, several goals, the paper's heuristic.
    # (One way: on the field, a one-goal full heading search runs from both ends, a stored
    # lattice's keeps parents and one way; the two directions are compared elsewhere)
    import ompl_field.search_bidir as S

    monkeypatch.setattr(S, "BIDIRECTIONAL_HEADINGS", False)
    veh = of.vehicle(vehicle)
    h = np.arange(8)
    tight = np.abs((h[None, :] - h[:, None] + 4) % 8 - 4) <= 1
    compared = differing = 0
    for seed in range(30):
        f = random_field(seed, n=9)
        phys = Physics(f, veh)
        cells = np.argwhere(f.passable)
        rng = np.random.default_rng(seed)
        pick = [tuple(map(int, c)) for c in cells[rng.choice(len(cells), 4, replace=False)]]
        s, goals = pick[0], pick[1:]
        for kw in (dict(), dict(relax=False), dict(table=tight), dict(table=tight, relax=False), dict(turning=False),
                   dict(heuristic="paper"), dict(constraints=False), dict(objective="surface")):
            for gs in ([goals[0]], goals):
                if kw.get("heuristic") == "paper" and len(gs) > 1:
                    continue
                a = field_search(phys, s, gs, costs="field", **kw)
                b = field_search(phys, s, gs, costs="lattice", **kw)
                assert a.status == b.status, (seed, kw)
                if kw.get("relax") is False or kw.get("turning") is False or kw.get("heuristic") == "paper":
                    # (with the relaxation a tie among relaxed routes may decide whether the
                    # heading search runs: the same cost either way)
                    assert a.expansions == b.expansions, (seed, kw)
                # (equal up to the order of the sum: forward from the start or backward from the goal)
                assert a.costs == pytest.approx(b.costs, rel=1e-12), (seed, kw)
                lat = phys.lattice(kw.get("objective", "energy"), kw.get("constraints", True)).cost
                table = kw.get("table", veh.allowed_turns(f.cell_size, 6.0))
                for pa, pb, cst in zip(a.paths, b.paths, a.costs):
                    assert (pa is None) == (pb is None)
                    if pa is None or all(np.array_equal(x, y) for x, y in zip(pa, pb)):
                        continue
                    # a search over cells on the field reads its route back from the costs
                    # (no parents): among equal-cost routes it may take another, as dear
                    rows, cols, heads = pa
                    assert (rows[0], cols[0]) == s, (seed, kw)
                    moves = [lat[heads[i + 1], rows[i], cols[i]] for i in range(len(rows) - 1)]
                    assert sum(moves) == pytest.approx(cst, rel=1e-12), (seed, kw)
                    if kw.get("turning", True):
                        assert table[heads[1:-1], heads[2:]].all(), (seed, kw)
                    differing += 1
                compared += int(np.isfinite(a.costs).sum())
    assert compared >= 300 and differing < compared / 3


def test_backward_first_relaxation_vs_networkx():
    # a table without 90 degree turns sends a single goal to the backward relaxation
    # first (search_strategy.backward_first); the start's headings restricted at random
    h = np.arange(8)
    no90 = np.abs((h[None, :] - h[:, None] + 4) % 8 - 4) <= 1
    veh = of.vehicle("medium")
    used = reachable = 0
    for seed in range(60):
        f = random_field(seed + 500)
        phys = Physics(f, veh)
        cells = np.argwhere(f.passable)
        rng = np.random.default_rng(seed)
        s, g = (tuple(map(int, v)) for v in cells[rng.choice(len(cells), 2, replace=False)])
        lat = phys.lattice("energy")
        ok0 = phys.start_headings(s) & (rng.random(8) < 0.7)
        res = lattice_search(lat.cost, s, [g], cell_size=f.cell_size, z=f.z_filled, allowed=no90, h_a=lat.h_a,
                             h_b=lat.h_b, start_allowed=ok0)
        used += res.extra.get("relaxation") == "backward"
        heads = assert_route(res, no90, lat, networkx_heading_cost(phys, no90, s, g, start_allowed=ok0), seed)
        if heads is None:
            continue
        reachable += 1
        rows, cols, _ = res.paths[0]
        assert (rows[0], cols[0]) == s and (rows[-1], cols[-1]) == g and ok0[heads[1]]
    assert used == 60 and reachable >= 30


@pytest.fixture(scope="module")
def demo300():
    return of.datasets.demo_field(300.0)


def _solve(field, veh, a, b, **kw):
    ss = of.make_setup(field, veh, a, b, objective=kw.get("objective", "energy"))
    p = of.EnergyAStar(ss.getSpaceInformation(), **kw)
    ss.setPlanner(p)
    status = ss.solve(PATIENCE_S)
    return ss, p, status


def test_reported_cost_equals_objective_cost(demo300):
    pts = of.datasets.demo_points(demo300)
    ss, p, st = _solve(demo300, "medium", pts["A"], pts["B"])
    assert st.getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    path_cost = ss.getSolutionPath().cost(ss.getOptimizationObjective()).value()
    assert p.last_cost == pytest.approx(path_cost, rel=1e-9)
    assert of.Route.from_setup(ss).energy_j == pytest.approx(path_cost, rel=1e-9)


def test_paper_heuristic_never_cheaper_and_sometimes_dearer(demo300):
    pts = of.datasets.demo_points(demo300)
    dearer = 0
    pairs = [("A", "B"), ("D", "F"), ("F", "H"), ("C", "E"), ("G", "I")]
    for s, g in pairs:
        _, pa, _ = _solve(demo300, "medium", pts[s], pts[g], heuristic="admissible")
        _, pp, _ = _solve(demo300, "medium", pts[s], pts[g], heuristic="paper")
        assert pp.last_cost >= pa.last_cost * (1 - 1e-12)
        dearer += pp.last_cost > pa.last_cost * (1 + 1e-6)
    assert dearer >= 1  # e.g. A -> B on the demo terrain


def test_no_route_status_and_message():
    z = np.zeros((6, 6))
    lc = np.full((6, 6), 2)
    lc[:, 3] = 6  # a river across the whole field
    f = of.FieldModel.from_arrays(z, lc, 10.0)
    ss, p, st = _solve(f, "medium", f.cell_to_world(2, 0), f.cell_to_world(2, 5))
    assert st.getStatus() == ob.PlannerStatus.INFEASIBLE
    assert "no route for vehicle medium from start (5, 35) to goal (55, 35)" == p.last_message


def test_no_route_names_the_turning_rule_when_it_alone_blocks_the_route():
    # at 1 m cells the paper's 8-move rule allows no turn for the medium vehicle (6 m path);
    # the turning model's bend primitives do: an off-axis goal is reached by a drivable route
    z = np.zeros((40, 40))
    f = of.FieldModel.from_arrays(z, np.full(z.shape, 2), 1.0)
    a, b = f.cell_to_world(5, 5), f.cell_to_world(30, 12)
    assert not of.vehicle("medium").allowed_turns(1.0, 6.0)[~np.eye(8, dtype=bool)].any()
    ss, p, st = _solve(f, "medium", a, b)
    assert st.getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    route = of.Route.from_setup(ss)
    assert route.turn_violations == 0 and route.tightest_turn_m >= 5.28
    # a goal one knight move away in an 8 m square: every bend needs a run of 4.37 m after it
    f = of.FieldModel.from_arrays(np.zeros((8, 8)), np.full((8, 8), 2), 1.0)
    a, b = f.cell_to_world(3, 1), f.cell_to_world(4, 3)
    _, p, st = _solve(f, "medium", a, b)
    assert st.getStatus() == ob.PlannerStatus.INFEASIBLE
    assert p.last_message == ("no route for vehicle medium from start (1.5, 4.5) to goal (3.5, 3.5); a route exists "
                              "without the turning rule, but none whose bends each have the straight run of 4.37 m "
                              "between them that the vehicle's minimum turning radius needs")
    _, pr, str_ = _solve(f, "medium", a, b, turning=False)  # and the relaxation's route exists indeed
    assert str_.getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    _, pf, stf = _solve(f, "medium", a, b, relax=False)  # the full search knows no relaxed route: the plain line
    assert p.last_message.startswith(pf.last_message) and pf.last_message.endswith("(3.5, 3.5)")

def test_invalid_start_goal_and_timeout_statuses():
    f = of.datasets.synthetic_field(30, 30, seed=3, relief_m=30)
    cells = np.argwhere(f.passable)
    a, b = f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1])
    ss = of.make_setup(f, "medium", a, b)
    si = ss.getSpaceInformation()
    p = of.EnergyAStar(si, chunk=1)
    pdef = ob.ProblemDefinition(si)
    s = si.allocState(); s.setX(float(a[0])); s.setY(float(a[1])); s.setYaw(0.0)
    g = si.allocState(); g.setX(float(b[0])); g.setY(float(b[1])); g.setYaw(0.0)
    pdef.setStartAndGoalStates(s, g, 1.0)
    p.setProblemDefinition(pdef)
    ptc = ob.timedPlannerTerminationCondition(0.0)
    assert p.solve(ptc).getStatus() == ob.PlannerStatus.TIMEOUT
    out = si.allocState(); out.setX(-1e9); out.setY(0.0); out.setYaw(0.0)
    pdef2 = ob.ProblemDefinition(si)
    pdef2.setStartAndGoalStates(s, out, 1.0)
    p2 = of.EnergyAStar(si)
    p2.setProblemDefinition(pdef2)
    assert p2.solve(ob.timedPlannerTerminationCondition(PATIENCE_S)).getStatus() == ob.PlannerStatus.INVALID_GOAL


def test_thousand_consecutive_solves_do_not_crash():
    f = of.datasets.synthetic_field(10, 10, seed=5, relief_m=20)
    ss = of.make_setup(f, "medium", f.cell_to_world(1, 1), f.cell_to_world(8, 8))
    p = of.EnergyAStar(ss.getSpaceInformation())
    ss.setPlanner(p)
    costs = set()
    for _ in range(1000):
        ss.clear()
        ss.solve(PATIENCE_S)
        costs.add(round(p.last_cost, 6))
    assert len(costs) == 1


def test_baselines_ordering_on_demo(demo300):
    pts = of.datasets.demo_points(demo300)
    energies = {}
    for name, cfg in of.PAPER_BASELINES.items():
        ss = of.make_setup(demo300, "medium", pts["A"], pts["B"], objective=cfg.objective)
        ss.setPlanner(of.EnergyAStar.baseline(ss.getSpaceInformation(), name))
        ss.solve(PATIENCE_S)
        energies[name] = of.Route.from_setup(ss).energy_j
    assert energies["energy-astar"] == min(energies.values())
    with pytest.raises(of.FieldError, match="unknown baseline 'x'; choose one of traditional-astar"):
        of.EnergyAStar.baseline(ss.getSpaceInformation(), "x")


def test_relaxed_cost_to_go_equals_networkx_multi_source():
    from ompl_field.search import relaxed_cost_to_go

    veh = of.vehicle("large")
    for seed in range(10):
        f = random_field(seed, n=9)
        lat = Physics(f, veh).lattice("energy").cost
        rows, cols = f.shape
        G = nx.DiGraph()
        for r in range(rows):
            for c in range(cols):
                for k in range(8):
                    if np.isfinite(lat[k, r, c]):
                        G.add_edge((r, c), (r + DR[k], c + DC[k]), weight=lat[k, r, c])
        goals = [(0, 0), (rows - 1, cols // 2)]
        dist = nx.multi_source_dijkstra_path_length(G.reverse(), [g for g in goals if g in G])
        ht, _ = relaxed_cost_to_go(lat, goals, chunk=1000)
        for r in range(rows):
            for c in range(cols):
                want = 0.0 if (r, c) in goals else dist.get((r, c), math.inf)
                assert ht[r, c] == pytest.approx(want, rel=1e-9) if np.isfinite(want) else math.isinf(ht[r, c])


def test_multi_goal_search_with_fallback_equals_single_full_searches():
    # several goals, a turn table that binds: relaxation, backward cost-to-go over all the
    # remaining goals, one heading search for them, against one full search per goal
    h = np.arange(8)
    tight = np.abs((h[None, :] - h[:, None] + 4) % 8 - 4) <= 1
    veh = of.vehicle("large")
    fallbacks = 0
    for seed in range(12):
        f = random_field(seed, n=12)
        phys = Physics(f, veh)
        lat = phys.lattice("energy")
        cells = [tuple(map(int, c)) for c in np.argwhere(f.passable)]
        rng = np.random.default_rng(seed)
        pick = [cells[i] for i in rng.choice(len(cells), 6, replace=False)]
        s, goals = pick[0], pick[1:]
        kw = dict(cell_size=f.cell_size, z=f.z_filled, allowed=tight, h_a=lat.h_a, h_b=lat.h_b,
                  heuristic="none")
        multi = lattice_search(lat.cost, s, goals, **kw)
        fallbacks += multi.extra.get("heading_goals", 0)
        for j, g in enumerate(goals):
            one = lattice_search(lat.cost, s, [g], relax=False, **kw).costs[0]
            assert multi.costs[j] == pytest.approx(one, rel=1e-9) if np.isfinite(one) else math.isinf(multi.costs[j])
    assert fallbacks >= 5


def test_a_route_that_cannot_be_read_back_from_the_costs_is_searched_again_with_parents(monkeypatch):
    # K.descend and K.descend_headings give up on zero-cost loops (frictionless flat
    # ground): the search then runs again keeping parents, with the same costs
    import ompl_field._astar_kernel as K

    f = random_field(3, n=9)
    phys = Physics(f, of.vehicle("medium"))
    cells = np.argwhere(f.passable)
    s, g = tuple(map(int, cells[0])), tuple(map(int, cells[-1]))
    h = np.arange(8)
    no90 = np.abs((h[None, :] - h[:, None] + 4) % 8 - 4) <= 1
    kws = (dict(turning=False), dict(table=no90), dict(table=no90, relax=False))
    want = [field_search(phys, s, [g], **kw) for kw in kws]
    monkeypatch.setattr(K, "descend", lambda *a: np.empty(0, dtype=np.int64))
    monkeypatch.setattr(K, "descend_headings", lambda *a: np.empty(0, dtype=np.int64))
    for kw, w in zip(kws, want):
        got = field_search(phys, s, [g], **kw)
        assert got.costs[0] == pytest.approx(w.costs[0], rel=1e-12) and np.isfinite(got.costs[0])
        rows, cols, _ = got.paths[0]
        assert (rows[0], cols[0]) == s and (rows[-1], cols[-1]) == g


def _grid_graph(w, diag_len=math.sqrt(2)):
    """networkx's 8-connected graph of an isotropic weight grid (MCP_Geometric's model)."""
    G = nx.DiGraph()
    rows, cols = w.shape
    for r in range(rows):
        for c in range(cols):
            for k in range(8):
                rq, cq = r + int(DR[k]), c + int(DC[k])
                if 0 <= rq < rows and 0 <= cq < cols and np.isfinite(w[r, c]) and np.isfinite(w[rq, cq]):
                    G.add_edge((r, c), (rq, cq), weight=0.5 * (w[r, c] + w[rq, cq]) * (diag_len if k % 2 else 1.0))
    return G


@pytest.mark.parametrize("heuristic", ["admissible", "none"])
def test_bidirectional_search_vs_networkx_and_the_one_sided_search(heuristic, monkeypatch):
    # a one-goal search over cells runs from both ends (search_bidir.bidirectional): the same
    # cost as networkx's Dijkstra and as the one-sided search, and a route of real moves
    # that sums to it; thin and holed grids, free cells, neighbours, unreachable goals,
    # tiny turns
    import ompl_field.search_bidir as S

    both = S.BIDIRECTIONAL_SOURCES
    met = 0
    for seed in range(60):
        rng = np.random.default_rng(seed)
        rows, cols = int(rng.integers(1, 14)), int(rng.integers(2, 14))
        w = rng.uniform(0.5, 10.0, (rows, cols))
        if seed % 3 == 0:  # free cells: moves costing 0 (the route is then read back with parents)
            w[rng.random(w.shape) < 0.4] = 0.0
        w[rng.random(w.shape) < rng.uniform(0.0, 0.35)] = np.inf
        free = np.argwhere(np.isfinite(w))
        if len(free) < 2:
            continue
        s, g = (tuple(map(int, free[i])) for i in rng.choice(len(free), 2, replace=False))
        G = _grid_graph(w)
        try:
            want = nx.dijkstra_path_length(G, s, g)
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            want = math.inf
        monkeypatch.setattr(S, "BIDIR_CHUNK", int(rng.integers(1, 6)))  # short turns: many meetings to weigh
        monkeypatch.setattr(S, "BIDIRECTIONAL_SOURCES", both)
        res = grid_search(w, s, [g, g], heuristic=heuristic)
        monkeypatch.setattr(S, "BIDIRECTIONAL_SOURCES", frozenset())
        one = grid_search(w, s, [g], heuristic=heuristic)
        if math.isinf(want):
            assert np.isinf(res.costs).all() and res.paths == [None, None] and res.status == "exhausted", seed
            continue
        assert res.costs[0] == res.costs[1] == pytest.approx(want, rel=1e-12), seed
        assert one.costs[0] == pytest.approx(want, rel=1e-12), seed
        pr, pc, _ = res.paths[0]
        assert (pr[0], pc[0]) == s and (pr[-1], pc[-1]) == g, seed
        steps = [((int(a), int(b)), (int(c), int(d))) for a, b, c, d in zip(pr[:-1], pc[:-1], pr[1:], pc[1:])]
        assert all(G.has_edge(*e) for e in steps), seed
        assert sum(G.edges[e]["weight"] for e in steps) == pytest.approx(want, rel=1e-12), seed
        met += res.expansions < one.expansions
    assert met > 0  # (the bidirectional search did run, and closed fewer cells somewhere)


def test_bidirectional_stops_between_turns_and_on_the_stored_lattice_equals_networkx(monkeypatch):
    import ompl_field.search_bidir as S

    w = np.random.default_rng(1).uniform(1.0, 10.0, (30, 30))
    calls = []
    monkeypatch.setattr(S, "BIDIR_CHUNK", 50)
    res = grid_search(w, (0, 0), [(29, 29)], should_stop=lambda: calls.append(1) or len(calls) > 3)
    assert res.status == "timeout" and np.isinf(res.costs[0]) and res.paths == [None]
    assert 0 < res.expansions <= 3 * 50
    # the stored-lattice source (SRC_CUBE), backward side reading the reversed moves
    rng = np.random.default_rng(2)
    lat = np.full((8, 12, 12), np.inf)
    for k in range(8):
        ok = rng.random((12, 12)) < 0.8
        lat[k][ok] = rng.uniform(0.1, 5.0, ok.sum())  # asymmetric: the move back costs another amount
    G = nx.DiGraph()
    for k in range(8):
        for r, c in np.argwhere(np.isfinite(lat[k])):
            rq, cq = r + int(DR[k]), c + int(DC[k])
            if 0 <= rq < 12 and 0 <= cq < 12:
                G.add_edge((int(r), int(c)), (int(rq), int(cq)), weight=lat[k, r, c])
    for s, g in [((0, 0), (11, 11)), ((3, 9), (10, 1)), ((5, 5), (5, 6))]:
        want = nx.dijkstra_path_length(G, s, g)
        got = lattice_search(lat, s, [g], cell_size=1.0, h_a=0.1, h_b=0.0)
        assert got.costs[0] == pytest.approx(want, rel=1e-12)
        pr, pc, _ = got.paths[0]
        steps = list(zip(zip(pr[:-1].tolist(), pc[:-1].tolist()), zip(pr[1:].tolist(), pc[1:].tolist())))
        assert sum(G.edges[e]["weight"] for e in steps) == pytest.approx(want, rel=1e-12)


def test_bidirectional_search_meets_in_the_middle():
    # the two sides meet (the flags of the pages each side wrote let them see each other's
    # costs): a corner-to-corner query closes well under all the cells a one-sided search does
    import ompl_field.search_bidir as S

    w = np.random.default_rng(5).uniform(1.0, 10.0, (120, 120))
    both = grid_search(w, (0, 0), [(119, 119)])
    S_before = S.BIDIRECTIONAL_SOURCES
    try:
        S.BIDIRECTIONAL_SOURCES = frozenset()
        one = grid_search(w, (0, 0), [(119, 119)])
    finally:
        S.BIDIRECTIONAL_SOURCES = S_before
    assert both.costs[0] == pytest.approx(one.costs[0], rel=1e-12)
    assert both.expansions < 0.8 * one.expansions, (both.expansions, one.expansions)


def test_lazy_zeros_are_writable_zeros_of_the_type_asked():
    import mmap

    from ompl_field.search_store import LAZY_ZEROS_MIN_BYTES, lazy_zeros

    for n, dt in ((10, np.int64), (LAZY_ZEROS_MIN_BYTES // 4 + 3, np.uint32), (LAZY_ZEROS_MIN_BYTES, np.int64)):
        a = lazy_zeros(n, dt)
        assert a.shape == (n,) and a.dtype == dt and a.flags.writeable and a.flags.c_contiguous
        assert not a.any()
        a[-1] = 7
        assert a[-1] == 7 and a.sum() == 7
    assert isinstance(lazy_zeros(LAZY_ZEROS_MIN_BYTES, np.int64).base.obj, mmap.mmap)  # (not np.zeros)


def test_a_heading_search_store_puts_each_cells_costs_on_one_cache_line():
    # 8 int64 costs per cell: 64 bytes, on one line only if the array starts on one (a large
    # np.zeros starts 16 bytes past a page, so every cell's costs would span two lines)
    from ompl_field.search_store import CACHE_LINE, Store, aligned_zeros, lazy_zeros

    for n, dt in ((8 * 300_000, np.int64), (1000, np.int32), (5, np.uint8)):
        for a in (aligned_zeros(n, dt), lazy_zeros(n, dt, small_pages=False), lazy_zeros(n, dt, small_pages=True)):
            assert a.ctypes.data % CACHE_LINE == 0
            assert a.shape == (n,) and a.dtype == dt and not a.any()
    st = Store(8 * 300_000 + 1, [8 * 300_000], track=False, cover_cells=300_000)
    assert st.g.ctypes.data % CACHE_LINE == 0 and st.g.shape == (8 * 300_000 + 1,)


def test_turn_bits_hold_every_table_entry():
    # the kernel reads the turn table as one bit mask per arrival heading (up to 32 moves)
    from ompl_field._astar_kernel import turn_bits

    rng = np.random.default_rng(7)
    for nd in (8, 16, 32):
        table = rng.random((nd, nd)) < 0.5
        table[0, nd - 1] = True  # the highest bit
        bits = turn_bits(table, nd)
        assert bits.dtype == np.int64
        back = (bits[:, None] >> np.arange(nd)) & 1
        assert np.array_equal(back.astype(bool), table)
    assert not turn_bits(None, 8).any()

