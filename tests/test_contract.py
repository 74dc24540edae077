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
from conftest import counter_graph, heading_graph
from ompl_field import physics as physics_mod
from ompl_field import benchmark as bench
from ompl_field.benchmark import run_benchmark
from ompl_field.physics import DC, DR, Physics
from ompl_field.search import lattice_search


def rough_field(seed, n=15, cell=10.0):
    """Seeded terrain with water and steep bits, as tests/test_search.py's random_field."""
    rng = np.random.default_rng(seed)
    z = np.cumsum(rng.normal(0, 1.5, (n, n)), axis=0) + np.cumsum(rng.normal(0, 1.5, (n, n)), axis=1)
    lc = rng.choice([1, 2, 3, 4, 5], size=(n, n))
    lc[rng.random((n, n)) < 0.12] = 6
    return z, lc


def heading_distances(phys, table, start):
    """networkx Dijkstra on the explicit (cell, heading) graph (as in tests/test_search.py),
    with the run since the last bend in the state where the run counters bind:
    least energy from ``start`` (no arrival heading; its first move obeys the vehicle's
    stance there) to every cell, over its arrival headings."""
    from ompl_field.fillet import counters_bind

    # where two bends the ring table allows on successive cells fillet below r_min, the
    # planner's lattice counts the straight run since the last bend (ompl_field.run_counters)
    if counters_bind(table, phys.vehicle.min_turning_radius_m, phys.field.cell_size):
        G = counter_graph(phys, table, start)
    else:
        G = heading_graph(phys, table, start)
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


def solve(ss, planner=None, ptc=None, **options):
    p = planner or of.EnergyAStar(ss.getSpaceInformation(), **options)
    ss.setPlanner(p)
    status = ss.solve(ptc if ptc is not None else ob.PlannerTerminationCondition(counter()[0]))
    return p, status.getStatus()


# ------------------------------------------------------------------ 1. every direction

def test_every_direction_plans_with_the_optimal_energy():
    z, lc = rough_field(3)
    c = 7  # the centre of the 15 x 15 field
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


# ------------------------------------------------------------------ 3. termination condition

def test_lattice_build_stops_when_told_and_keeps_nothing(monkeypatch):
    monkeypatch.setattr(physics_mod, "LATTICE_BLOCK_CELLS", 40)  # two rows of 20 per block: 80 blocks
    physics_mod.clear_lattice_cache()
    z, lc = rough_field(4, n=20)
    f = of.FieldModel.from_arrays(z, lc, 10.0)
    phys = Physics(f, of.vehicle("medium"))
    for stop_at in (1, 5, 80):
        fn, calls = counter(stop_at)
        assert phys.lattice("energy", should_stop=fn) is None
        assert calls[0] == stop_at  # it stopped at once, before the next block
        assert phys.held_lattices == () and physics_mod.lattice_cache_info().lattices == 0
    fn, calls = counter()
    lat = phys.lattice("energy", should_stop=fn)
    assert calls[0] == 80
    assert np.array_equal(lat.cost, Physics(f, of.vehicle("medium")).lattice("energy", cache=False).cost)
    assert phys.lattice("energy", should_stop=lambda: True) is lat  # held: nothing to build, nothing to stop
    fresh = phys.lattice("energy", cache=False)
    assert fresh is not lat and np.array_equal(fresh.cost, lat.cost)


def test_solve_stopped_while_building_returns_timeout_and_a_later_solve_is_right(monkeypatch):
    monkeypatch.setattr(physics_mod, "LATTICE_BLOCK_CELLS", 15)  # one row per block: 120 blocks
    physics_mod.clear_lattice_cache()
    z, lc = rough_field(5)
    lc[2, 2] = lc[12, 11] = 2
    f = of.FieldModel.from_arrays(z, lc, 10.0)
    ss = of.make_setup(f, "medium", f.cell_to_world(2, 2), f.cell_to_world(12, 11))
    fn, calls = counter(3)
    p, st = solve(ss, ptc=ob.PlannerTerminationCondition(fn), costs="lattice")
    assert st == ob.PlannerStatus.TIMEOUT
    assert calls[0] == 3 and p.last_result.status == "timeout" and p.last_result.extra["stopped_in"] == "lattice"
    assert p.last_cost is None and p.lattice_cost is None and not ss.haveSolutionPath()
    # nothing poisoned
    assert ss.field_problem.physics.held_lattices == () and physics_mod.lattice_cache_info().lattices == 0
    ss.clear()
    fn, calls = counter()
    p, st = solve(ss, p, ob.PlannerTerminationCondition(fn))
    assert st == ob.PlannerStatus.EXACT_SOLUTION and calls[0] >= 120
    veh = of.vehicle("medium")
    want = heading_distances(Physics(f, veh), veh.allowed_turns(10.0, 6.0), (2, 2))[(12, 11)]
    assert p.last_cost == pytest.approx(want, rel=1e-9)


def test_an_infinite_time_limit_never_stops():
    # regression: plan_configs(..., time_limit=inf) (the CLI's --time inf) handed inf to
    # SimpleSetup.solve; OMPL's timed condition overflows and says stop at its first check,
    # so a search longer than a few milliseconds came back "no route within inf s". The
    # 12x12 search of test_an_infinite_time_limit_means_no_limit often ends before that
    # check (it caught the bug in about one run of four); this one cannot.
    from ompl_field.planner import plan_configs

    f = of.datasets.synthetic_field(200, 200, cell_size=30.0, seed=1)
    cells = np.argwhere(f.passable)
    physics_mod.clear_lattice_cache()  # the lattice build is the first stage that checks
    (name, route, _), = plan_configs(f, "medium", f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1]),
                                     ["energy-astar"], math.inf)
    assert name == "energy-astar" and route.energy_j > 0


def test_every_stage_of_the_search_stops_when_told():
    # a turn table that binds sends the search through every stage: relaxation, backward
    # cost-to-go (on the forward lattice read in reverse), heading search
    h = np.arange(8)
    tight = np.abs((h[None, :] - h[:, None] + 4) % 8 - 4) <= 1
    veh = of.vehicle("large")
    for seed in range(200):
        z, lc = rough_field(seed, n=9)
        f = of.FieldModel.from_arrays(z, lc, 10.0)
        lat = Physics(f, veh).lattice("energy")
        cells = np.argwhere(f.passable)
        s, g = (tuple(map(int, c)) for c in cells[np.random.default_rng(seed).choice(len(cells), 2, replace=False)])
        kw = dict(cell_size=10.0, z=f.z_filled, allowed=tight, h_a=lat.h_a, h_b=lat.h_b)
        full = lattice_search(lat.cost, s, [g], **kw)
        if full.extra.get("heading_goals") and np.isfinite(full.costs[0]):
            break
    else:
        pytest.fail("no terrain needed the heading search")
    for chunk in (10 ** 9, 7):
        fn, calls = counter()
        done = lattice_search(lat.cost, s, [g], should_stop=fn, chunk=chunk, **kw)
        assert done.status == "done" and done.costs[0] == full.costs[0]
        total = calls[0]
        # one chunk per search: before the relaxation, before the backward search, before
        # the heading search
        assert total >= 3
        for stop_at in range(1, total + 1):
            fn, calls = counter(stop_at)
            res = lattice_search(lat.cost, s, [g], should_stop=fn, chunk=chunk, **kw)
            assert res.status == "timeout" and calls[0] == stop_at, (chunk, stop_at)


def test_fresh_and_cleared_planners_have_every_attribute():
    f = of.FieldModel.from_arrays(np.zeros((6, 6)), np.full((6, 6), 2), 10.0)
    ss = of.make_setup(f, "medium", f.cell_to_world(1, 1), f.cell_to_world(4, 4))
    p = of.EnergyAStar(ss.getSpaceInformation())
    fresh = (p.last_cost, p.lattice_cost, p.last_result, p.last_message)
    assert fresh == (None, None, None, "")
    p, st = solve(ss, p)
    assert st == ob.PlannerStatus.EXACT_SOLUTION and p.last_cost > 0 and p.lattice_cost > 0
    ss.clear()  # SimpleSetup::clear -> Planner::clear, dispatched to Python
    assert (p.last_cost, p.lattice_cost, p.last_result, p.last_message) == fresh
    p, st = solve(ss, p)
    p.clear()
    assert (p.last_cost, p.lattice_cost, p.last_result, p.last_message) == fresh
    # a failed solve after a good one keeps nothing of the good one
    lc = np.full((6, 6), 2)
    lc[:, 3] = 6  # a river
    wet = of.FieldModel.from_arrays(np.zeros((6, 6)), lc, 10.0)
    ss = of.make_setup(wet, "medium", wet.cell_to_world(1, 1), wet.cell_to_world(4, 1))
    p, st = solve(ss)
    assert st == ob.PlannerStatus.EXACT_SOLUTION and p.last_cost > 0
    si = ss.getSpaceInformation()
    pdef = ob.ProblemDefinition(si)
    s, g = si.allocState(), si.allocState()
    for st_, (x, y) in ((s, wet.cell_to_world(1, 1)), (g, wet.cell_to_world(4, 4))):  # across the river
        st_.setX(float(x))
        st_.setY(float(y))
        st_.setYaw(0.0)
    pdef.setStartAndGoalStates(s, g, 1.0)
    p.setProblemDefinition(pdef)
    assert p.solve(ob.PlannerTerminationCondition(counter()[0])).getStatus() == ob.PlannerStatus.INFEASIBLE
    assert p.last_cost is None and p.lattice_cost is None and p.last_result.status == "exhausted"
    assert "no route" in p.last_message


def test_benchmark_builds_the_lattice_inside_every_run(monkeypatch, tmp_path):
    # EnergyAStar computes move costs in the kernel (nothing to build or carry between
    # runs); the paper's cell search stores them: each timed run builds its own
    builds = []
    real = Physics._build_lattice

    def counting(self, *a, **kw):
        builds.append(a[0] if a else kw.get("kind"))
        return real(self, *a, **kw)

    monkeypatch.setattr(Physics, "_build_lattice", counting)
    physics_mod.clear_lattice_cache()
    f = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=5, relief_m=40.0)
    cells = np.argwhere(f.passable)
    ss = of.make_setup(f, "medium", f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1]))
    solve(ss, costs="lattice")
    solve(ss, costs="lattice")  # outside benchmarks the lattice is reused
    assert len(builds) == 1
    solve(ss)
    assert len(builds) == 1  # costs computed in the kernel: no lattice
    res = run_benchmark(ss, ["EnergyAStar", "paper-astar"], time_limit=60.0, runs=2, log=tmp_path / "b.log")
    assert len(builds) == 1 + 2  # each timed run of the cell search built its own, cache or not
    assert all(r["exact"] for r in res.runs) and len(res.runs) == 4


# ------------------------------------------------------------------ 4. start has no heading

def test_a_motion_leaving_the_start_is_not_turn_checked():
    lc = np.full((9, 9), 2)
    lc[3, 4] = 6  # water north of the start
    f = of.FieldModel.from_arrays(np.zeros((9, 9)), lc, 10.0)
    ss = of.make_setup(f, "medium", f.cell_to_world(4, 4), f.cell_to_world(4, 8))  # goal east
    si = ss.getSpaceInformation()
    sx, sy = ss.field_problem.start_xy
    assert ss.field_problem.start_yaw == 0.0  # facing the goal, east

    def state(x, y, yaw):
        s = si.allocState()
        s.setX(float(x))
        s.setY(float(y))
        s.setYaw(float(yaw))
        return s

    mv = si.getMotionValidator()
    start = state(sx, sy, 0.0)
    assert mv.checkMotion(start, state(sx - 10.0, sy, -math.pi))  # one cell west: a U-turn from the yaw
    assert mv.checkMotion(start, state(sx - 20.0, sy, -math.pi))  # two cells (never turn-checked)
    assert not mv.checkMotion(start, state(sx, sy + 10.0, math.pi / 2))  # the stances still count
    east = state(sx + 10.0, sy, 0.0)  # elsewhere the arrival heading holds: no U-turn
    assert not mv.checkMotion(east, state(sx, sy, -math.pi))


# ------------------------------------------------------------------ 5. one number for one path

@pytest.fixture(scope="module")
def demo300():
    return of.datasets.demo_field(300.0)


def test_last_cost_is_the_cost_of_the_solution_path_on_both_spaces(demo300):
    pts = of.datasets.demo_points(demo300)
    lattice_costs = {}
    for space in ("lattice", "dubins"):
        ss = of.make_setup(demo300, "medium", pts["A"], pts["B"], space=space)
        p, st = solve(ss)
        assert st == ob.PlannerStatus.EXACT_SOLUTION
        path_cost = ss.getSolutionPath().cost(ss.getOptimizationObjective()).value()
        assert p.last_cost == path_cost
        lattice_costs[space] = p.lattice_cost
        if space == "lattice":
            assert p.lattice_cost == pytest.approx(path_cost, rel=1e-9)
        else:  # Dubins curves between the lattice vertices are longer than the cell steps
            assert p.last_cost > p.lattice_cost * (1 + 1e-6)
    assert lattice_costs["dubins"] == lattice_costs["lattice"]


# ------------------------------------------------------------------ 6. seeds

SEEDED_SCRIPT = textwrap.dedent("""
    import json, logging, sys
    from ompl_field.benchmark import seed_ompl
    logging.basicConfig()
    applied_first = seed_ompl(int(sys.argv[1]))  # first: before anything makes an OMPL generator
    import ompl.base as ob, ompl.util as ou
    import ompl_field as of
    from ompl_field.benchmark import run_benchmark
    ou.setLogLevel(ou.LogLevel.LOG_ERROR)
    f = of.datasets.synthetic_field(16, 16, cell_size=30.0, seed=7, relief_m=60.0)
    pts = of.datasets.demo_points(f)
    ss = of.make_setup(f, "medium", pts["A"], pts["B"])
    # RRT* stops at its first solution: where it stops depends on the samples, not the clock
    ss.getOptimizationObjective().setCostThreshold(ob.Cost(1e300))
    res = run_benchmark(ss, ["RRTstar"], time_limit=300.0, runs=3, seed=int(sys.argv[1]), log=sys.argv[2])
    print(json.dumps({"first": applied_first, "applied": res.config["seed_applied"],
                      "costs": [r["energy_j"] for r in res.runs], "exact": [r["exact"] for r in res.runs]}))
""")


def test_seeded_rrtstar_benchmark_repeats_in_fresh_processes(tmp_path):
    out = []
    for i in range(2):
        p = subprocess.run([sys.executable, "-c", SEEDED_SCRIPT, "11", str(tmp_path / f"s{i}.log")],
                           capture_output=True, text=True, timeout=600)
        assert p.returncode == 0, p.stderr[-2000:]
        assert "Random number generation already started" not in p.stderr and "too late" not in p.stderr
        out.append(json.loads(p.stdout.strip().splitlines()[-1]))
    assert out[0]["first"] is True and out[0]["applied"] is True and all(out[0]["exact"])
    assert out[0]["costs"] == out[1]["costs"]
    assert len(set(out[0]["costs"])) > 1  # the runs do sample: they are not all the same path


def test_a_seed_set_too_late_is_reported(caplog, tmp_path):
    ou.RNG()  # OMPL's generator has started (as make_setup starts it)
    late = 12345 if ou.RNG.getSeed() != 12345 else 54321
    f = of.FieldModel.from_arrays(np.zeros((6, 6)), np.full((6, 6), 2), 10.0)
    ss = of.make_setup(f, "medium", f.cell_to_world(1, 1), f.cell_to_world(4, 4))
    with caplog.at_level("WARNING", logger="ompl_field"):
        res = run_benchmark(ss, ["EnergyAStar"], time_limit=60.0, runs=1, seed=late, log=tmp_path / "l.log")
    assert res.config["seed_applied"] is False and res.config["seed"] == late
    assert any(f"seed {late} set too late" in r.getMessage() and "seed_ompl" in r.getMessage()
               for r in caplog.records)
    caplog.clear()
    with caplog.at_level("WARNING", logger="ompl_field"):
        assert bench.seed_ompl(late) is False  # still too late, still said
    assert len(caplog.records) == 1
    for bad in (-1, 2 ** 32, 1.5, "3", True):
        with pytest.raises(of.FieldError, match="seed must be an integer"):
            bench.seed_ompl(bad)


def test_quirk_make_setup_starts_ompls_generator_so_seed_first():
    # SimpleSetup.setGoal makes the setup's path simplifier, whose generator draws a seed:
    # a seed set after make_setup is too late, which is why the CLI seeds before it
    script = textwrap.dedent("""
        import logging
        import ompl_field as of
        from ompl_field.benchmark import seed_ompl
        logging.basicConfig()
        f = of.FieldModel.from_arrays([[0.0] * 4] * 4, [[2] * 4] * 4, 10.0)
        before = seed_ompl(7)
        of.make_setup(f, "medium", f.cell_to_world(0, 0), f.cell_to_world(3, 3))
        print(before, seed_ompl(7), seed_ompl(8))
    """)
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.split() == ["True", "True", "False"]
    assert "seed 8 set too late" in p.stderr and "Random number generation already started" not in p.stderr


def test_an_infinite_time_limit_means_no_limit():
    """OMPL's timed condition overflows on inf and stops at once; plan_configs must not."""
    import math

    from ompl_field.planner import plan_configs

    f = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3, relief_m=20.0)
    cells = np.argwhere(f.passable)
    a, b = f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1])
    (name, route, _), = plan_configs(f, "medium", a, b, ["energy-astar"], time_limit=math.inf)
    (_, ref, _), = plan_configs(f, "medium", a, b, ["energy-astar"], time_limit=600.0)
    assert route.energy_j == ref.energy_j > 0
