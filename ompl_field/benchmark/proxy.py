"""The PRM proxy experiment. PRM and PRM* (``PROXY_PLANNERS``) cannot run with a Python
objective or with more than one goal state on the ompl 2.0.1 wheel: PRM's solution thread
calls Python (the objective, or the motion validator for extra goal states) while
``solve()`` holds the GIL and the thread holds the roadmap mutex, a deadlock. They run in
a second experiment of the same log set with OMPL's C++ path-length objective and a
single goal state (the first heading the vehicle may stand in at the goal); their paths
are then scored for energy like every other. The summary marks them
``objective = path-length (proxy)``.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from typing import Iterator

import ompl.base as ob
import ompl.geometric as og

from ..lattice import lattice_yaw

__all__ = ["PROXY_OBJECTIVE", "proxy_goal", "proxy_problem"]

PROXY_OBJECTIVE = "path-length (proxy)"


def proxy_goal(ss: og.SimpleSetup) -> ob.GoalState:
    prob = ss.field_problem
    si = ss.getSpaceInformation()
    gx, gy = prob.goal_xy
    sx, sy = prob.start_xy
    toward = math.atan2(gy - sy, gx - sx)
    yaws = [lattice_yaw(k) for k in sorted(range(8), key=lambda k: abs(math.remainder(lattice_yaw(k) - toward,
                                                                                     2 * math.pi)))]
    yaw = next((a for a in yaws if prob.physics.state_ok(gx, gy, a)), yaws[0])
    st = si.allocState()
    st.setX(gx)
    st.setY(gy)
    st.setYaw(yaw)
    g = ob.GoalState(si)
    g.setState(st)
    g.setThreshold(ss.getGoal().getThreshold())
    ss._of_proxy_refs = (st, g)
    return g


@contextmanager
def proxy_problem(setup: og.SimpleSetup) -> Iterator[ob.PathLengthOptimizationObjective]:
    """``setup`` with OMPL's path-length objective and the single proxy goal state while
    the context lasts (yields the objective, which the caller keeps alive as long as
    OMPL may use it); the setup's own objective and goal are restored on leaving."""
    obj, goal = setup.field_problem.optimization_objective, setup.field_problem.goal
    plen = ob.PathLengthOptimizationObjective(setup.getSpaceInformation())
    setup.setOptimizationObjective(plen)
    setup.setGoal(proxy_goal(setup))
    try:
        yield plen
    finally:
        setup.setOptimizationObjective(obj)
        setup.setGoal(goal)
