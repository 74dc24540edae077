"""Scoring: every solution, whoever planned it, checked by the setup's own validators and
scored by the same energy model (:class:`ompl_field.Route`), so the figures compare."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import ompl.geometric as og

from ..route import Route
from .registry import FIELD_PLANNERS

__all__ = ["score_solution"]


def score_solution(ss: og.SimpleSetup, name: str, objective: str) -> dict[str, Any]:
    """Figures of the setup's current solution, checked with the setup's own validators."""
    prob = ss.field_problem
    si = ss.getSpaceInformation()
    rec: dict[str, Any] = dict(planner=name, objective=objective, exact=False, approximate=False, energy_j=math.nan,
               length_m=math.nan, slope_violations=0, turn_violations=0, invalid_states=0,
               invalid_motions=0, violations=0, vertices=0)
    if not ss.haveSolutionPath():
        return rec
    path = ss.getSolutionPath()
    states = path.getStates()
    rec["exact"] = bool(ss.haveExactSolutionPath())
    rec["approximate"] = not rec["exact"]
    rec["vertices"] = len(states)
    rec["invalid_states"] = int(sum(not si.isValid(s) for s in states))
    if name in FIELD_PLANNERS and prob.space == "dubins":
        # EnergyAStar's route is the lattice polyline (straight cell steps under the ring
        # turning rule), not Dubins curves between its vertices: score what it drives
        xs = np.array([s.getX() for s in states])
        ys = np.array([s.getY() for s in states])
        route = Route.from_points(prob.physics, xs, ys, prob.turn_rule, planner=name, objective=objective)
        rec["invalid_motions"] = int(sum(not prob.physics.segment_valid(xs[i:i + 2], ys[i:i + 2])
                                         for i in range(len(xs) - 1)))
    else:
        route = Route.from_setup(ss, path)
        rec["invalid_motions"] = int(sum(not si.checkMotion(a, b) for a, b in zip(states[:-1], states[1:])))
    rec.update(energy_j=route.energy_j, length_m=route.length_m, slope_violations=route.slope_violations,
               turn_violations=route.turn_violations)
    rec["violations"] = rec["slope_violations"] + rec["turn_violations"] + rec["invalid_motions"] + \
        rec["invalid_states"]
    return rec
