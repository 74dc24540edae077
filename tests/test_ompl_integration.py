"""OMPL integration: SimpleSetup from GeoTIFF paths, OMPL planners, validators, and the
ompl 2.0.1 wheel quirks the code relies on (docs/architecture.md, "The OMPL integration")."""

import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou
import pytest

import ompl_field as of
from conftest import PATIENCE_S
from ompl_field.validators.motion import motion_points


@pytest.fixture(scope="module")
def gentle_pair(tmp_path_factory):
    d = tmp_path_factory.mktemp("gentle")
    f = of.datasets.synthetic_field(24, 24, cell_size=30.0, seed=7, relief_m=60.0)
    f.to_geotiffs(d / "dem.tif", d / "lc.tif")
    return d / "dem.tif", d / "lc.tif"


def _endpoints(field):
    left, bottom, right, top = field.bounds
    pts = of.datasets.demo_points(field)
    return pts["A"], pts["B"]


def _check_solution(ss):
    """Every state and motion of the solution passes the setup's validators."""
    si = ss.getSpaceInformation()
    path = ss.getSolutionPath()
    states = path.getStates()
    assert len(states) >= 2
    for s in states:
        assert si.isValid(s)
    mv = si.getMotionValidator()
    for a, b in zip(states[:-1], states[1:]):
        assert mv.checkMotion(a, b)


@pytest.mark.parametrize("space,planner", [("lattice", og.RRTstar), ("dubins", og.RRTstar),
                                           ("lattice", og.BITstar)])
def test_sampling_planners_from_geotiffs(gentle_pair, space, planner):
    ou.RNG.setSeed(5)
    field = of.FieldModel.from_files(*gentle_pair)
    a, b = _endpoints(field)
    ss = of.make_setup(field, "medium", a, b, space=space)
    # any exact solution satisfies the objective: the planner stops at its first one
    # (whenever that is) instead of optimising until a clock runs out
    ss.getOptimizationObjective().setCostThreshold(ob.Cost(math.inf))
    ss.setPlanner(planner(ss.getSpaceInformation()))
    ss.solve(PATIENCE_S)
    assert ss.haveExactSolutionPath()
    _check_solution(ss)
    r = of.Route.from_setup(ss)
    assert r.slope_violations == 0 and r.energy_j > 0


def test_energy_astar_solution_passes_validators(gentle_pair):
    field = of.FieldModel.from_files(*gentle_pair)
    a, b = _endpoints(field)
    ss = of.make_setup(field, "large", a, b)
    ss.setPlanner(of.EnergyAStar(ss.getSpaceInformation()))
    assert ss.solve(PATIENCE_S).getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    _check_solution(ss)
    r = of.Route.from_setup(ss)
    assert r.passable


def test_straight_motions_cost_and_check_as_their_sampled_vertices_do():
    # on the SE2 space motionCost and checkMotion run one compiled call per motion
    # (Physics.segment); they must say what the sampled vertices' physics says
    f = of.datasets.demo_field(300.0)
    pts = of.datasets.demo_points(f)
    ss = of.make_setup(f, "medium", pts["A"], pts["B"])
    si = ss.getSpaceInformation()
    obj, mv, ph = ss.getOptimizationObjective(), si.getMotionValidator(), of.problem_of(si).physics
    left, bottom, right, top = f.bounds
    rng = np.random.default_rng(3)
    a, b = si.allocState(), si.allocState()
    outcomes = set()
    for _ in range(400):
        for st in (a, b):
            st.setX(float(rng.uniform(left, right)))
            st.setY(float(rng.uniform(bottom, top)))
            st.setYaw(float(rng.uniform(-math.pi, math.pi)))
        if rng.random() < 0.5:  # short motions, many of them valid
            b.setX(a.getX() + float(rng.uniform(-900, 900)))
            b.setY(a.getY() + float(rng.uniform(-900, 900)))
        xs, ys, yaws = motion_points(si, a, b, ph, False)
        want_cost = ph.cost(xs, ys, "energy", subdivide=False)
        got = obj.motionCost(a, b).value()
        assert got == pytest.approx(want_cost, rel=1e-12) or (math.isinf(got) and math.isinf(want_cost))
        want_ok = mv._turn_ok(a, b) and bool(ph.pieces_valid(xs, ys).all()) and bool(
            ph.states_ok(xs[1:], ys[1:], yaws[1:]).all())
        assert mv.checkMotion(a, b) == want_ok
        outcomes.add(want_ok)
    assert outcomes == {True, False}


def test_bad_start_goal_and_options():
    field = of.datasets.synthetic_field(12, 12, seed=1)
    left, bottom, right, top = field.bounds
    good = field.cell_to_world(*np.argwhere(field.passable)[0])
    with pytest.raises(of.OutOfBoundsError, match=r"^goal \(1000000000\.0, 0\.0\) is outside the raster bounds"):
        of.make_setup(field, "medium", good, (1e9, 0))
    lc = field.landcover.copy()
    lc[5, 5] = 6
    wet = of.FieldModel.from_arrays(field.elevation, lc, field.cell_size)
    x, y = wet.cell_to_world(5, 5)
    with pytest.raises(of.ImpassablePointError, match=r"start \(.*\) lies on a water cell \(class 6\), impassable"):
        of.make_setup(wet, "medium", (x, y), good)
    with pytest.raises(of.FieldError, match="objective must be one of energy"):
        of.make_setup(field, "medium", good, good, objective="speed")


def test_dubins_motion_follows_curve():
    field = of.datasets.synthetic_field(20, 20, seed=2, relief_m=20)
    a, b = field.cell_to_world(10, 3), field.cell_to_world(10, 15)
    ss = of.make_setup(field, "medium", a, b, space="dubins")
    si = ss.getSpaceInformation()
    s1, s2 = si.allocState(), si.allocState()
    s1.setX(float(a[0])); s1.setY(float(a[1])); s1.setYaw(math.pi / 2)
    s2.setX(float(b[0])); s2.setY(float(b[1])); s2.setYaw(math.pi / 2)
    xs, ys, _ = motion_points(si, s1, s2, ss.field_problem.physics, True)
    chord = math.hypot(b[0] - a[0], b[1] - a[1])
    assert np.hypot(np.diff(xs), np.diff(ys)).sum() > chord  # a curve, not the straight line


# ---------------------------------------------------------------- ompl 2.0.1 quirks
def _run(code: str, timeout: float = 60.0):
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=timeout)


def test_quirk_state_has_no_constructor_use_allocState():
    space = ob.SE2StateSpace()
    with pytest.raises(TypeError):
        ob.State(space)
    s = space.allocState()
    s.setX(1.0)
    assert s.getX() == 1.0


def test_quirk_allocState_wrapper_owns_state_so_no_freeState():
    # make_setup/EnergyAStar never call freeState on allocState() results: the wrapper
    # frees the state itself, so an explicit freeState is a double free (a crash).
    r = _run("""
        import ompl.base as ob
        sp = ob.SE2StateSpace(); s = sp.allocState(); sp.freeState(s); del s
        import gc; gc.collect(); print("survived")
    """)
    assert r.returncode != 0 or "survived" not in r.stdout


def test_quirk_setCostToGoHeuristic_rejects_python_callable():
    si = ob.SpaceInformation(ob.SE2StateSpace())
    obj = ob.PathLengthOptimizationObjective(si)
    with pytest.raises(TypeError):
        obj.setCostToGoHeuristic(lambda s, g: ob.Cost(0.0))


def test_quirk_goal_states_getState_is_safe_and_python_subclasses_survive():
    field = of.datasets.synthetic_field(12, 12, seed=1, relief_m=10)
    a, b = field.cell_to_world(2, 2), field.cell_to_world(9, 9)
    ss = of.make_setup(field, "medium", a, b)
    import gc

    for _ in range(3):
        g = ss.getProblemDefinition().getGoal()
        assert g.getState(0).getX() == pytest.approx(b[0])
        del g
        gc.collect()
    # Python subclasses stay the same objects while the setup holds them
    assert ss.getSpaceInformation().field_problem is ss.field_problem


def test_quirk_planner_input_states_read_starts_repeatedly():
    field = of.datasets.synthetic_field(12, 12, seed=1, relief_m=10)
    ss = of.make_setup(field, "medium", field.cell_to_world(2, 2), field.cell_to_world(9, 9))
    p = of.EnergyAStar(ss.getSpaceInformation())
    ss.setPlanner(p)
    for _ in range(5):
        ss.clear()
        assert ss.solve(PATIENCE_S).getStatus() == ob.PlannerStatus.EXACT_SOLUTION


# The two PRM* deadlocks below are races (whether one shows within a run depends on
# thread timing, so on load): the reproducers are evidence kept for an ompl upgrade, run
# with OMPL_FIELD_QUIRK_RACES=1 (each tries a few times, ~20 s per hang). What the suite
# pins by default is deterministic: ompl_field never hands PRM/PRM* a Python objective or
# several goal states (test_prm_family_gets_a_cpp_objective_and_one_goal_state_only), and
# PRM* runs in that configuration (test_quirk_prmstar_runs_with_one_goal_state_...).
races = pytest.mark.skipif(os.environ.get("OMPL_FIELD_QUIRK_RACES") != "1",
                           reason="PRM* deadlock reproducers are races that need load-dependent timeouts; "
                                  "set OMPL_FIELD_QUIRK_RACES=1 to run them")


def _hangs(code: str, attempts: int = 5, timeout: float = 20.0) -> bool:
    """Whether one of up to ``attempts`` runs of ``code`` (each solving 0.5 s) hangs."""
    for _ in range(attempts):
        try:
            _run(code, timeout=timeout)
        except subprocess.TimeoutExpired:
            return True
    return False


@races
def test_quirk_prmstar_deadlocks_with_python_objective():
    # PRM's solution-checking thread calls the (Python) objective while solve() holds the
    # GIL: the wheel deadlocks. ompl_field.benchmark therefore runs the PRM family in a
    # proxy experiment (C++ objective, one goal state); when this test fails (no hang) the
    # quirk is gone and PRM* can plan with the energy objective.
    code = """
        import math, ompl.base as ob, ompl.geometric as og, ompl.util as ou
        ou.setLogLevel(ou.LogLevel.LOG_NONE)
        sp = ob.SE2StateSpace(); b = ob.RealVectorBounds(2); b.setLow(0); b.setHigh(100); sp.setBounds(b)
        ss = og.SimpleSetup(sp); si = ss.getSpaceInformation()
        class O(ob.OptimizationObjective):
            def __init__(self, si): super().__init__(si)
            def stateCost(self, s): return ob.Cost(0.0)
            def motionCost(self, a, c): return ob.Cost(math.hypot(a.getX()-c.getX(), a.getY()-c.getY()))
        ss.setStateValidityChecker(lambda s: True)
        o = O(si); ss.setOptimizationObjective(o)
        s = sp.allocState(); s.setX(5); s.setY(5); g = sp.allocState(); g.setX(95); g.setY(95)
        ss.setStartAndGoalStates(s, g, 1.0); ss.setPlanner(og.PRMstar(si)); ss.solve(0.5); print("returned")
    """
    assert _hangs(code), "PRM* with a Python objective returned every time: the quirk may be gone"


_FIELD_PRM = """
    import math, numpy as np, ompl.base as ob, ompl.geometric as og, ompl.util as ou
    import ompl_field as of
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    f = of.datasets.synthetic_field(24, 24, cell_size=30.0, seed=5, relief_m=60.0)
    cells = np.argwhere(f.passable)
    ss = of.make_setup(f, "medium", f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1]))
    si = ss.getSpaceInformation()
    keep = ob.PathLengthOptimizationObjective(si)
    ss.setOptimizationObjective(keep)     # a C++ objective
    {goal}
    ss.setPlanner(og.PRMstar(si)); ss.solve({limit}); print("returned", ss.haveExactSolutionPath())
"""


@races
def test_quirk_prmstar_deadlocks_with_several_goal_states_even_with_a_cpp_objective():
    # PRM's solution thread adds further goal states with the (Python) motion validator
    # while holding its roadmap mutex; the main thread holds the GIL and waits for that
    # mutex. make_setup's goal has 8 states (one per heading): PRM* hangs (a race: with
    # both cores busy a run has been seen to return, hence the attempts)
    assert _hangs(_FIELD_PRM.format(goal="pass", limit=0.5)), \
        "PRM* with several goal states returned every time: the quirk may be gone"


def test_quirk_prmstar_runs_with_one_goal_state_and_a_cpp_objective():
    # what ompl_field.benchmark relies on for its PRM proxy experiment. Any solution
    # satisfies the objective, so PRM* returns at its first one, whatever the speed; the
    # subprocess keeps a hang (the quirk spreading to this case) from stopping the suite.
    code = _FIELD_PRM.format(goal="keep.setCostThreshold(ob.Cost(math.inf)); "
                                   "g = ob.GoalState(si); st = si.allocState(); x, y = ss.field_problem.goal_xy; "
                                   "st.setX(x); st.setY(y); st.setYaw(0.0); g.setState(st); g.setThreshold(7.5); "
                                   "ss.setGoal(g)", limit=PATIENCE_S)
    out = _run(code, timeout=2 * PATIENCE_S)
    assert "returned True" in out.stdout, out.stderr[-1000:]


def test_prm_family_gets_a_cpp_objective_and_one_goal_state_only(tmp_path, monkeypatch):
    # the deterministic side of the deadlock quirks: record, at the start of every run
    # (Benchmark's pre-run event), what each planner's problem definition holds
    import ompl.tools as ot

    from ompl_field.benchmark import run_benchmark

    seen = []

    class Recording(ot.Benchmark):
        def setPreRunEvent(self, event):
            def pre(planner):
                pdef = planner.getProblemDefinition()
                goal = pdef.getGoal()
                state = goal.getState(0) if isinstance(goal, ob.GoalStates) else goal.getState()
                seen.append((planner.getName(), type(pdef.getOptimizationObjective()), type(goal),
                             goal.getStateCount() if isinstance(goal, ob.GoalStates) else 1,
                             (state.getX(), state.getY())))
                event(planner)

            super().setPreRunEvent(pre)

    monkeypatch.setattr(ot, "Benchmark", Recording)
    f = of.datasets.synthetic_field(24, 24, cell_size=30.0, seed=5, relief_m=60.0)
    cells = np.argwhere(f.passable)
    ss = of.make_setup(f, "medium", f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1]))
    energy, goals = type(ss.getOptimizationObjective()), type(ss.getGoal())
    run_benchmark(ss, ["RRTstar", "PRM", "PRMstar"], time_limit=0.05, runs=2, log=tmp_path / "p.log")
    assert [s[0] for s in seen] == ["RRTstar"] * 2 + ["PRM"] * 2 + ["PRMstar"] * 2
    gx, gy = ss.field_problem.goal_xy
    for name, objective, goal, n, xy in seen:
        if name == "RRTstar":  # the recorder sees the setup's own Python objective and goals
            assert issubclass(objective, ob.OptimizationObjective) and objective is energy
            assert objective.__module__.startswith("ompl_field") and goal is goals and n == 8
        else:
            assert objective is ob.PathLengthOptimizationObjective and goal is ob.GoalState and n == 1
            assert xy == (gx, gy)
    # and the setup gets its own objective and goal back
    assert type(ss.getOptimizationObjective()) is energy and type(ss.getGoal()) is goals


def test_quirk_benchmark_post_run_properties_are_a_copy_and_bitstar_renames(tmp_path):
    # writes into the post-run event's RunProperties never reach the log (ompl_field
    # adds its figures to the SQLite runs table instead), and BIT* logs as kBITstar
    # (ompl_field matches runs by position, not name)
    import numpy as np
    import ompl.tools as ot

    import ompl_field as of

    f = of.datasets.synthetic_field(16, 16, cell_size=30.0, seed=2)
    cells = np.argwhere(f.passable)
    ss = of.make_setup(f, "medium", f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1]))
    si = ss.getSpaceInformation()
    bm = ot.Benchmark(ss, "quirk")
    p = og.BITstar(si)
    bm.addPlanner(p)

    def post(planner, run):
        run["field_mark INTEGER"] = "7"

    bm.setPostRunEvent(post)
    req = ot.Request()
    req.maxTime, req.runCount, req.displayProgress, req.saveConsoleOutput = 0.2, 1, False, False
    bm.benchmark(req)
    log = tmp_path / "q.log"
    bm.saveResultsToFile(str(log))
    text = log.read_text()
    assert "field_mark" not in text
    assert "geometric_kBITstar" in text


def _alive(*types):
    """How many objects of ``types`` the cycle collector still finds, after a collection."""
    import gc

    gc.collect()  # (by type: isinstance on a dead weak proxy raises)
    return sum(1 for o in gc.get_objects() if issubclass(type(o), types))


def test_quirk_a_python_validator_that_holds_its_space_information_is_never_collected():
    """The SpaceInformation's C++ side holds a reference to a Python-derived motion
    validator it was given; a validator that holds the SpaceInformation back (as
    FieldMotionValidator does, ``si_``) closes a loop through the bindings that the cycle
    collector cannot see, so the dropped setup stays in memory: what release_setup breaks.
    A validity checker that holds nothing of it is freed with its setup."""

    class Checker(ob.StateValidityChecker):
        def isValid(self, state):
            return True

    class Validator(ob.MotionValidator):
        def __init__(self, si):
            super().__init__(si)
            self.si_ = si

        def checkMotion(self, *args):
            return True

    def one(hold):
        space = ob.SE2StateSpace()
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0.0)
        bounds.setHigh(1.0)
        space.setBounds(bounds)
        ss = og.SimpleSetup(space)
        si = ss.getSpaceInformation()
        ss.setStateValidityChecker(Checker(si))
        if hold:
            si.setMotionValidator(Validator(si))
        return ss

    before = _alive(Checker, Validator)
    for _ in range(3):
        one(hold=False)
    assert _alive(Checker, Validator) == before
    for _ in range(3):
        one(hold=True)
    assert _alive(Checker, Validator) == before + 6
    ss = one(hold=True)
    of.release_setup(ss)
    del ss
    assert _alive(Checker, Validator) == before + 6


def test_plan_configs_and_a_released_setup_leave_nothing_behind():
    """Every setup plan_configs makes is freed with the call (a route service plans
    thousands): no FieldProblem, validator, objective or SpaceInformation outlives it;
    the routes it returns still give their figures. A setup of make_setup freed by
    release_setup goes too, and no longer finds any state valid."""
    from ompl_field.objectives import FieldObjective
    from ompl_field.problem import FieldProblem
    from ompl_field.validators import FieldMotionValidator, FieldStateValidityChecker

    from ompl_field.planner import plan_configs

    kinds = (FieldProblem, FieldStateValidityChecker, FieldMotionValidator, FieldObjective, ob.SpaceInformation)
    field = of.datasets.synthetic_field(24, 24, cell_size=30.0, seed=7, relief_m=60.0)
    a, b = _endpoints(field)
    plan_configs(field, "medium", a, b, ["energy-astar"])  # what stays for the process (stand-ins, caches)
    before = _alive(*kinds)
    routes = [plan_configs(field, "medium", a, b, ["energy-astar", "paper-astar"])[0][1] for _ in range(3)]
    assert _alive(*kinds) == before
    assert all(r.stats()["energy_j"] == pytest.approx(routes[0].energy_j, rel=1e-12) for r in routes)
    ss = of.make_setup(field, "medium", a, b)
    si = ss.getSpaceInformation()
    st = si.allocState()
    st.setX(a[0])
    st.setY(a[1])
    st.setYaw(0.0)
    assert si.isValid(st) == of.problem_of(si).physics.state_ok(a[0], a[1], 0.0)
    of.release_setup(ss)
    assert not si.isValid(st)
    with pytest.raises(of.FieldError):
        of.problem_of(si)
    del ss, si, st
    assert _alive(*kinds) == before
