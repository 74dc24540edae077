"""The paper's cell A* (ompl_field._paper_search): as written, against oracles and EnergyAStar."""

import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st

import ompl_field as of
from ompl_field._paper_search import paper_search
from ompl_field.errors import NoRouteError
from ompl_field.lattice import DC, DR
from ompl_field.physics import Physics
from ompl_field.planner import PAPER_BASELINES, plan_configs
from ompl_field.search import field_search, lattice_search
from ompl_field.turning import tightest_turn_m

# --------------------------------------------------------------------------- a junction
# 2 m cells, flat, large vehicle: only 0 and 45 degree turns are allowed (90 and 135 degree
# turns need larger cells, see test_turning_binds_below_these_cell_sizes). The road (cheap)
# reaches the junction J heading east; the only exit, X then Y then the goal, leaves J to
# the north-west, a 135 degree bend after the road. The soil loop reaches J from the
# south-east heading north-west: straight on. The road's cells P and A beside X cannot
# reach X and go on either (A -> X is a 90 degree bend, P -> X -> Y a 90 degree one).
ROAD = [(6, c) for c in range(1, 8)]
J, X, Y, GOAL, START = (6, 8), (5, 7), (4, 6), (3, 5), (6, 0)
LOOP = ([(7, 0), (8, 0)] + [(9 + i, 1 + i) for i in range(7)] + [(15, c) for c in range(8, 15)]
        + [(14, 15), (13, 15), (12, 14)] + [(11 - i, 13 - i) for i in range(5)])  # ends at (7, 9)
# Beside each diagonal step of the loop and the exit, one of the two cells round the corner
# it passes is soil too (no move passes between two impassable cells that share a corner,
# README "Departures"): the north-east side of the loop's south-east run, the north side of
# its north-west run and of (7, 9) -> J; (4, 7) beside X -> Y and (4, 5) beside Y -> the goal,
# each a dead end for anything but that step (from the road, X -> (4, 7) heads north and
# (4, 7) -> Y would turn 90 degrees).
SIDES = ([(8 + i, 1 + i) for i in range(7)] + [(15, 15)] + [(12 - i, 15 - i) for i in range(7)]
         + [(4, 7), (4, 5)])


def junction_field():
    lc = np.full((17, 18), 6)  # water
    for cell in LOOP + SIDES + [J, X, Y, GOAL, START]:
        lc[cell] = 2  # soil
    for cell in ROAD:
        lc[cell] = 1  # road
    return of.FieldModel.from_arrays(np.full(lc.shape, 100.0), lc, 2.0, name="junction")


def test_junction_fixture_is_what_it_says():
    f = junction_field()
    table = of.vehicle("large").allowed_turns(2.0, 6.0)
    assert [int(table[0, k]) for k in range(8)] == [1, 1, 0, 0, 0, 0, 0, 1]  # after E: E, NE, SE only
    passable = {tuple(c) for c in np.argwhere(f.passable)}
    near_x = {(X[0] + dr, X[1] + dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)} & passable
    assert near_x == {X, Y, J, (6, 6), (6, 7), (4, 7)}  # X: only J, Y, the road's last two cells and Y's side


def test_cheap_arrival_at_a_junction_forbids_the_only_exit():
    f = junction_field()
    a, b = f.cell_to_world(*START), f.cell_to_world(*GOAL)
    # the heading search under the paper's single-bend table finds the loop
    phys = Physics(f, of.vehicle("large"))
    res = field_search(phys, START, [GOAL], table=of.vehicle("large").allowed_turns(2.0, 6.0))
    rows, cols, _ = res.paths[0]
    cells = list(zip(rows.tolist(), cols.tolist()))
    assert (7, 9) in cells and (12, 14) in cells and not set(ROAD) & set(cells)  # the loop, not the road
    xs, ys = f.cell_to_world(rows, cols)
    assert tightest_turn_m(xs, ys) < of.vehicle("large").min_turning_radius_m
    # (its bends on successive 2 m cells compound: the turning model at 2 m refuses the loop)
    with pytest.raises(NoRouteError, match="straight run of 5.76 m"):
        plan_configs(f, "large", a, b, ["energy-astar"])
    for name in ("paper-astar", "paper-astar-no-landcover", "paper-astar-no-terrain"):
        with pytest.raises(NoRouteError, match="no route for vehicle large"):
            plan_configs(f, "large", a, b, [name])
    # both readings of "added to the list of impassable nodes" miss it
    with pytest.raises(NoRouteError):
        plan_configs(f, "large", a, b, [("cell-move", PAPER_BASELINES["paper-astar"].replace(bend="move"))])
    # and so does the cell search with the admissible heuristic: J closes with the road's arrival
    lat = Physics(f, of.vehicle("large")).lattice("energy")
    table = of.vehicle("large").allowed_turns(2.0, 6.0)
    res = paper_search(lat.cost, START, GOAL, cell_size=2.0, allowed=table, heuristic="none")
    assert res.status == "exhausted" and res.costs[0] == math.inf and res.extra["blocked_cells"] >= 1
    free = paper_search(lat.cost, START, GOAL, cell_size=2.0, heuristic="none")  # no turning rule
    r, c, h = free.paths[0]
    cells = list(zip(r.tolist(), c.tolist()))
    assert cells[1:4] == ROAD[:3] and X in cells and not obeys(table, h)  # the road, then a sharp bend


# --------------------------------------------------------------------------- hand-made arrays
def line_costs(rows, cols, value=1.0):
    """Every move of a rows x cols grid costs ``value`` times its length in cells."""
    cost = np.full((8, rows, cols), np.inf)
    for k in range(8):
        for r in range(rows):
            for c in range(cols):
                if 0 <= r + DR[k] < rows and 0 <= c + DC[k] < cols:
                    cost[k, r, c] = value * (math.sqrt(2.0) if k % 2 else 1.0)
    return cost


def test_bend_blocks_the_child_cell_or_only_the_move():
    # 3 x 3; after the first move only straight on, or NE -> E. The start (1, 0) moves E to
    # (1, 1) (cost 1) or NE to (0, 1) (sqrt 2). (1, 1) is expanded first and refuses its
    # bend E -> NE to the goal (0, 2); (0, 1) could go on NE -> E to it. Blocking the cell
    # stops that; refusing only the move does not.
    cost = line_costs(3, 3)
    table = np.eye(8, dtype=bool)
    table[1, 0] = True
    for k in range(8):
        cost[k, 1, 0] = np.inf if k != 0 else 1.0  # the start moves east only
    cost[1, 1, 0] = 2.0 ** 0.5  # ... or north-east to (0, 1)
    cell = paper_search(cost, (1, 0), (0, 2), cell_size=1.0, allowed=table, bend="cell", heuristic="none")
    move = paper_search(cost, (1, 0), (0, 2), cell_size=1.0, allowed=table, bend="move", heuristic="none")
    # (1, 1) is expanded before (0, 1) (cost 1 < sqrt 2) and refuses its NE bend to (0, 2)
    assert cell.costs[0] == math.inf and cell.extra["blocked_cells"] >= 1
    r, c, h = move.paths[0]
    assert move.costs[0] == pytest.approx(2.0 ** 0.5 + 1.0)
    assert list(zip(r.tolist(), c.tolist())) == [(1, 0), (0, 1), (0, 2)] and h.tolist() == [1, 1, 0]
    heading = lattice_search(cost, (1, 0), [(0, 2)], cell_size=1.0, allowed=table)
    assert heading.costs[0] == pytest.approx(move.costs[0])


def test_ties_go_first_in_first_out():
    # 2 x 3 grid, uniform costs, no heuristic: (0, 0) -> (1, 2) east then south-east, or
    # south-east then east, both 1 + sqrt 2. (0, 1) is generated (E) and expanded before
    # (1, 1), so it sets the goal's parent; (1, 1)'s equal cost does not replace it
    cost = line_costs(2, 3)
    res = paper_search(cost, (0, 0), (1, 2), cell_size=1.0, heuristic="none")
    assert res.costs[0] == pytest.approx(1.0 + 2.0 ** 0.5)
    assert [(int(r), int(c)) for r, c in zip(*res.paths[0][:2])] == [(0, 0), (0, 1), (1, 2)]


def test_trivial_timeout_and_bad_input():
    cost = line_costs(3, 3)
    assert paper_search(cost, (1, 1), (1, 1), cell_size=1.0).costs[0] == 0.0
    assert paper_search(cost, (0, 0), (2, 2), cell_size=1.0, should_stop=lambda: True).status == "timeout"
    stops = iter([False, True])
    assert paper_search(cost, (0, 0), (2, 2), cell_size=1.0, chunk=1,
                        should_stop=lambda: next(stops)).status == "timeout"
    with pytest.raises(ValueError, match="bend must be one of cell, move, got 'x'"):
        paper_search(cost, (0, 0), (2, 2), cell_size=1.0, bend="x")
    with pytest.raises(ValueError, match="heuristic must be one of"):
        paper_search(cost, (0, 0), (2, 2), cell_size=1.0, heuristic="octile")
    with pytest.raises(ValueError, match=r"goal cell \(3, 0\) is outside the 3x3 grid"):
        paper_search(cost, (0, 0), (3, 0), cell_size=1.0)
    with pytest.raises(ValueError, match="allowed must be an 8x8 table"):
        paper_search(cost, (0, 0), (2, 2), cell_size=1.0, allowed=np.ones((4, 4), bool))


def test_planner_options_are_checked():
    f = junction_field()
    ss = of.make_setup(f, "medium", f.cell_to_world(*START), f.cell_to_world(*GOAL))
    si = ss.getSpaceInformation()
    with pytest.raises(of.FieldError, match="search must be one of heading, cell, got 'x'"):
        of.EnergyAStar(si, search="x")
    with pytest.raises(of.FieldError, match="bend must be one of cell, move"):
        of.EnergyAStar(si, search="cell", bend="child")
    with pytest.raises(of.FieldError, match="heuristic 'distance' .* needs the planar or surface objective"):
        of.EnergyAStar(si, search="cell", heuristic="distance")
    with pytest.raises(of.FieldError, match="heuristic must be one of 'admissible', 'paper' with search='heading'"):
        of.EnergyAStar(si, heuristic="distance")


# --------------------------------------------------------------------------- oracles
def random_field(seed, n=9, cell_size=90.0):
    """Small seeded terrain with water obstacles and steep bits."""
    rng = np.random.default_rng(seed)
    z = (np.cumsum(rng.normal(0, 6, (n, n)), axis=0) + np.cumsum(rng.normal(0, 6, (n, n)), axis=1)) * cell_size / 10
    lc = rng.choice([1, 2, 3, 4, 5], size=(n, n))
    lc[rng.random((n, n)) < 0.15] = 6
    return of.FieldModel.from_arrays(z, lc, cell_size)


def networkx_cell_cost(phys, start, goal):
    """Dijkstra by networkx over cells: the lattice's moves, the start's stance check."""
    lat = phys.lattice("energy").cost
    rows, cols = phys.field.shape
    G = nx.DiGraph()
    ok0 = phys.start_headings(start)
    for r in range(rows):
        for c in range(cols):
            for k in range(8):
                if np.isfinite(lat[k, r, c]) and ((r, c) != start or ok0[k]):
                    G.add_edge((r, c), (r + DR[k], c + DC[k]), weight=lat[k, r, c])
    try:
        return nx.dijkstra_path_length(G, start, goal)
    except (nx.NetworkXNoPath, nx.NodeNotFound):
        return math.inf


def cell_search(phys, start, goal, heuristic, table):
    lat = phys.lattice("energy")
    f = phys.field
    ok0 = phys.start_headings(start)
    return paper_search(lat.cost, start, goal, cell_size=f.cell_size, allowed=table, heuristic=heuristic,
                        z=f.z_filled, h_a=lat.h_a, h_b=lat.h_b, start_allowed=ok0)


def obeys(table, heads):
    return all(table[a, b] for a, b in zip(heads[1:-1], heads[2:]))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), vname=st.sampled_from(["medium", "large"]))
@example(seed=0, vname="large")
def test_cell_search_with_admissible_heuristic_equals_networkx_without_a_binding_turn_rule(seed, vname):
    # at 90 m the rule forbids only U-turns, which a cell search never needs (the parent is closed)
    f = random_field(seed)
    veh = of.vehicle(vname)
    table = veh.allowed_turns(f.cell_size, 6.0)
    assert int((~table).sum()) == 8
    phys = Physics(f, veh)
    cells = [tuple(int(v) for v in c) for c in np.argwhere(f.passable)]
    rng = np.random.default_rng(seed)
    for _ in range(3):
        s, g = (cells[i] for i in rng.choice(len(cells), 2, replace=False))
        res = cell_search(phys, s, g, "admissible", table)
        ref = networkx_cell_cost(phys, s, g)
        assert res.costs[0] == pytest.approx(ref, rel=1e-9) if math.isfinite(ref) else res.costs[0] == math.inf


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), vname=st.sampled_from(["medium", "large"]),
       cell_size=st.sampled_from([2.0, 6.0, 90.0]))
@example(seed=0, vname="large", cell_size=6.0)
def test_paper_heuristic_is_never_cheaper_than_energy_astar_and_obeys_the_turn_rule(seed, vname, cell_size):
    f = random_field(seed, cell_size=cell_size)
    veh = of.vehicle(vname)
    table = veh.allowed_turns(cell_size, 6.0)
    phys = Physics(f, veh)
    lat = phys.lattice("energy")
    cells = [tuple(int(v) for v in c) for c in np.argwhere(f.passable)]
    rng = np.random.default_rng(seed)
    for _ in range(3):
        s, g = (cells[i] for i in rng.choice(len(cells), 2, replace=False))
        ok0 = phys.start_headings(s)
        ours = lattice_search(lat.cost, s, [g], cell_size=cell_size, z=f.z_filled, allowed=table,
                              h_a=lat.h_a, h_b=lat.h_b, start_allowed=ok0)
        for bend in ("cell", "move"):
            res = paper_search(lat.cost, s, g, cell_size=cell_size, allowed=table, bend=bend, heuristic="paper",
                               start_allowed=ok0)
            assert res.costs[0] >= ours.costs[0] * (1 - 1e-12)
            if res.paths[0] is not None:
                r, c, h = res.paths[0]
                assert obeys(table, h)
                moves = sum(lat.cost[k, a, b] for k, a, b in zip(h[1:], r[:-1], c[:-1]))
                assert moves == pytest.approx(res.costs[0], rel=1e-12)


def test_paper_configurations_run_the_cell_search_and_today_s_under_its_own_name():
    demo300 = of.datasets.demo_field(300.0)
    pts = of.datasets.demo_points(demo300)
    rs = {n: r for n, r, _ in plan_configs(demo300, "medium", pts["D"], pts["F"],
                                           ["traditional-astar", "traditional-astar-3d", "paper-astar",
                                            "paper-astar-heading", "energy-astar"])}
    assert {n for n, c in PAPER_BASELINES.items() if c.search == "cell"} == {
        "traditional-astar", "traditional-astar-3d", "paper-astar-no-terrain", "paper-astar-no-landcover",
        "paper-astar"}
    assert rs["energy-astar"].energy_j <= min(r.energy_j for r in rs.values()) * (1 + 1e-12)
    assert all(r.turn_violations == 0 for n, r in rs.items() if not n.startswith("traditional"))


def test_demo_window_where_medium_and_large_differ_because_of_turning():
    # datasets.TURNING_WINDOW at 6 m (README, "Where the turning rule binds")
    f, pts = of.datasets.demo_turning_window(6.0)
    assert f.shape == (150, 150) and np.isfinite(f.elevation).all()
    free = PAPER_BASELINES["energy-astar"].replace(turning=False)
    per_weight = {}
    for v in ("medium", "large"):
        (_, ours, _), (_, relaxed, _) = plan_configs(f, v, pts["S"], pts["T"], ["energy-astar", ("free", free)])
        w = of.vehicle(v).weight_n
        per_weight[v] = (ours.energy_j / w, relaxed.energy_j / w, ours)
        assert ours.turn_violations == ours.slope_violations == 0
        assert ours.tightest_turn_m >= of.vehicle(v).min_turning_radius_m * (1 - 1e-9)  # drivable
    (m, m_free, mr), (la, la_free, lr) = per_weight["medium"], per_weight["large"]
    assert m_free == pytest.approx(la_free, rel=1e-9)  # without the rule: the same optimum (slopes do not bind)
    # that optimum obeys the medium's ring rule bend by bend, but two of its 90 deg corners
    # on successive cells fillet at 3 m < 5.28 m: with the run counters the medium pays a little
    assert m_free * (1 + 1e-6) < m < m_free * 1.005
    assert la > la_free * 1.005                        # the large pays > 0.5 % to avoid 90s
    assert mr.turn_counts["90"] > 0 and lr.turn_counts["90"] == 0
    with pytest.raises(NoRouteError):  # and the paper's cell search closes itself in
        plan_configs(f, "large", pts["S"], pts["T"], ["paper-astar"])


def test_cell_search_honours_the_termination_condition():
    import ompl.base as ob

    from ompl_field._paper_search import field_cell_search

    f = junction_field()
    phys = Physics(f, of.vehicle("large"))
    res = field_cell_search(phys, START, GOAL, should_stop=lambda: True, reuse_lattice=False)
    assert res.status == "timeout" and res.extra["stopped_in"] == "lattice"
    ss = of.make_setup(f, "medium", f.cell_to_world(*START), f.cell_to_world(*GOAL))
    p = of.EnergyAStar.baseline(ss.getSpaceInformation(), "paper-astar", chunk=1)
    ss.setPlanner(p)
    ss.setup()
    assert p.solve(ob.timedPlannerTerminationCondition(0.0)).getStatus() == ob.PlannerStatus.TIMEOUT
    assert p.last_result.status == "timeout"
    ss.clear()
    ss.solve(10.0)  # at 2 m the medium vehicle too turns 45 degrees at most: no route either
    assert p.last_result.extra["search"] == "cell" and p.last_result.status == "exhausted"
    assert not ss.haveExactSolutionPath()
