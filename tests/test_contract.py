"""The OMPL planner contract (issue 9, "Planning and the OMPL contract"): every direction
plans, asymmetric objectives say so, the termination condition is honoured at every
stage, the start has no heading for every planner, one number for one path, seeds seed.

No test depends on wall-clock speed: termination conditions count their calls."""

import json
import math
import subprocess
import sys
import textwrap

import networkx as nx
import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou
import pytest

import ompl_field as of
from ompl_field import physics as physics_mod
from ompl_field import benchmark as bench
from ompl_field.benchmark import run_benchmark
from ompl_field.physics import DC, DR, UX, UY, Physics
from ompl_field.search import lattice_search


def rough_field(seed, n=15, cell=10.0):
    """Seeded terrain with water and steep bits, as tests/test_astar.py's random_field."""
    rng = np.random.default_rng(seed)
    z = np.cumsum(rng.normal(0, 1.5, (n, n)), axis=0) + np.cumsum(rng.normal(0, 1.5, (n, n)), axis=1)
    lc = rng.choice([1, 2, 3, 4, 5], size=(n, n))
    lc[rng.random((n, n)) < 0.12] = 6
    return z, lc


def heading_distances(phys, table, start):
    """networkx Dijkstra on the explicit (cell, heading) graph (as in tests/test_astar.py):
    least energy from ``start`` (no arrival heading; its first move obeys the vehicle's
    stance there) to every cell, over its arrival headings."""
    rows, cols = phys.field.shape
    lat = phys.lattice("energy").cost
    G = nx.DiGraph()
    r0, c0 = start
    ok0 = phys._state_ok_cells(np.full(8, r0), np.full(8, c0), UX, UY)
    for k in range(8):
        if ok0[k] and np.isfinite(lat[k, r0, c0]):
            G.add_edge("S", (r0 + DR[k], c0 + DC[k], k), weight=lat[k, r0, c0])
    for r in range(rows):
        for c in range(cols):
            for h in range(8):
                for k in range(8):
                    if table[h, k] and np.isfinite(lat[k, r, c]):
                        G.add_edge((r, c, h), (r + DR[k], c + DC[k], k), weight=lat[k, r, c])
    dist = nx.single_source_dijkstra_path_length(G, "S")
    out = {}
    for node, d in dist.items():
        if node != "S":
            out[node[:2]] = min(out.get(node[:2], math.inf), d)
    return out


def counter(stop_at=None):
    """A termination condition that says stop on its ``stop_at``-th call (never: None)."""
    calls = [0]

    def fn():
        calls[0] += 1
        return stop_at is not None and calls[0] >= stop_at

    return fn, calls


def solve(ss, planner=None, ptc=None):
    p = planner or of.EnergyAStar(ss.getSpaceInformation())
    ss.setPlanner(p)
    status = ss.solve(ptc if ptc is not None else ob.PlannerTerminationCondition(counter()[0]))
    return p, status.getStatus()


# ------------------------------------------------------------------ 1. every direction

def test_every_direction_plans_with_the_optimal_energy():
    z, lc = rough_field(3)
    n, c = 15, 7
    goals = [(c + 6 * int(DR[k]), c + 6 * int(DC[k])) for k in range(8)]  # E, NE, N, NW, W, SW, S, SE
    rng = np.random.default_rng(9)
    for _ in range(12):
        a = rng.uniform(-math.pi, math.pi)
        goals.append((int(round(c - 6.5 * math.sin(a))), int(round(c + 6.5 * math.cos(a)))))
    goals.append((c, 0))  # the west edge, same row
    for r, cc in goals + [(c, c)]:
        lc[r, cc] = 2  # soil: start and goals passable
    f = of.FieldModel.from_arrays(z, lc, 10.0)
    veh = of.vehicle("medium")
    want = heading_distances(Physics(f, veh), veh.allowed_turns(10.0, 6.0), (c, c))
    start = f.cell_to_world(c, c)
    west = reached = 0
    for g in goals:
        ss = of.make_setup(f, veh, start, f.cell_to_world(*g))
        yaw = ss.field_problem.start_yaw
        assert -math.pi <= yaw < math.pi, (g, yaw)
        west += g[0] == c and g[1] < c
        p, st = solve(ss)
        if math.isinf(want.get(g, math.inf)):
            assert st == ob.PlannerStatus.INFEASIBLE, g
            continue
        assert st == ob.PlannerStatus.EXACT_SOLUTION, (g, p.last_message)
        assert p.last_cost == pytest.approx(want[g], rel=1e-9), g
        reached += 1
    assert west >= 2 and reached >= 15  # due west (compass) and the west edge; real routes


def test_a_given_start_yaw_is_brought_into_so2_range():
    f = of.FieldModel.from_arrays(np.zeros((5, 5)), np.full((5, 5), 2), 10.0)
    x, y = f.cell_to_world(2, 2)
    for yaw, want in ((math.pi, -math.pi), (3 * math.pi / 2, -math.pi / 2), (-5 * math.pi / 4, 3 * math.pi / 4)):
        ss = of.make_setup(f, "medium", (x, y, yaw), f.cell_to_world(2, 0))
        assert ss.field_problem.start_yaw == pytest.approx(want, abs=1e-12)
        assert solve(ss)[1] == ob.PlannerStatus.EXACT_SOLUTION


# ------------------------------------------------------------------ 2. symmetry

@pytest.mark.parametrize("space", ["lattice", "dubins"])
def test_only_straight_distance_objectives_call_themselves_symmetric(space):
    f = of.datasets.synthetic_field(8, 8, cell_size=30.0, seed=1, relief_m=10.0)
    a, b = f.cell_to_world(1, 1), f.cell_to_world(6, 6)
    for name in of.OBJECTIVES:
        obj = of.make_setup(f, "medium", a, b, objective=name, space=space).getOptimizationObjective()
        assert obj.isSymmetric() == (space == "lattice" and name in ("planar", "surface")), name


def test_rrtstar_best_cost_is_the_cost_of_its_path_under_the_energy_objective():
    # RRT* reuses one direction's motion cost for the other when the objective says it is
    # symmetric; the binding must dispatch the Python isSymmetric override for this to hold
    f = of.datasets.synthetic_field(16, 16, cell_size=30.0, seed=7, relief_m=60.0)
    pts = of.datasets.demo_points(f)
    ss = of.make_setup(f, "medium", pts["A"], pts["B"])
    rrt = og.RRTstar(ss.getSpaceInformation())
    seen = {"first": None, "calls": 0}

    def stop():  # 100 iterations after the first solution (rewiring happens), at most 3000
        seen["calls"] += 1
        if seen["first"] is None and math.isfinite(rrt.bestCost().value()):
            seen["first"] = seen["calls"]
        return seen["calls"] >= 3000 or (seen["first"] is not None and seen["calls"] >= seen["first"] + 100)

    ss.setPlanner(rrt)
    ss.solve(ob.PlannerTerminationCondition(stop))
    assert ss.haveExactSolutionPath()
    obj = ss.getOptimizationObjective()
    assert rrt.bestCost().value() == pytest.approx(ss.getSolutionPath().cost(obj).value(), rel=1e-6)


