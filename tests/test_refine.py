"""Continuous refinement (ompl_field.refine, issue 12 point 2): never dearer than its input,
same end points, every rule the OMPL validators apply still holds, and checked against
hand-computed figures (the straight line on flat ground, an impassable strip, a binding
turning rule). Budgets are iteration counts with no time limit: no outcome depends on the
machine's speed."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ompl_field as of
from ompl_field.lattice import TurnRule
from ompl_field.objective_kinds import objective_kind
from ompl_field.refine import CROSS_SAMPLE_CELLS, RefineResult, refine_route, route_checks

from conftest import PATIENCE_S

NO_CLOCK = dict(time_limit=math.inf)


def lattice_route(field, veh, start, goal, **setup_kw):
    ss = of.make_setup(field, veh, start, goal, **setup_kw)
    planner = of.EnergyAStar(ss.getSpaceInformation())
    ss.setPlanner(planner)
    ss.solve(PATIENCE_S)
    assert ss.haveExactSolutionPath()
    st = ss.getSolutionPath().getStates()
    return ss, planner, np.array([s.getX() for s in st]), np.array([s.getY() for s in st])


def ompl_states(si, xs, ys, yaws):
    out = []
    for x, y, yaw in zip(xs, ys, yaws):
        s = si.allocState()
        s.setX(float(x))
        s.setY(float(y))
        s.setYaw(float(yaw))
        out.append(s)
    return out


def assert_passes_validators(ss, xs, ys, yaws):
    """The refined route passes the validators OMPL planners are held to."""
    si = ss.getSpaceInformation()
    sts = ompl_states(si, xs, ys, yaws)
    assert all(si.isValid(s) for s in sts)
    assert all(si.checkMotion(a, b) for a, b in zip(sts[:-1], sts[1:]))
    prob = ss.field_problem
    route = of.Route.from_points(prob.physics, xs, ys, prob.turn_rule)
    assert route.slope_violations == 0 and route.turn_violations == 0


def flat_field(n=12, cell=10.0, code=2):
    return of.FieldModel.from_arrays(np.full((n, n), 100.0), np.full((n, n), code), cell_size=cell)


def test_flat_staircase_becomes_the_straight_line():
    field = flat_field()
    veh = of.vehicle("medium")
    start, goal = (5.0, 5.0), (85.0, 35.0)  # 8 cells east, 3 north: a lattice staircase
    ss, planner, xs, ys = lattice_route(field, veh, start, goal)
    straight = veh.weight_n * 0.4 * math.hypot(80.0, 30.0)   # m g mu d, soil, by hand
    lattice_len = 10.0 * (5 + 3 * math.sqrt(2.0))              # 5 straight + 3 diagonal moves
    assert planner.lattice_cost == pytest.approx(veh.weight_n * 0.4 * lattice_len)
    res = refine_route(ss.field_problem.physics, xs, ys, ss.field_problem.turn_rule, **NO_CLOCK)
    assert isinstance(res, RefineResult)
    assert res.lattice_energy == pytest.approx(planner.lattice_cost, rel=1e-12)
    assert res.refined_energy == pytest.approx(straight, rel=1e-9)
    assert res.refined_energy < res.lattice_energy
    assert (res.xs[0], res.ys[0], res.xs[-1], res.ys[-1]) == (xs[0], ys[0], xs[-1], ys[-1])
    assert res.iterations >= 1 and res.seconds >= 0


def test_impassable_strip_is_never_crossed():
    n, s = 16, 10.0
    lc = np.full((n, n), 2)
    lc[2:n, 7:9] = 6  # a water strip two columns wide, open in rows 0-1 (the north)
    field = of.FieldModel.from_arrays(np.full((n, n), 100.0), lc, cell_size=s)
    veh = of.vehicle("medium")
    start, goal = (25.0, 25.0), (135.0, 25.0)  # both south of the opening
    ss, _, xs, ys = lattice_route(field, veh, start, goal)
    res = refine_route(ss.field_problem.physics, xs, ys, ss.field_problem.turn_rule, **NO_CLOCK)
    assert res.refined_energy < res.lattice_energy
    # independent of the planner's sampling: the exact segment-rectangle test against the
    # strip shrunk by the refinement's sampling step (a segment meeting the shrunk strip
    # would run at least two steps inside the strip, so the sampling would have seen it)
    left, bottom, right, top = field.bounds
    d = CROSS_SAMPLE_CELLS * s
    rx0, rx1 = left + 7 * s + d, left + 9 * s - d
    ry0, ry1 = bottom + d, top - 2 * s - d
    for i in range(len(res.xs) - 1):
        assert not segment_meets_box(res.xs[i], res.ys[i], res.xs[i + 1], res.ys[i + 1], rx0, ry0, rx1, ry1)
    assert_passes_validators(ss, res.xs, res.ys, res.yaws)


def segment_meets_box(x0, y0, x1, y1, bx0, by0, bx1, by1):
    """Liang-Barsky: does the segment meet the closed box?"""
    t0, t1 = 0.0, 1.0
    dx, dy = x1 - x0, y1 - y0
    for p, q in ((-dx, x0 - bx0), (dx, bx1 - x0), (-dy, y0 - by0), (dy, by1 - y0)):
        if p == 0:
            if q < 0:
                return False
            continue
        t = q / p
        if p < 0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 > t1:
            return False
    return True


def test_binding_turn_rule_holds():
    # rings so large that at 30 m every lattice turn of 90 degrees or more is forbidden,
    # and turns between long segments are judged with the longer segment as tangent
    big = of.Vehicle("big-rings", 45.0, 50.0, 30.0, inner_ring_m=40.0, outer_ring_m=60.0,
                     min_turning_radius_m=45.0, mass_kg=2200.0)
    rule = TurnRule(big, 30.0)
    assert not rule.table[0, 2] and rule.table[0, 1]
    field = of.datasets.synthetic_field(30, 30, cell_size=30.0, seed=5, relief_m=150.0)
    cells = np.argwhere(field.passable)
    a = field.cell_to_world(*cells[0])
    b = field.cell_to_world(*cells[-1])
    ss, _, xs, ys = lattice_route(field, big, a, b)
    res = refine_route(ss.field_problem.physics, xs, ys, ss.field_problem.turn_rule, **NO_CLOCK)
    assert res.refined_energy < res.lattice_energy
    assert rule.violations(res.xs, res.ys) == 0
    assert_passes_validators(ss, res.xs, res.ys, res.yaws)
    # (no energy order against a refinement without the rule: both are greedy local
    # searches from the same route, and neither's result bounds the other's)


@pytest.mark.parametrize("seed", range(6))
def test_never_dearer_on_random_fields_and_queries(seed):
    rng = np.random.default_rng(100 + seed)
    field = of.datasets.synthetic_field(24, 24, cell_size=30.0, seed=seed, relief_m=float(rng.uniform(50, 600)))
    veh = of.vehicle(["medium", "large"][seed % 2])
    cells = np.argwhere(field.passable)
    for _ in range(20):  # the first seeded query that has a route
        i, j = rng.choice(len(cells), 2, replace=False)
        a, b = field.cell_to_world(*cells[i]), field.cell_to_world(*cells[j])
        try:
            ss = of.make_setup(field, veh, a, b)
        except of.ImpassablePointError:  # too steep to stand on in every heading
            continue
        ss.setPlanner(of.EnergyAStar(ss.getSpaceInformation()))
        ss.solve(PATIENCE_S)
        if ss.haveExactSolutionPath():
            break
    assert ss.haveExactSolutionPath()
    st = ss.getSolutionPath().getStates()
    xs, ys = np.array([s.getX() for s in st]), np.array([s.getY() for s in st])
    prob = ss.field_problem
    res = refine_route(prob.physics, xs, ys, prob.turn_rule, max_iterations=30, **NO_CLOCK)
    assert res.refined_energy <= res.lattice_energy
    assert res.refined_energy == pytest.approx(prob.physics.cost(res.xs, res.ys), rel=1e-12)
    assert (res.xs[0], res.ys[0], res.xs[-1], res.ys[-1]) == (xs[0], ys[0], xs[-1], ys[-1])
    ok, cost = route_checks(prob.physics, res.xs, res.ys, prob.turn_rule, start_xy=prob.start_xy)
    assert ok and cost == pytest.approx(res.refined_energy, rel=1e-12)
    assert_passes_validators(ss, res.xs, res.ys, res.yaws)


def test_ompl_path_simplifier_method_never_dearer():
    field = of.datasets.synthetic_field(20, 20, cell_size=30.0, seed=2, relief_m=200.0)
    cells = np.argwhere(field.passable)
    ss, _, xs, ys = lattice_route(field, "medium", field.cell_to_world(*cells[0]), field.cell_to_world(*cells[-1]))
    prob = ss.field_problem
    res = refine_route(prob.physics, xs, ys, prob.turn_rule, method="ompl", si=ss.getSpaceInformation(),
                       max_iterations=3, **NO_CLOCK)
    assert res.method == "ompl" and res.refined_energy <= res.lattice_energy
    assert_passes_validators(ss, res.xs, res.ys, res.yaws)
    with pytest.raises(ValueError):
        refine_route(prob.physics, xs, ys, prob.turn_rule, method="ompl")


def test_short_routes_come_back_as_they_are():
    field = flat_field()
    phys = of.Physics(field, of.vehicle("medium"))
    res = refine_route(phys, [5.0, 15.0], [5.0, 5.0])
    assert res.refined_energy == res.lattice_energy and res.xs.tolist() == [5.0, 15.0]
    with pytest.raises(ValueError):
        refine_route(phys, [5.0, 15.0], [5.0, 5.0], method="bogus")


def test_energy_astar_refine_option_hands_ompl_the_refined_path():
    field = of.datasets.demo_field(300.0)
    pts = of.datasets.demo_points(field)
    base = of.make_setup(field, "medium", pts["A"], pts["B"])
    p0 = of.EnergyAStar(base.getSpaceInformation())
    base.setPlanner(p0)
    base.solve(PATIENCE_S)
    ss = of.make_setup(field, "medium", pts["A"], pts["B"])
    p1 = of.EnergyAStar(ss.getSpaceInformation(), refine=True, refine_time=math.inf)
    ss.setPlanner(p1)
    ss.solve(PATIENCE_S)
    assert ss.haveExactSolutionPath()
    assert p1.lattice_cost == p0.lattice_cost == p0.refined_cost  # the lattice optimum stays
    assert p1.refined_cost < p1.lattice_cost
    path = ss.getSolutionPath()
    obj = ss.getProblemDefinition().getOptimizationObjective()
    assert p1.last_cost == pytest.approx(float(path.cost(obj).value()), rel=1e-12)
    assert p1.last_cost == pytest.approx(p1.refined_cost, rel=1e-9)
    st = path.getStates()
    assert_passes_validators(ss, [s.getX() for s in st], [s.getY() for s in st], [s.getYaw() for s in st])
    from ompl_field.benchmark.scoring import score_solution

    rec = score_solution(ss, "EnergyAStar", "energy")
    assert rec["violations"] == 0 and rec["energy_j"] == pytest.approx(p1.refined_cost, rel=1e-9)
    with pytest.raises(of.FieldError):
        of.EnergyAStar(ss.getSpaceInformation(), refine_method="bogus")


def test_plan_reports_lattice_and_refined_energy():
    import json

    from conftest import run_cli

    base = ["plan", "--demo", "--cell-size", "300", "--start", "A", "--goal", "B", "--json"]
    on = run_cli(*base, "--refine", "--refine-time", "inf")
    off = run_cli(*base, "--no-refine")
    assert on.returncode == 0 and off.returncode == 0, on.stderr + off.stderr
    a, b = json.loads(on.stdout), json.loads(off.stdout)
    assert a["lattice_energy_j"] == pytest.approx(b["lattice_energy_j"], rel=1e-12)
    assert b["refined_energy_j"] == pytest.approx(b["lattice_energy_j"], rel=1e-12) == b["energy_j"]
    assert a["refined_energy_j"] == a["energy_j"] < a["lattice_energy_j"]
    assert a["slope_violations"] == 0 and a["turn_violations"] == 0


def test_benchmark_any_angle_quick_runs(tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "examples" / "benchmark_any_angle.py"
    p = subprocess.run([sys.executable, str(script), "--quick", "--moves", "8", "16", "--out", str(tmp_path)],
                       capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    rows = [json.loads(ln) for ln in p.stdout.splitlines() if ln.startswith("{")]
    ours = {r["planner"]: r for r in rows if r["bench"] == "any-angle" and r["planner"].startswith("EnergyAStar")}
    plain, refined = ours["EnergyAStar[8]"], ours["EnergyAStar[8+refine]"]
    assert plain["violations"] == 0 == refined["violations"]
    assert refined["lattice_energy_j"] == pytest.approx(plain["lattice_energy_j"], rel=1e-12)
    assert refined["energy_j"] == pytest.approx(refined["refined_energy_j"], rel=1e-9)
    assert refined["refined_energy_j"] <= refined["lattice_energy_j"]
    assert "skipped" in ours["EnergyAStar[16]"] or "EnergyAStar[16+refine]" in ours  # passes on when bound
    assert {r["planner"] for r in rows if r["bench"] == "any-angle"} >= {"RRTstar", "InformedRRTstar", "BITstar"}
    assert [r["bench"] for r in rows][-2:] == ["any-angle-verdict", "any-angle-summary"]
    assert (tmp_path / "any_angle.jsonl").read_text().splitlines() == [ln for ln in p.stdout.splitlines()
                                                                       if ln.startswith("{")]


def test_other_objectives_and_no_constraints():
    # planar length on a flat field: the staircase becomes the straight line, in metres
    field = flat_field()
    veh = of.vehicle("medium")
    ss, _, xs, ys = lattice_route(field, veh, (5.0, 5.0), (85.0, 35.0), objective="planar")
    phys = ss.field_problem.physics
    res = refine_route(phys, xs, ys, ss.field_problem.turn_rule, kind="planar", **NO_CLOCK)
    assert res.lattice_energy == pytest.approx(10.0 * (5 + 3 * math.sqrt(2.0)))
    assert res.refined_energy == pytest.approx(math.hypot(80.0, 30.0), rel=1e-9)
    # without constraints only passability binds: a climb beyond the vehicle's ascent limit
    # is allowed (as EnergyAStar(constraints=False) allows it), and the result stays passable
    z = np.tile(np.arange(12) * 20.0, (12, 1))  # 20 m per 10 m cell eastwards: 63 degrees
    steep = of.FieldModel.from_arrays(z, np.full((12, 12), 2), cell_size=10.0)
    sp = of.Physics(steep, veh)
    sx = np.array([5.0, 15.0, 25.0, 35.0, 45.0])
    sy = np.array([5.0, 15.0, 15.0, 25.0, 25.0])
    free = refine_route(sp, sx, sy, None, constraints=False, **NO_CLOCK)
    assert free.refined_energy < free.lattice_energy
    assert bool(sp.pieces(*sp.subdivide(free.xs, free.ys)).passable.all())
    held = refine_route(sp, sx, sy, None, **NO_CLOCK)  # with the limits nothing is valid: unchanged
    assert held.refined_energy == held.lattice_energy and held.xs.tolist() == sx.tolist()


def _segments_by_physics(chk, px, py, qx, qy):
    """The candidate segments' cost and validity from Physics' own vectorised pieces and
    stances (the numpy formulas the compiled checker follows point by point)."""
    k = len(px)
    dx, dy = qx - px, qy - py
    d = np.hypot(dx, dy)
    n = np.maximum(1, np.ceil(d / chk.step - 1e-9)).astype(np.int64)
    off = np.concatenate([[0], np.cumsum(n + 1)[:-1]])
    seg = np.repeat(np.arange(k), n + 1)
    j = np.arange(int((n + 1).sum())) - off[seg]
    t = j / n[seg]
    X, Y = px[seg] + dx[seg] * t, py[seg] + dy[seg] * t
    p = chk.physics.pieces(X, Y, chk.kind)
    inner = seg[:-1] == seg[1:]
    c = {"energy": p.energy, "planar": p.d}.get(objective_kind(chk.kind).move_cost, np.hypot(p.d, p.dz))
    sid = seg[:-1][inner]
    cost = np.bincount(sid, weights=c[inner], minlength=k)
    ok = p.valid if chk.constraints else p.passable
    bad = np.bincount(sid, weights=(~ok[inner]) | ~np.isfinite(c[inner]), minlength=k)
    if chk.constraints:
        later = j > 0
        st = chk.physics.states_ok(X[later], Y[later], np.arctan2(dy, dx)[seg[later]])
        bad = bad + np.bincount(seg[later], weights=~st, minlength=k)
    return cost, (bad == 0) & (d >= chk.min_len) & np.isfinite(cost)


@pytest.mark.parametrize("cell", [90.0, 30.0])
def test_compiled_segments_equal_physics_pieces_and_stances(cell):
    # the refinement prices its candidates in compiled code: the same costs, bit for bit, and
    # the same validity as Physics' pieces and stances, for every objective, with and without
    # the slope limits, on segments inside, across the edge of and outside the raster
    from ompl_field.physics import Physics
    from ompl_field.refine import _Checker

    f = of.datasets.demo_field(cell)
    left, bottom, right, top = f.bounds
    rng = np.random.default_rng(int(cell))
    checked = 0
    for veh in ("medium", "large"):
        ph = Physics(f, of.vehicle(veh))
        for kind in of.OBJECTIVES:
            for constraints in (True, False):
                chk = _Checker(ph, None, kind, constraints, None)
                m = 300
                px = rng.uniform(left - 2 * cell, right + 2 * cell, m)
                py = rng.uniform(bottom - 2 * cell, top + 2 * cell, m)
                length = rng.uniform(0.0, 8.0 * cell, m)
                length[:20] = 0.0  # degenerate segments
                a = rng.uniform(-math.pi, math.pi, m)
                cx, cy = f.cell_to_world(rng.integers(0, f.shape[0], 40), rng.integers(0, f.shape[1], 40))
                px[20:60], py[20:60] = cx, cy  # from cell centres, along lattice headings
                a[20:60] = rng.integers(0, 8, 40) * (math.pi / 4)
                qx, qy = px + length * np.cos(a), py + length * np.sin(a)
                cost, valid = chk.segments(px, py, qx, qy)
                want_cost, want_valid = _segments_by_physics(chk, px, py, qx, qy)
                assert np.array_equal(cost, want_cost), (veh, kind, constraints)
                assert np.array_equal(valid, want_valid), (veh, kind, constraints)
                # crossed cells: sampled every CROSS_SAMPLE_CELLS cells, ends included
                n = np.maximum(1, np.ceil(np.hypot(qx - px, qy - py) / (CROSS_SAMPLE_CELLS * cell))).astype(int)
                want = np.array([bool(np.all(ok)) for ok in (
                    (lambda r, c, inside: inside & f.passable[r, c])(*f.cells_of(px[i] + (qx[i] - px[i]) * t,
                                                                                 py[i] + (qy[i] - py[i]) * t))
                    for i, t in ((i, np.arange(n[i] + 1) / n[i]) for i in range(m)))])
                assert np.array_equal(chk.crossed_passable(px, py, qx, qy), want)
                checked += int(valid.sum())
    assert checked > 500  # many of them valid, not only the faults


def test_compilation_is_not_spent_from_the_time_limit(monkeypatch):
    """A first call of the compiled segment checks that takes long (numba compiling them,
    the first run after an install) happens before the refinement's clock starts: with
    a time limit shorter than that delay, the refinement still does what it does without
    the delay (one iteration of a tiny route, well within the limit)."""
    import time

    import ompl_field.refine as R

    field = flat_field()
    veh = of.vehicle("medium")
    ss, _, xs, ys = lattice_route(field, veh, (5.0, 5.0), (85.0, 35.0))
    phys, rule = ss.field_problem.physics, ss.field_problem.turn_rule
    want = refine_route(phys, xs, ys, rule, max_iterations=1, **NO_CLOCK)
    assert want.refined_energy < want.lattice_energy and want.iterations == 1

    real = R.segments_figures
    calls = []

    def slow_first(*a):  # the first call stands for numba compiling the kernel
        if not calls:
            time.sleep(1.0)
        calls.append(1)
        return real(*a)

    monkeypatch.setattr(R, "segments_figures", slow_first)
    got = refine_route(phys, xs, ys, rule, max_iterations=1, time_limit=0.5)
    assert got.iterations == 1
    assert got.refined_energy == want.refined_energy
    assert np.array_equal(got.xs, want.xs) and np.array_equal(got.ys, want.ys)
