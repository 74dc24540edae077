"""The search on the 16- and 32-move sets is optimal over its move set (issue 12): networkx
on the explicit (cell, heading) graph of the same moves, costs and turn table."""

import math

import networkx as nx
import numpy as np
import pytest

import ompl_field as of
from ompl_field.physics import move_cost_grid
from ompl_field.lattice import move_set
from ompl_field.physics import Physics
from ompl_field.search import field_search

from conftest import random_field


def oracle(phys, n, table, start, goal):
    """networkx Dijkstra over (cell, arrival heading) with every move of the n-move set
    priced by the segment physics (tests/test_segment_kernel.py pins it to Physics.cost)."""
    cost = move_cost_grid(phys, n)  # (n, rows, cols)
    dr, dc = move_set(n)[:2]
    rows, cols = phys.field.shape
    G = nx.DiGraph()
    ok0 = phys.start_headings(start, n)
    for k in range(n):
        if ok0[k] and np.isfinite(cost[k, start[0], start[1]]):
            G.add_edge("S", (start[0] + dr[k], start[1] + dc[k], k), weight=cost[k, start[0], start[1]])
    for r in range(rows):
        for c in range(cols):
            for k in range(n):
                if not np.isfinite(cost[k, r, c]):
                    continue
                for h in range(n):
                    if table[h, k]:
                        G.add_edge((r, c, h), (r + dr[k], c + dc[k], k), weight=cost[k, r, c])
    for h in range(n):
        G.add_edge((goal[0], goal[1], h), "T", weight=0.0)
    try:
        return nx.dijkstra_path_length(G, "S", "T"), cost
    except (nx.NetworkXNoPath, nx.NodeNotFound):
        return math.inf, cost


@pytest.mark.parametrize("n, seeds", [(16, range(40)), (32, range(12))])
def test_search_on_larger_move_sets_equals_networkx(n, seeds):
    reachable = 0
    for seed in seeds:
        f = random_field(seed, n=9, water=0.12)
        veh = of.vehicle("large" if seed % 2 else "medium")
        phys = Physics(f, veh)
        table = veh.allowed_turns(f.cell_size, 6.0, moves=n)
        if seed % 3 == 0:  # a binding table: straight on and the two nearest headings only
            h = np.arange(n)
            table = np.abs((h[None, :] - h[:, None] + n // 2) % n - n // 2) <= 1
        cells = np.argwhere(f.passable)
        rng = np.random.default_rng(seed)
        s, g = (tuple(map(int, v)) for v in cells[rng.choice(len(cells), 2, replace=False)])
        want, cost = oracle(phys, n, table, s, g)
        for kw in (dict(), dict(relax=False), dict(costs="lattice")):
            res = field_search(phys, s, [g], moves=n, table=table, **kw)
            got = res.costs[0]
            if math.isinf(want):
                assert math.isinf(got), (seed, kw)
                continue
            assert got == pytest.approx(want, rel=1e-9), (seed, kw)
            rows, cols, heads = res.paths[0]
            assert (rows[0], cols[0]) == s and (rows[-1], cols[-1]) == g
            assert table[heads[1:-1], heads[2:]].all(), (seed, kw)  # the route obeys the n-move turn table
            moves = [cost[heads[i + 1], rows[i], cols[i]] for i in range(len(rows) - 1)]
            assert sum(moves) == pytest.approx(want, rel=1e-9), (seed, kw)
        reachable += not math.isinf(want)
    assert reachable >= len(seeds) // 2


def test_larger_move_sets_never_cost_more_than_the_paper_moves():
    # the 16-set contains the 8 paper moves and its turn table restricted to them is the
    # 8-move table (tests/test_move_sets.py): its optimum is never dearer; 32 contains 16
    f = of.datasets.demo_field(300.0)
    pts = of.datasets.demo_points(f)
    phys = Physics(f, of.vehicle("medium"))
    for a, b in (("A", "B"), ("C", "E"), ("D", "H")):
        s, g = f.world_to_cell(*pts[a]), f.world_to_cell(*pts[b])
        e8, e16, e32 = (field_search(phys, s, [g], moves=n).costs[0] for n in (8, 16, 32))
        assert e16 <= e8 * (1 + 1e-12) and e32 <= e16 * (1 + 1e-12), (a, b, e8, e16, e32)


def test_energy_astar_with_16_moves_gives_a_valid_path():
    f = of.datasets.demo_field(300.0)
    pts = of.datasets.demo_points(f)
    ss = of.make_setup(f, "medium", pts["A"], pts["B"])
    p = of.EnergyAStar(ss.getSpaceInformation(), moves=16)
    ss.setPlanner(p)
    assert ss.solve(120.0)
    path = ss.getSolutionPath()
    si = ss.getSpaceInformation()
    states = [path.getState(i) for i in range(path.getStateCount())]
    assert all(si.isValid(st) for st in states)
    assert all(si.checkMotion(a, b) for a, b in zip(states, states[1:]))
    assert p.last_cost == pytest.approx(p.lattice_cost, rel=1e-9)  # motionCost of each long move = its lattice cost
    with pytest.raises(of.errors.FieldError, match="moves must be one of 8, 16, 32"):
        of.EnergyAStar(ss.getSpaceInformation(), moves=12)
