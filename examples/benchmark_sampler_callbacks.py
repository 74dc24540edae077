"""What OMPL's samplers get done per second through ompl-field's Python callbacks: the
straight motion's compiled path (``Physics.segment``) against the numpy path of its
sampled vertices (the same costs and validity), in the same run.

For each demo query and sampler (RRT*, Informed RRT*, BIT*; lattice space, energy
objective, medium vehicle), one warm-up solve and then one ``--time``-second solve with
each path, the numpy one forced by making ``Physics.segment`` decline (as it does for a
physics subclass). Prints one JSON line per solve: ``motion_cost_calls`` and
``check_motion_calls`` (counted by wrapping the setup's objective and validator),
``vertices`` of the planner's data, whether it found an exact solution and its energy by
the field's model; then per query and sampler the compiled / numpy ratios. Before that, one
line timing a single motion's cost both ways (microseconds per call, a motion across a
quarter of the field).

    python examples/benchmark_sampler_callbacks.py [--time 1] [--cells 300 90] [--planners RRTstar,BITstar]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou

import ompl_field as of
from ompl_field.physics import Physics
from ompl_field.validators.motion import motion_points


def emit(obj: dict) -> None:
    print(json.dumps(obj), flush=True)


def per_call_us(ph: Physics, si: ob.SpaceInformation, n: int = 2000) -> dict:
    left, bottom, right, top = ph.field.bounds
    a, b = si.allocState(), si.allocState()
    a.setX(left + 0.3 * (right - left)), a.setY(bottom + 0.3 * (top - bottom))
    b.setX(left + 0.55 * (right - left)), b.setY(bottom + 0.5 * (top - bottom))
    ph.segment(a.getX(), a.getY(), b.getX(), b.getY())
    t = time.perf_counter()
    for _ in range(n):
        c1 = ph.segment(a.getX(), a.getY(), b.getX(), b.getY())
    fast = (time.perf_counter() - t) / n
    m = max(20, n // 50)
    t = time.perf_counter()
    for _ in range(m):
        xs, ys, _ = motion_points(si, a, b, ph, False)
        c2 = ph.cost(xs, ys, "energy", subdivide=False)
    slow = (time.perf_counter() - t) / m
    assert c1 is not None and math.isclose(c1[0], c2, rel_tol=1e-12)
    return {"compiled_us": fast * 1e6, "numpy_us": slow * 1e6, "numpy_over_compiled": slow / fast,
            "pieces": len(xs) - 1}


def solve(field, pts, pair, planner_name: str, seconds: float, compiled: bool) -> dict:
    ss = of.make_setup(field, "medium", pts[pair[0]], pts[pair[1]])
    si = ss.getSpaceInformation()
    obj, mv = ss.getOptimizationObjective(), si.getMotionValidator()
    calls = {"motion_cost_calls": 0, "check_motion_calls": 0}
    mc, cm = obj.motionCost, mv.checkMotion

    def counted_cost(s1, s2):
        calls["motion_cost_calls"] += 1
        return mc(s1, s2)

    def counted_check(s1, s2, *rest):
        calls["check_motion_calls"] += 1
        return cm(s1, s2, *rest)

    obj.motionCost, mv.checkMotion = counted_cost, counted_check
    ss.setPlanner(getattr(og, planner_name)(si))
    saved = Physics.segment
    if not compiled:
        Physics.segment = lambda self, *a, **k: None  # the numpy path, as for a physics subclass
    try:
        t = time.perf_counter()
        ss.solve(seconds)
        wall = time.perf_counter() - t
    finally:
        Physics.segment = saved
    pd = ob.PlannerData(si)
    ss.getPlannerData(pd)
    exact = ss.haveExactSolutionPath()
    energy = of.Route.from_setup(ss).energy_j if exact else None
    of.release_setup(ss)
    return {"planner": planner_name, "path": "compiled" if compiled else "numpy", "wall_s": wall,
            "vertices": pd.numVertices(), "exact": bool(exact), "energy_j": energy, **calls}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--time", type=float, default=1.0, help="seconds per solve (default 1)")
    ap.add_argument("--cells", type=float, nargs="+", default=[300.0, 90.0], help="demo cell sizes, m")
    ap.add_argument("--pair", default="AB", help="demo point pair (default AB)")
    ap.add_argument("--planners", default="RRTstar,InformedRRTstar,BITstar")
    args = ap.parse_args()
    ou.RNG.setSeed(1)  # once, before any setup draws from OMPL's generator
    ou.setLogLevel(ou.LogLevel.LOG_ERROR)
    for cell in args.cells:
        field = of.datasets.demo_field(cell)
        pts = of.datasets.demo_points(field)
        ss = of.make_setup(field, "medium", pts[args.pair[0]], pts[args.pair[1]])
        emit({"measurement": "one_motion", "cell_m": cell,
              **per_call_us(of.problem_of(ss.getSpaceInformation()).physics, ss.getSpaceInformation())})
        of.release_setup(ss)
        for name in args.planners.split(","):
            solve(field, pts, args.pair, name, min(0.3, args.time), True)  # warm: compiled, imported
            rows = {}
            for compiled in (False, True):
                rows[compiled] = r = solve(field, pts, args.pair, name, args.time, compiled)
                emit({"measurement": "solve", "cell_m": cell, "pair": args.pair, **r})
            fast, slow = rows[True], rows[False]
            emit({"summary": True, "cell_m": cell, "planner": name,
                  "motion_cost_calls_ratio": fast["motion_cost_calls"] / max(slow["motion_cost_calls"], 1),
                  "vertices_ratio": fast["vertices"] / max(slow["vertices"], 1),
                  "energy_ratio": (fast["energy_j"] / slow["energy_j"]
                                   if fast["energy_j"] and slow["energy_j"] else None)})


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
