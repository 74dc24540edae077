"""Problem setup: a field and a vehicle become an OMPL ``SimpleSetup``.

The raster extent bounds an SE(2) space (yaw = driving direction). ``space="lattice"``
uses straight motions between states (``SE2StateSpace``); ``space="dubins"`` uses
``DubinsStateSpace(rho)`` with rho the vehicle's minimum turning radius. Start and goal
are map coordinates, snapped to the centres of their cells (the lattice's states); the
goal is reached in any heading: it is a ``GoalStates`` holding the goal position in all
eight lattice headings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Sequence, Union

import numpy as np
import ompl.base as ob
import ompl.geometric as og

from .errors import FieldError, ImpassablePointError
from .lattice import TurnRule, lattice_yaw, wrap_yaw
from .objective_kinds import OBJECTIVES
from .objectives import OBJECTIVE_CLASSES, FieldObjective
from .physics import Physics
from .terrain import FieldModel
from .validators import FieldMotionValidator, FieldStateValidityChecker
from .vehicles import Vehicle, vehicle as get_vehicle

__all__ = ["make_setup", "release_setup", "check_point", "place_point", "FieldProblem", "problem_of", "SPACES", "OBJECTIVE_CLASSES", "lattice_yaw", "wrap_yaw"]

SPACES = ("lattice", "dubins")
# OBJECTIVE_CLASSES (from ompl_field.objectives): the OMPL objective class of each objective


@dataclass
class FieldProblem:
    """Everything the field components share for one planning problem, and the setup's
    Python-side OMPL objects by name (nanobind keeps no reference to them: this record,
    held by the setup and its SpaceInformation, keeps them alive)."""

    field: FieldModel
    vehicle: Vehicle
    physics: Physics
    turn_rule: TurnRule
    objective: str                 # the objective's name (OBJECTIVES)
    space: str                     # "lattice" or "dubins"
    start_xy: tuple[float, float]  # cell centres, map units of the field's CRS
    goal_xy: tuple[float, float]
    start_cell: tuple[int, int]    # (row, col)
    goal_cell: tuple[int, int]
    start_yaw: float               # radians in [-pi, pi)
    space_information: ob.SpaceInformation
    state_space: ob.StateSpace
    validity_checker: FieldStateValidityChecker
    motion_validator: FieldMotionValidator
    optimization_objective: FieldObjective
    goal: ob.GoalStates            # the goal position in the eight lattice headings

    @property
    def path_width(self) -> float:
        return self.turn_rule.path_width


def problem_of(si: ob.SpaceInformation) -> FieldProblem:
    """The FieldProblem attached to a SpaceInformation by :func:`make_setup`."""
    prob = getattr(si, "field_problem", None)
    if prob is None:
        raise FieldError("this SpaceInformation was not built by ompl_field.make_setup")
    return prob


def release_setup(ss: og.SimpleSetup) -> None:
    """Free ``ss`` (made by :func:`make_setup`) and its Python-side objects once the caller
    is done with it: it may not plan again afterwards. The SpaceInformation's C++ side
    holds its motion validator's Python object, which holds the SpaceInformation back: a
    loop through the bindings that Python's cycle collector cannot see. So the validators
    are replaced by stand-ins built on a SpaceInformation of their own (one for the
    process), and the record is unlinked. Without this every setup a long-running process makes (a
    route service, a QGIS session) stays in memory with its validators."""
    global _RELEASED
    if _RELEASED is None:
        space = ob.SE2StateSpace()
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0.0)
        bounds.setHigh(1.0)
        space.setBounds(bounds)
        holder = ob.SpaceInformation(space)
        _RELEASED = (holder, _NothingValid(holder), _NoMotion(holder))
    si = ss.getSpaceInformation()
    ss.setStateValidityChecker(_RELEASED[1])
    si.setMotionValidator(_RELEASED[2])
    for owner in (ss, si):
        if getattr(owner, "field_problem", None) is not None:
            del owner.field_problem


class _NothingValid(ob.StateValidityChecker):
    """The validity checker of a released setup: no state is valid."""

    def isValid(self, state: Any) -> bool:
        return False


class _NoMotion(ob.MotionValidator):
    """The motion validator of a released setup: no motion is valid."""

    def checkMotion(self, *args: Any) -> bool:
        return False


#: the stand-ins :func:`release_setup` hands a released setup, made on first use
_RELEASED: Optional[tuple[ob.SpaceInformation, _NothingValid, _NoMotion]] = None


def check_point(field: FieldModel, xy: Sequence[float], what: str, crs: Any = None,
                yaw: bool = False) -> tuple[int, int]:
    """Cell of a start/goal/target given in ``crs`` (default the field's working CRS);
    raises OutOfBoundsError (with the bounds in ``crs``) or ImpassablePointError; ``yaw``
    as for :func:`place_point`."""
    x, y = place_point(field, xy, what, crs, yaw=yaw)[:2]
    return field.world_to_cell(x, y, what)


def place_point(field: FieldModel, xy: Sequence[float], what: str, crs: Any = None,
                yaw: bool = False) -> tuple[float, ...]:
    """``xy``, ``(x, y)`` (or with ``yaw=True`` also ``(x, y, yaw)``, a start's heading)
    given in ``crs``, as working-CRS coordinates of ``field`` on a passable cell; errors
    name ``what`` and show the point and the bounds in ``crs``: a DEM file's own bounds
    when ``crs`` is its CRS (a geographic DEM's lon/lat, not those of the grid it was
    reprojected to). A point beyond the file's edge is outside the raster even where the
    reprojected grid reaches; when the point is outside but its swapped coordinates are
    not, the error says so. FieldError for a point of another length, or whose
    coordinates are not numbers (a bool is not one)."""
    from .crs import as_crs, format_xy
    from .errors import OutOfBoundsError

    shape = "(x, y) or (x, y, yaw)" if yaw else "(x, y)"
    try:
        n = len(xy)
    except TypeError:
        n = -1
    if n not in ((2, 3) if yaw else (2,)) or any(isinstance(v, (bool, np.bool_)) for v in tuple(xy)):
        raise FieldError(f"{what} must be map coordinates {shape}, got {xy!r}")
    try:
        x, y = float(xy[0]), float(xy[1])
        if n == 3:
            float(xy[2])
    except (TypeError, ValueError, IndexError):
        raise FieldError(f"{what} must be map coordinates {shape} (numbers), got {xy!r}") from None
    crs = as_crs(crs, "crs")
    if crs is not None and crs == field.crs:
        crs = None
    wx, wy, *rest = to_working_point(field, (x, y, *tuple(xy)[2:]), crs)
    if not _inside(field, wx, wy, x, y, crs):
        raise OutOfBoundsError(_outside_text(field, what, x, y, crs)) from None
    r, c = field.world_to_cell(wx, wy, what)
    if not field.passable_at(r, c):
        where = f" in {_label(crs)}" if crs is not None else ""
        raise ImpassablePointError(f"{what} ({format_xy(x, y, crs)}){where} lies on {field.describe_cell(r, c)}, "
                                   f"impassable")
    return (wx, wy, *rest)


def to_working_point(field: FieldModel, xy: Sequence[float], crs: Any) -> tuple:
    """:func:`ompl_field.crs.to_working`, with non-finite results (a point the projection
    cannot take) as NaN rather than an error."""
    from .crs import to_working

    try:
        return to_working(field, xy, crs)
    except Exception:  # pyproj raises ProjError for points beyond the projection's domain
        return (math.nan, math.nan, *tuple(xy)[2:])


def _label(crs: Any) -> str:
    from .crs import crs_label

    return str(crs_label(crs))


def _file_bounds(field: FieldModel, crs: Any) -> Optional[tuple]:
    """The DEM file's own (left, bottom, right, top) when the points are in its CRS."""
    sb = getattr(field, "source_bounds", None)
    if sb is None or crs is None or field.source_crs is None or crs != field.source_crs:
        return None
    return tuple(sb)


def _inside(field: FieldModel, wx: float, wy: float, x: float, y: float, crs: Any) -> bool:
    """Inside the working grid and, for a field read from a file in another CRS, inside
    the file's own extent (the reprojected grid's box reaches beyond it)."""
    if not (math.isfinite(wx) and math.isfinite(wy) and field.contains(wx, wy)):
        return False
    fb = _file_bounds(field, crs)
    if fb is not None:
        return fb[0] <= x <= fb[2] and fb[1] <= y <= fb[3]
    sb = getattr(field, "source_bounds", None)
    if sb is not None and field.source_crs is not None and field.source_crs != field.crs:
        from .crs import from_working

        sx, sy = from_working(field, (wx, wy), field.source_crs)
        return sb[0] <= sx <= sb[2] and sb[1] <= sy <= sb[3]
    return True


def _outside_text(field: FieldModel, what: str, x: float, y: float, crs: Any) -> str:
    from .crs import bounds_in, format_bounds, format_xy

    bounds = _file_bounds(field, crs) or bounds_in(field, crs)
    where = f" in {_label(crs)}" if crs is not None else ""
    text = f"{what} ({format_xy(x, y, crs)}){where} is outside the raster bounds {format_bounds(bounds, crs)}"
    swx, swy, *_ = to_working_point(field, (y, x), crs)
    if _inside(field, swx, swy, y, x, crs):
        order = "lon, lat" if crs is not None and getattr(crs, "is_geographic", False) else "x, y"
        text += f"; swapped, ({format_xy(y, x, crs)}) is inside: give {order}, in that order"
    return text


def _bounds(field: FieldModel) -> ob.RealVectorBounds:
    left, bottom, right, top = field.bounds
    b = ob.RealVectorBounds(2)
    b.setLow(0, left)
    b.setHigh(0, right)
    b.setLow(1, bottom)
    b.setHigh(1, top)
    return b


def make_setup(field: FieldModel, vehicle: Union[str, Vehicle], start: Sequence[float], goal: Sequence[float],
               objective: str = "energy", space: str = "lattice", path_width: float = 6.0,
               goal_threshold: Optional[float] = None, uniform_mu: Optional[float] = None,
               crs: Any = None) -> og.SimpleSetup:
    """An ``og.SimpleSetup`` for driving ``vehicle`` across ``field`` from start to goal.

    ``start`` and ``goal`` are map coordinates of the field's CRS (``field.crs``). Each
    snaps to the centre of the cell that contains it: the start state and the goal states
    lie on cell centres, the lattice's states. A point outside the raster raises
    OutOfBoundsError, one on an impassable cell ImpassablePointError. The goal is an
    ``ob.GoalStates`` of eight states, the goal cell's centre in each of the eight lattice
    headings (the goal is reached in any heading), with OMPL's goal threshold a quarter
    of a cell unless ``goal_threshold`` says otherwise.

    Parameters
    ----------
    field : the terrain (:class:`ompl_field.FieldModel`).
    vehicle : a :class:`ompl_field.Vehicle` or a preset name (:func:`ompl_field.vehicle`).
    start : ``(x, y)`` or ``(x, y, yaw)``. ``yaw`` is the start state's driving direction
        in radians, brought into SO2's range [-pi, pi). Without it the start faces the
        goal if the vehicle may stand so on the start cell, else it takes the first
        lattice heading it may stand in (E, NE, N, NW, W, SW, S, SE, in that order);
        ImpassablePointError when it may stand in none. The start has no arrival
        heading: no planner's first move is turn-checked (docs/architecture.md, "The turning model"); the yaw only
        decides whether the start state itself is valid (the stance's slopes).
    goal : ``(x, y)``.
    objective : ``energy``, ``energy-no-landcover``, ``energy-no-terrain`` (costs in
        joules), ``planar`` or ``surface`` (metres); see :data:`ompl_field.OBJECTIVES`.
    space : ``lattice`` (SE2, straight motions) or ``dubins`` (forward-only car with the
        vehicle's minimum turning radius).
    path_width : width of the path for the turning rule, metres (the paper: 6).
    goal_threshold : OMPL goal tolerance in map units; default a quarter of a cell.
    uniform_mu : the friction coefficient of ``energy-no-landcover`` (default: the median
        of the field's passable cells).
    crs : the CRS of ``start`` and ``goal`` (e.g. ``"EPSG:4326"`` for lon/lat, or
        ``field.source_crs``); default the field's working CRS ``field.crs``.

    Returns
    -------
    The setup, carrying ``setup.field_problem`` (a :class:`FieldProblem`: the snapped
    cells and points, the start yaw, the validators, the objective, the goal). Keep the
    setup alive while planning: it owns the Python validators and objective.

    Examples
    --------
    >>> import ompl_field as of
    >>> field = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
    >>> setup = of.make_setup(field, "medium", start=(100.0, 100.0), goal=(250.0, 300.0))
    >>> prob = setup.field_problem
    >>> prob.start_xy, prob.goal_xy          # snapped to the cells' centres
    ((105.0, 105.0), (255.0, 285.0))
    >>> prob.start_cell, prob.goal_cell      # (row, col), row 0 the northern edge
    ((8, 3), (2, 8))
    >>> prob.goal.getStateCount(), prob.goal.getThreshold()
    (8, 7.5)
    """
    veh = get_vehicle(vehicle)
    if objective not in OBJECTIVES:
        raise FieldError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    if space not in SPACES:
        raise FieldError(f"space must be one of {', '.join(SPACES)}, got {space!r}")
    if not (isinstance(path_width, (int, float)) and math.isfinite(path_width) and path_width > 0):
        raise FieldError(f"path_width must be a positive number of metres, got {path_width}")
    if crs is not None:
        start, goal = place_point(field, start, "start", crs, yaw=True), place_point(field, goal, "goal", crs)
    sr, sc = check_point(field, start, "start", yaw=True)
    gr, gc = check_point(field, goal, "goal")
    physics = Physics(field, veh, uniform_mu=uniform_mu)
    sx, sy = (float(v) for v in field.cell_to_world(sr, sc))
    gx, gy = (float(v) for v in field.cell_to_world(gr, gc))
    if len(start) >= 3:
        syaw = wrap_yaw(float(start[2]))
    else:
        # face the goal if the vehicle may stand so, else the first lattice heading it may
        # (atan2 gives pi, outside SO2's range, for a goal due west)
        toward = wrap_yaw(math.atan2(gy - sy, gx - sx))
        cands = [toward] + [lattice_yaw(k) for k in range(8)]
        ok = [a for a in cands if physics.state_ok(sx, sy, a)]
        if not ok:
            raise ImpassablePointError(
                f"start ({start[0]:.6g}, {start[1]:.6g}) is too steep for vehicle {veh.name} in every heading")
        syaw = ok[0]
    if space == "lattice":
        sp = ob.SE2StateSpace()
    else:
        sp = ob.DubinsStateSpace(max(veh.min_turning_radius_m, 1e-3))
    sp.setBounds(_bounds(field))
    ss = og.SimpleSetup(sp)
    si = ss.getSpaceInformation()
    turn_rule = TurnRule(veh, field.cell_size, path_width)
    svc = FieldStateValidityChecker(si, physics)
    mv = FieldMotionValidator(si, physics, turn_rule, dubins=(space == "dubins"), start_xy=(sx, sy))
    ss.setStateValidityChecker(svc)
    si.setMotionValidator(mv)
    obj = OBJECTIVE_CLASSES[objective](si, physics, dubins=(space == "dubins"), goal_xy=(gx, gy))
    ss.setOptimizationObjective(obj)
    st = sp.allocState()
    st.setX(sx)
    st.setY(sy)
    st.setYaw(syaw)
    ss.setStartState(st)
    goals = ob.GoalStates(si)
    for k in range(8):
        g = sp.allocState()
        g.setX(gx)
        g.setY(gy)
        g.setYaw(lattice_yaw(k))
        goals.addState(g)
    goals.setThreshold(goal_threshold if goal_threshold is not None else 0.25 * field.cell_size)
    ss.setGoal(goals)
    # the record keeps the Python-side objects alive as long as the setup (nanobind holds no
    # reference to them) and the SpaceInformation's wrapper, which carries it too
    prob = FieldProblem(field, veh, physics, turn_rule, objective, space, (sx, sy), (gx, gy),
                        (sr, sc), (gr, gc), syaw, space_information=si, state_space=sp, validity_checker=svc,
                        motion_validator=mv, optimization_objective=obj, goal=goals)
    ss.field_problem = prob
    si.field_problem = prob
    return ss
