"""EnergyAStar: an OMPL planner running the optimal lattice A* of ompl_field.search.

A* over (cell, arrival heading) on the 8-connected lattice of the field
(:func:`ompl_field.search.field_search`), with the vehicle's allowed-turn table and
per-direction move costs precomputed by :class:`ompl_field.physics.Physics`. With ``heuristic="admissible"`` the heuristic
``h(n) = m g max(0, mu_min * D(n, goal) + z_goal - z_n)`` (D the octile lattice
distance; ``D`` alone for the distance objectives) is admissible and consistent, so the
route is optimal on the lattice. ``heuristic="paper"`` is eq. 5 (the arrival move's
cost per metre times the straight distance), which is not admissible. ``search="cell"``
runs the paper's own search instead, over cells (:mod:`ompl_field._paper_search`), for the
paper's configurations (:data:`PAPER_BASELINES`).

``solve(ptc)`` checks the termination condition at every stage: between the blocks of
the lattice build, between the kernel's chunks and in the relaxed cost-to-go stage; it
returns TIMEOUT when told to stop (a stopped build leaves nothing cached).
"""

from __future__ import annotations

import logging
import math
import time
from typing import TYPE_CHECKING, Any, Callable, Mapping, Optional, Sequence, Union

import numpy as np
import ompl.base as ob
import ompl.geometric as og

from .errors import FieldError
from ._paper_search import field_cell_search
from .lattice import lattice_yaw, move_set, wrap_yaw
from .params import ParamSet
from .planner_settings import COSTS, PAPER_BASELINES, SEARCHES, PlannerSettings, as_settings, declare_params
from .turning import BEND_RUN_FACTOR
from .problem import problem_of, release_setup
from .move_sets import PAPER_MOVES
from .search import SearchResult, field_search

if TYPE_CHECKING:
    from .refine import RefineResult
    from .route import Route
    from .terrain import FieldModel
    from .vehicles import Vehicle

__all__ = ["EnergyAStar", "PlannerSettings", "PAPER_BASELINES", "PLAN_REFINE_TIME", "SEARCHES", "COSTS",
           "plan_configs", "solve_config"]

log = logging.getLogger("ompl_field")

#: Seconds the refinement of ``plan`` (and of ``tour`` legs, ``demo`` routes, bench's
#: ``EnergyAStar[refine=...]`` default) may spend at most.
PLAN_REFINE_TIME = 0.25

def turning_blocks(table: np.ndarray, moves: int, cell_size: float) -> str:
    """Why a route exists without the turning rule but not with it, in one clause: the
    largest turn the ``moves``-direction ``table`` allows at ``cell_size`` m cells, and
    what allows more."""
    mux, muy = move_set(moves)[2:4]
    ang = np.degrees(np.arccos(np.clip(np.outer(mux, mux) + np.outer(muy, muy), -1.0, 1.0)))
    turns = ang[np.asarray(table, dtype=bool) & (ang > 1e-6)]
    rule = (f"the turning rule allows no turn at all between {moves}-direction moves" if turns.size == 0 else
            f"the turning rule allows turns of at most {turns.max():.3g} deg between {moves}-direction moves")
    more = "16 or 32 move directions, or coarser cells, allow more" if moves < 32 else "coarser cells allow more"
    return f"a route exists without the turning rule, but at {cell_size:g} m cells {rule}; {more}"


class EnergyAStar(ob.Planner):
    """Optimal lattice A* for a problem built by :func:`ompl_field.make_setup`.

    The search runs from the cell of the problem's start state to the cell of its goal
    (the first goal state's position; make_setup puts start and goal on cell centres),
    over the 8-connected lattice of cell centres, and reaches the goal cell in any
    heading. The start has no arrival heading: the first move may leave in any lattice
    heading the vehicle may stand in on the start cell (with ``constraints``), whatever
    the start state's yaw, and is not turn-checked (docs/architecture.md, "The turning model"); every later move
    obeys the turn table. The solution path added to the problem definition is the cell
    centres the route visits, each with a lattice heading as yaw.

    Parameters
    ----------
    si : the SpaceInformation of a setup from ``make_setup``.
    settings : a :class:`PlannerSettings` (default: its defaults); each of its fields below
        may also be given as a keyword argument, over ``settings``. They are validated
        together when the planner is made (FieldError naming the parameter and the value).
    name : the planner's name (default ``EnergyAStar``).
    objective : one of ``energy``, ``energy-no-landcover``, ``planar``, ``surface``;
        default: the setup's objective.
    heuristic : ``admissible`` (optimal) or ``paper`` (eq. 5, a baseline); with
        ``search="cell"`` also ``distance`` (eq. 3, planar or surface objective only).
    turning : apply the vehicle's turning rule (search over headings); False searches
        cells only.
    search : ``heading`` (default; ours, over (cell, arrival heading)) or ``cell``, the
        paper's search as written (:mod:`ompl_field._paper_search`: one G per cell, the bend
        checked against the parent; may miss routes or return dearer ones).
    bend : with ``search="cell"``, what a forbidden bend blocks: ``cell`` (default, the
        paper's "added to the list of impassable nodes") or only that ``move``.
    constraints : apply slope limits (False: only impassable cells are avoided).
    chunk : expansions per kernel call between termination-condition checks.
    relax : solve the relaxation without headings first (see
        :func:`ompl_field.search.lattice_search`); same costs, usually much faster.
    costs : ``"field"`` (default): the compiled search computes each move's energy when
        it relaxes it, from the field's arrays, with the physics every other component
        calls (nothing stored per move, nothing to build); ``"lattice"``: from the stored
        move costs of :meth:`ompl_field.physics.Physics.lattice` (64 B per cell, built
        once; the paper's cell search, ``search="cell"``, always uses them).
    reuse_lattice : with stored move costs, take them from the caches of
        :meth:`ompl_field.physics.Physics.lattice` (shared by setups, tour legs and runs);
        False builds them inside every ``solve`` and keeps nothing, so a timed run (as in
        :func:`ompl_field.benchmark.run_benchmark`) includes the build, as it does for
        OMPL's planners.
    moves : the move set of the heading search: 8 (the paper's, default), 16 (the 5x5
        neighbourhood's knight moves too, as GRASS ``r.cost -k``) or 32 (the 7x7
        neighbourhood's); a long move costs the continuous segment physics of its motion
        (what ``motionCost`` gives it) and needs every cell it crosses passable, and the
        turning rule is :meth:`ompl_field.vehicles.Vehicle.allowed_turns` for the set
        (README, "Turning rule on 16 and 32 directions"). The route is optimal over the
        chosen move set.
    refine : after the search, refine the lattice route in continuous space
        (:func:`ompl_field.refine.refine_route`: shortcuts and vertex sliding, a change
        kept only when the cost strictly decreases and the segments, stances and turning
        rule still hold as the setup's validators judge them); the solution path given to
        OMPL is then the refined one. Default off. Only on the lattice space (on the
        Dubins space the route is left as the search found it).
    refine_time : seconds the refinement may spend at most (it also stops when the
        termination condition says so); ``refine_method``: ``numpy`` (default) or
        ``ompl`` (``og.PathSimplifier``, checked the same way; slower for less).

    The settings are the planner's OMPL parameters too: ``params()`` lists them
    (``getParamNames()``, ``getParams()``: name -> value text) and sets them
    (``params().setParam("moves", "16")``), as OMPL's planners declare theirs; ``refine``
    there is the seconds of refinement (0: none). A benchmark log written by
    :func:`ompl_field.benchmark.run_benchmark` records them among the planner's common
    properties.

    What is optimal: the search's route is optimal over the move set (the lattice of
    8-direction cell-to-cell moves under the turn table); the refined route is no longer
    a lattice path, costs at most as much (``refined_cost <= lattice_cost``) and is an
    upper bound of the continuous optimum, not the optimum itself.

    After a solve (``clear()`` resets them; a fresh planner has them as None / ""):

    - ``last_cost``: the cost of the solution path added to the problem definition, under
      the problem definition's optimization objective: ``path.cost(objective)``, the number
      OMPL computes for this path (evaluated on first access). On the Dubins space the
      path's states are joined by Dubins curves, so it differs from ``lattice_cost``.
      None without a solution; ``lattice_cost`` when the problem definition has no
      objective.
    - ``lattice_cost``: the optimum the search found on the lattice under the planner's
      ``objective``, straight cell-to-cell moves (equal to ``last_cost`` on the lattice
      space when the objectives agree and ``refine`` is off); None without a solution.
    - ``refined_cost``: the cost of the route handed to OMPL under the planner's
      ``objective``: the refined route's with ``refine``, else ``lattice_cost``.
    - ``last_refine``: the :class:`ompl_field.refine.RefineResult` of the last
      refinement (None without ``refine``).
    - ``lattice_path``: the search's route, ``(xs, ys)`` of its cell centres (also
      with ``refine``, when the path handed to OMPL is another).
    - ``last_result``: the :class:`ompl_field.search.SearchResult` (``status``,
      ``expansions``; ``extra["lattice_built"]``, ``extra["lattice_s"]``: whether this
      solve built the lattice and the seconds it spent getting it;
      ``extra["stopped_in"] == "lattice"`` when the termination condition stopped the
      build).
    - ``last_message``: why the last solve failed ("" on success).

    Costs are in the objective's unit: joules for the energy objectives, metres for
    ``planar`` and ``surface``.

    Examples
    --------
    >>> import ompl_field as of
    >>> field = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
    >>> setup = of.make_setup(field, "medium", start=(100.0, 100.0), goal=(250.0, 300.0))
    >>> planner = of.EnergyAStar(setup.getSpaceInformation())
    >>> setup.setPlanner(planner)
    >>> print(setup.solve(10.0))
    Exact solution
    >>> f"{planner.lattice_cost / 1e6:.2f} MJ"
    '12.97 MJ'
    >>> planner.last_cost == planner.lattice_cost    # the lattice space, one objective
    True
    >>> planner.params().setParam("moves", "16"), planner.settings.moves
    (True, 16)
    """

    def __init__(self, si: ob.SpaceInformation, settings: Optional[PlannerSettings] = None,
                 name: Optional[str] = None, **options: Any) -> None:
        """``settings`` (default :class:`PlannerSettings`'s) with ``options``, any of its
        fields as keyword arguments (``EnergyAStar(si, moves=16, refine=True)``)."""
        config = as_settings(settings, **options)
        problem = problem_of(si)
        super().__init__(si, name or "EnergyAStar")
        self.problem = problem
        self.si_ = si
        self._settings = config.replace(objective=config.objective or problem.objective)
        self._params = declare_params(self.getName(), lambda: self._settings, self._set_settings)
        self._reset()

    @property
    def settings(self) -> PlannerSettings:
        """The planner's settings; assign new ones (or set them through :meth:`params`)
        between solves."""
        return self._settings

    @settings.setter
    def settings(self, value: PlannerSettings) -> None:
        self._set_settings(as_settings(value))

    def _set_settings(self, value: PlannerSettings) -> None:
        self._settings = value.replace(objective=value.objective or self.problem.objective)

    def params(self) -> ParamSet:
        """The planner's parameters as OMPL's planners declare theirs: every setting by name
        (``refine`` in seconds, 0: none), its value as text; ``params().setParam("moves",
        "16")`` changes the setting (see :mod:`ompl_field.params`)."""
        return self._params

    @classmethod
    def baseline(cls, si: ob.SpaceInformation, name: str, **options: Any) -> "EnergyAStar":
        """One of :data:`PAPER_BASELINES` by name; ``options``: further EnergyAStar
        settings (e.g. ``reuse_lattice``)."""
        if name not in PAPER_BASELINES:
            raise FieldError(f"unknown baseline {name!r}; choose one of {', '.join(PAPER_BASELINES)}")
        return cls(si, PAPER_BASELINES[name], name=name, **options)

    def _reset(self) -> None:
        """Forget everything about the last problem solved (not the options)."""
        self.last_result: Optional[SearchResult] = None
        self.last_message = ""
        self.lattice_cost: Optional[float] = None
        self.refined_cost: Optional[float] = None
        self.last_refine: Optional[RefineResult] = None
        self.lattice_path: Optional[tuple[np.ndarray, np.ndarray]] = None
        self._last_cost: Optional[float] = None
        self._solution: Optional[tuple[og.PathGeometric, Any]] = None  # (path, objective) until last_cost is evaluated

    def clear(self) -> None:
        super().clear()
        self._reset()

    @property
    def last_cost(self) -> Optional[float]:
        """Cost of the last solution path under the problem definition's objective (see the
        class docstring); None when the last solve found none."""
        if self._last_cost is None and self._solution is not None:
            path, obj = self._solution
            self._last_cost = float(path.cost(obj).value()) if obj is not None else self.lattice_cost
            self._solution = None
        return self._last_cost

    def _status(self, code: Any, message: str = "") -> ob.PlannerStatus:
        self.last_message = message
        if message:
            log.warning("%s: %s", self.getName(), message)
        return ob.PlannerStatus(code)

    def solve(self, ptc: ob.PlannerTerminationCondition) -> ob.PlannerStatus:
        self._reset()
        cfg = self._settings
        prob = self.problem
        objective = cfg.objective or prob.objective
        field = prob.field
        pdef = self.getProblemDefinition()
        pis = self.getPlannerInputStates()
        pis.restart()
        st = pis.nextStart()
        if st is None:
            return self._status(ob.PlannerStatus.INVALID_START, "no start state")
        sx, sy = st.getX(), st.getY()
        row, col, inside = field.cells_of(np.array([sx]), np.array([sy]))
        if not inside[0] or not field.passable_at(row[0], col[0]):
            return self._status(ob.PlannerStatus.INVALID_START, f"start ({sx:.6g}, {sy:.6g}) is not passable")
        start_cell = (int(row[0]), int(col[0]))
        goal = pdef.getGoal()
        try:
            gst = goal.getState(0) if hasattr(goal, "getStateCount") else goal.getState()
        except Exception:
            return self._status(ob.PlannerStatus.UNRECOGNIZED_GOAL_TYPE, "the goal must be a GoalState(s)")
        gx, gy = gst.getX(), gst.getY()
        row, col, inside = field.cells_of(np.array([gx]), np.array([gy]))
        if not inside[0] or not field.passable_at(row[0], col[0]):
            return self._status(ob.PlannerStatus.INVALID_GOAL, f"goal ({gx:.6g}, {gy:.6g}) is not passable")
        goal_cell = (int(row[0]), int(col[0]))
        stop = lambda: bool(ptc())  # noqa: E731
        if cfg.search == "cell":  # the paper's search as written
            res = field_cell_search(prob.physics, start_cell, goal_cell, objective=objective,
                                    constraints=cfg.constraints, turning=cfg.turning, table=prob.turn_rule.table,
                                    heuristic=cfg.heuristic, bend=cfg.bend, should_stop=stop, chunk=cfg.chunk,
                                    reuse_lattice=cfg.reuse_lattice)
        else:
            # the paper's ring table where it alone keeps routes drivable; else field_search's
            # default: the bend primitives (every move set), the run counters (8 moves) or the
            # larger sets' ring table without the bends that would need counters
            table: Optional[np.ndarray] = (prob.turn_rule.table if cfg.moves == PAPER_MOVES
                                           and not prob.turn_rule.fillets else None)
            res = field_search(prob.physics, start_cell, [goal_cell], objective=objective,
                               constraints=cfg.constraints, turning=cfg.turning, table=table,
                               path_width=prob.turn_rule.path_width,
                               heuristic=cfg.heuristic, should_stop=stop, chunk=cfg.chunk,
                               relax=cfg.relax, reuse_lattice=cfg.reuse_lattice, costs=cfg.costs,
                               moves=cfg.moves)
        self.last_result = res
        if res.status == "timeout":
            return self._status(ob.PlannerStatus.TIMEOUT)
        if not np.isfinite(res.costs[0]):
            why = ""
            if cfg.turning and res.extra.get("heading_goals", 0) > 0 and cfg.search != "cell":
                # the relaxation reached the goal: the turning rule alone blocks it
                shown = table
                if shown is None and cfg.moves != PAPER_MOVES and not prob.turn_rule.primitives:
                    from .search_sources import turning_moves  # the larger set's table as searched

                    shown = turning_moves(prob.physics, cfg.moves, True, None, prob.turn_rule.path_width).allowed
                why = "; " + (turning_blocks(shown, cfg.moves, prob.turn_rule.cell_size) if shown is not None else
                              "a route exists without the turning rule, but none whose bends each have the "
                              + (f"straight run of {BEND_RUN_FACTOR * prob.vehicle.min_turning_radius_m:.3g} m "
                                 if cfg.moves == PAPER_MOVES else "straight run ")
                              + "between them that the vehicle's minimum turning radius needs"
                              if prob.turn_rule.primitives else
                              "a route exists without the turning rule, but none whose turns the ring rule "
                              "allows with the straight run between them that the vehicle's minimum turning "
                              "radius needs")
            return self._status(
                ob.PlannerStatus.INFEASIBLE,
                f"no route for vehicle {prob.vehicle.name} from start ({sx:.6g}, {sy:.6g}) "
                f"to goal ({gx:.6g}, {gy:.6g}){why}")
        rows, cols, heads = res.paths[0]
        xs, ys = field.cell_to_world(rows, cols)
        if cfg.moves == PAPER_MOVES:
            yaws = [lattice_yaw(int(h)) for h in heads]
        else:
            mux, muy = move_set(cfg.moves)[2:4]
            yaws = [wrap_yaw(math.atan2(float(muy[h]), float(mux[h]))) for h in heads]
        self.lattice_path = (np.asarray(xs, float), np.asarray(ys, float))
        self.lattice_cost = float(res.costs[0])
        self.refined_cost = self.lattice_cost
        if cfg.refine and prob.space == "lattice" and len(xs) > 2:
            from .refine import refine_route

            ref = refine_route(prob.physics, xs, ys, prob.turn_rule if cfg.turning else None, kind=objective,
                               constraints=cfg.constraints, time_limit=cfg.refine_time, method=cfg.refine_method,
                               si=self.si_, start_xy=prob.start_xy, should_stop=stop)
            self.last_refine = ref
            if ref.refined_energy < ref.lattice_energy:
                xs, ys, yaws = ref.xs, ref.ys, [float(v) for v in ref.yaws]
                self.refined_cost = ref.refined_energy
        path = og.PathGeometric(self.si_)
        tmp = self.si_.allocState()
        for x, y, yaw in zip(xs, ys, yaws):
            tmp.setX(float(x))
            tmp.setY(float(y))
            tmp.setYaw(yaw)
            path.append(tmp)
        if len(xs) == 1:
            path.append(gst)
        pdef.addSolutionPath(path, False, 0.0, self.getName())
        self._solution = (path, pdef.getOptimizationObjective())
        return self._status(ob.PlannerStatus.EXACT_SOLUTION)


def plan_configs(field: FieldModel, vehicle: Union[str, Vehicle], start: Sequence[float], goal: Sequence[float],
                 configs: Sequence[Union[str, tuple[str, Union[PlannerSettings, Mapping[str, Any]]]]],
                 time_limit: float = 60.0) -> list[tuple[str, Route, float]]:
    """Solve one query with several EnergyAStar configurations, each on its own setup with
    the configuration's objective (default ``energy``). ``configs``: names of
    :data:`PAPER_BASELINES` or ``(name, settings)`` pairs, the settings a
    :class:`PlannerSettings` or a mapping of EnergyAStar keyword arguments. Returns ``[(name, Route, seconds)]``
    (seconds of planning: numba's compilation of the kernels on a first run is left out,
    and given as ``Route.extra["compile_seconds"]``);
    raises NoRouteError when a configuration finds no route, TimeoutError when it runs
    out of time."""
    from .problem import make_setup

    out = []
    for item in configs:
        if isinstance(item, str):
            if item not in PAPER_BASELINES:
                raise FieldError(f"unknown configuration {item!r}; choose one of {', '.join(PAPER_BASELINES)}")
            name, cfg = item, PAPER_BASELINES[item]
        else:
            name, cfg = item[0], as_settings(item[1])
        ss = make_setup(field, vehicle, start, goal, objective=cfg.objective or "energy")
        try:
            r = solve_config(ss, cfg, time_limit, name)
            out.append((name, r, float(r.extra["seconds"])))
        finally:  # the setup is this call's own: unlinked, it is freed with the call
            release_setup(ss)
    return out


def solve_config(ss: og.SimpleSetup, cfg: PlannerSettings, time_limit: float = 60.0, name: str = "energy-astar",
                 stop: Optional[Callable[[], bool]] = None) -> Route:
    """Solve the setup ``ss`` with EnergyAStar under the settings ``cfg`` (named ``name``):
    its route, with ``extra`` holding ``seconds`` (of planning), ``compile_seconds``,
    ``expansions`` and, for a route of the lattice, its energy (``lattice_energy_j``) beside
    the refined one's. The search ends after ``time_limit`` seconds of planning (inf:
    none), numba's compilation of the kernels on a first run not counted (it would else use
    up the limit and cut the refinement), or when ``stop()`` says so (a caller's
    cancellation: the solve then ends as a timeout). Raises NoRouteError when there is no
    route, TimeoutError when the time ran out (or ``stop`` ended it) first. The setup stays
    the caller's to free (:func:`ompl_field.problem.release_setup`)."""
    from .compiling import compile_clock
    from .errors import NoRouteError
    from .route import Route

    planner = EnergyAStar(ss.getSpaceInformation(), cfg, name=name)
    ss.setPlanner(planner)
    t0 = time.perf_counter()
    with compile_clock() as compiling:
        def ended() -> bool:
            return ((stop is not None and bool(stop()))
                    or time.perf_counter() - t0 - compiling.seconds > time_limit)

        status = ss.solve(ob.PlannerTerminationCondition(ended) if math.isfinite(time_limit) or stop is not None
                          else ob.plannerNonTerminatingCondition())
    dt = time.perf_counter() - t0 - compiling.seconds
    if not ss.haveExactSolutionPath():
        if planner.last_result is not None and planner.last_result.status == "timeout":
            raise TimeoutError(f"{name}: no route within the time limit of {time_limit:g} s")
        raise NoRouteError(planner.last_message or f"{name}: {status}")
    r = Route.from_setup(ss)
    r.planner = name
    if planner.lattice_path is not None:
        # both in joules by the full energy model, whatever the objective: the search's
        # route (optimal over the move set) and the route handed to OMPL (refined or not)
        r.extra["lattice_energy_j"] = ss.field_problem.physics.cost(*planner.lattice_path, "energy")
        r.extra["refined_energy_j"] = r.energy_j
        r.extra["refined"] = planner.last_refine is not None and planner.refined_cost != planner.lattice_cost
    r.extra["seconds"] = dt
    r.extra["compile_seconds"] = compiling.seconds
    r.extra["expansions"] = planner.last_result.expansions if planner.last_result is not None else 0
    return r
