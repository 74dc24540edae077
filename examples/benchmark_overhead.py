"""Where a plain in-process Benchmark's time beyond its limit goes: one process runs
``run_benchmark`` per demo problem (as ``examples/benchmark_campaign.py``'s peer does) and
times its phases, then an OMPL-only reference (SE2, every state valid, path length,
RRT*: no Python callback anywhere) shows how far OMPL's Benchmark itself lets a planner
overrun the limit.

Prints one JSON object of seconds per run beyond the limit by phase:
``imports`` (OMPL, numba, ompl-field), ``first_kernel_load`` (the first ``make_setup``,
which loads numba's cached kernels; numba's first dispatch imports more of numba and
scipy.linalg), ``logged_overrun`` (OMPL's logged ``time`` minus the limit),
``setup_properties`` (Benchmark's start: the setup's printout, which samples states and
motions through the validators, and the machine's description), ``run_checks``
(Benchmark's per-run work between the planner's return and the post-run event: the
solution's check, clearance, planner data), ``scoring`` (ompl-field's post-run
``score_solution``), ``log_and_db`` (the log and its conversion to SQLite) and
``cpp_reference_overrun`` (the OMPL-only reference's logged time minus the limit).
"""

from __future__ import annotations

import argparse
import json
import time
import types
from pathlib import Path
import tempfile

T0 = time.perf_counter()
import ompl.base as ob  # noqa: E402
import ompl.geometric as og  # noqa: E402
import ompl.tools as ot  # noqa: E402
import ompl.util as ou  # noqa: E402

import ompl_field as of  # noqa: E402
import ompl_field.benchmark.runner as runner  # noqa: E402
from ompl_field.benchmark import run_benchmark, seed_ompl  # noqa: E402
IMPORTS_S = time.perf_counter() - T0


class _TimedBenchmark:
    """ompl.tools.Benchmark, recording when it starts and ends and when each run's events fire."""

    events: list[tuple[str, float]] = []

    def __init__(self, *args: object) -> None:
        self._bm = ot.Benchmark(*args)

    def __getattr__(self, name: str) -> object:
        return getattr(self._bm, name)

    def setPreRunEvent(self, f):  # noqa: N802 - OMPL's name
        def pre(*a):
            self.events.append(("pre", time.perf_counter()))
            f(*a)
        self._bm.setPreRunEvent(pre)

    def setPostRunEvent(self, f):  # noqa: N802
        def post(*a):
            self.events.append(("post0", time.perf_counter()))
            f(*a)
            self.events.append(("post1", time.perf_counter()))
        self._bm.setPostRunEvent(post)

    def benchmark(self, req):
        self.events.append(("start", time.perf_counter()))
        self._bm.benchmark(req)
        self.events.append(("end", time.perf_counter()))


def cpp_reference(t: float, runs: int) -> list[float]:
    """Logged times of RRT* runs on an OMPL-only problem (no Python callback)."""
    space = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    b.setLow(0)
    b.setHigh(1000)
    space.setBounds(b)
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()
    ss.setStateValidityChecker(ob.AllValidStateValidityChecker(si))
    s = space.allocState()
    s.setX(1.0)
    s.setY(1.0)
    s.setYaw(0.0)
    ss.setStartState(s)
    g = space.allocState()
    g.setX(900.0)
    g.setY(900.0)
    g.setYaw(0.0)
    goal = ob.GoalStates(si)
    goal.addState(g)
    goal.setThreshold(5.0)
    ss.setGoal(goal)
    obj = ob.PathLengthOptimizationObjective(si)
    ss.setOptimizationObjective(obj)
    bm = ot.Benchmark(ss, "cpp-reference")
    planner = og.RRTstar(si)
    bm.addPlanner(planner)
    req = ot.Request()
    req.maxTime, req.runCount, req.displayProgress, req.saveConsoleOutput = t, runs, False, False
    bm.benchmark(req)
    return [float(r.to_dict()["time REAL"]) for r in bm.getRecordedExperimentData().planners[0].runs]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--cell-size", type=float, default=300.0, help="demo terrain cell size, m (default 300)")
    ap.add_argument("--problems", default="A-B,D-F", help="demo point pairs (default A-B,D-F)")
    ap.add_argument("--planners", default="RRTstar,InformedRRTstar")
    ap.add_argument("--time", type=float, default=0.5, help="time limit per run, s (default 0.5)")
    ap.add_argument("--runs", type=int, default=3, help="runs per planner and problem (default 3)")
    args = ap.parse_args()
    t_main = time.perf_counter()
    seed_ompl(1)
    ou.setLogLevel(ou.LogLevel.LOG_ERROR)
    planners = args.planners.split(",")
    field = of.datasets.demo_field(args.cell_size)
    pts = of.datasets.demo_points(field)
    runner.ot = types.SimpleNamespace(**{k: getattr(ot, k) for k in dir(ot) if not k.startswith("__")})
    runner.ot.Benchmark = _TimedBenchmark
    ev = _TimedBenchmark.events
    first_setup, to_db, times = 0.0, 0.0, []
    t_save = [0.0]
    save_log = runner.save_log

    def timed_save(*a, **k):
        t = time.perf_counter()
        r = save_log(*a, **k)
        t_save[0] += time.perf_counter() - t
        return r
    runner.save_log = timed_save
    with tempfile.TemporaryDirectory() as tmp:
        for i, pair in enumerate(args.problems.split(",")):
            a, b = pair.split("-")
            t = time.perf_counter()
            ss = of.make_setup(field, "medium", pts[a], pts[b])
            if i == 0:
                first_setup = time.perf_counter() - t
            n_ev = len(ev)
            t = time.perf_counter()
            res = run_benchmark(ss, planners, time_limit=args.time, runs=args.runs, log=Path(tmp) / f"p{i}.log",
                                db=Path(tmp) / f"p{i}.db")
            end = time.perf_counter()
            bench_end = next(tt for k, tt in ev[n_ev:] if k == "end")
            to_db += end - bench_end  # after Benchmark: the log, the database, the result
            times += [r["time_s"] for r in res.runs]
    wall = time.perf_counter() - t_main
    n = len(times)
    kinds = {k: [tt for kk, tt in ev if kk == k] for k in ("start", "end", "pre", "post0", "post1")}
    per_exp = len(planners) * args.runs
    pre, p0, p1 = kinds["pre"], kinds["post0"], kinds["post1"]
    setup_props = sum(pre[j * per_exp] - s for j, s in enumerate(kinds["start"]))
    run_checks = sum(p0[k] - pre[k] for k in range(n)) - sum(times)
    scoring = sum(p1[k] - p0[k] for k in range(n))
    ref = cpp_reference(args.time, 4)
    out = dict(runs=n, time_limit_s=args.time,
               wall_per_run_beyond_limit_s=(IMPORTS_S + wall) / n - args.time,
               imports=IMPORTS_S / n, first_kernel_load=first_setup / n,
               logged_overrun=sum(times) / n - args.time, setup_properties=setup_props / n,
               run_checks=run_checks / n, scoring=scoring / n, log_and_db=to_db / n,
               cpp_reference_overrun=sum(ref) / len(ref) - args.time,
               logged_times_s=[round(x, 3) for x in times], cpp_reference_times_s=[round(x, 3) for x in ref])
    print(json.dumps({k: round(v, 4) if isinstance(v, float) else v for k, v in out.items()}), flush=True)


if __name__ == "__main__":
    main()
