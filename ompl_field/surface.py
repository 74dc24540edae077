"""Cost surfaces: the least energy from one or several sources to every cell, or from every
cell to them, with the vehicle's physics, slope and turning rules.

:func:`cost_surface` runs one sweep of the search kernel per source
(:func:`ompl_field.search_sweep.field_sweep`: Dijkstra over (cell, heading) states with no goal,
the moves, costs and rules of EnergyAStar's lattice search) and keeps, per cell, the least
cost over the cell's arrival headings and over the sources. The :class:`CostSurface` it
returns holds the costs (``energy``, joules under the default objective; ``inf`` where
unreachable or over the budget), the direction of each cell's least-cost route
(``direction``) and the sweeps' state costs, from which :meth:`CostSurface.route_to` reads
the least-cost route to (or from) any cell without searching again: EnergyAStar's lattice
optimum between that cell and its best source.

>>> import numpy as np, ompl_field as of
>>> f = of.FieldModel.from_arrays(np.zeros((5, 5)), np.full((5, 5), 2), 10.0)
>>> s = of.cost_surface(f, "medium", [(5.0, 45.0)])        # the north-west cell's centre
>>> s.energy.shape, float(s.energy[0, 0]), bool(s.energy[4, 4] > s.energy[0, 1])
((5, 5), 0.0, True)
>>> r = s.route_to(45.0, 5.0)
>>> abs(r.energy_j - float(s.energy[4, 4])) <= 1e-9 * r.energy_j
True
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field as dc_field
from pathlib import Path
from typing import Any, Optional, Sequence, Union

import numpy as np

from .compiling import compile_clock
from .errors import FieldError
from .isochrones import COST_NODATA, DIRECTION_NODATA, level_features, write_surface_outputs
from .physics import Physics
from .problem import check_point
from .route import Route
from .move_sets import PAPER_MOVES, check_moves
from .search_sweep import Sweep, field_sweep
from .terrain import FieldModel
from .vehicles import Vehicle, vehicle as get_vehicle

__all__ = ["CostSurface", "cost_surface", "DIRECTION_NODATA", "COST_NODATA"]

log = logging.getLogger("ompl_field")



@dataclass
class CostSurface:
    """What :func:`cost_surface` returns.

    ``energy``: (rows, cols) float64, the least cost (the objective's unit: joules for
    energy) between each cell and its nearest source (``inf``: unreachable, or over
    ``budget``); ``source_index``: (rows, cols) int, which source that is (-1: none; made
    from ``energy`` on each call for a single source, kept for several);
    ``direction``: (rows, cols) float32, the azimuth in degrees clockwise from north of the
    last move into the cell on its least-cost route (``to``: of the first move out of it,
    towards the sources), :data:`DIRECTION_NODATA` where there is none (made on each call
    from ``moves``, the index of that move, -1 for none, and ``azimuths``, each move's
    azimuth: 1 or 2 bytes a cell are kept, not 4); ``sources``: the
    source cells' centres (working CRS); ``seconds``: of sweeping (numba's compilation
    on a first run left out); ``status``: ``"exhausted"`` (every reachable cell),
    ``"budget"`` (stopped at ``budget``) or ``"stopped"`` (``should_stop`` said so: the
    sources swept until then)."""

    field: FieldModel
    physics: Physics
    sources: list
    to: bool
    objective: str
    energy: np.ndarray
    nearest: Optional[np.ndarray] = dc_field(repr=False)  # (rows, cols) the source index; None: one source
    moves: np.ndarray = dc_field(repr=False)  # (rows, cols) the move index behind ``direction``, -1: none
    azimuths: np.ndarray = dc_field(repr=False)  # float32, each move's azimuth
    budget: float
    status: str
    seconds: float
    expansions: int
    sweeps: list = dc_field(repr=False, default_factory=list)

    @property
    def reached(self) -> int:
        """Cells with a finite cost."""
        flat = self.energy.reshape(-1)
        return sum(int(np.count_nonzero(np.isfinite(flat[lo:lo + _BLOCK]))) for lo in range(0, flat.size, _BLOCK))

    @property
    def source_index(self) -> np.ndarray:
        """(rows, cols): the index of each cell's nearest source, -1 where none."""
        if self.nearest is not None:
            return self.nearest
        return np.where(np.isfinite(self.energy), 0, -1).astype(np.int8)

    @property
    def direction(self) -> np.ndarray:
        """(rows, cols) float32: the azimuth in degrees clockwise from north of the last move
        into each cell on its least-cost route (``to``: of the first move out of it),
        :data:`DIRECTION_NODATA` where there is none; made from ``moves`` on each call."""
        return self.direction_rows(0, self.moves.shape[0])

    def direction_rows(self, r0: int, r1: int) -> np.ndarray:
        """:attr:`direction`'s rows ``r0`` to ``r1 - 1``."""
        m = self.moves[r0:r1]
        if self.azimuths.size == 0:  # (stopped before the first source was swept)
            return np.full(m.shape, DIRECTION_NODATA, dtype=np.float32)
        out = self.azimuths[np.maximum(m, 0)]
        out[m < 0] = DIRECTION_NODATA
        return out

    def largest(self) -> Optional[float]:
        """The largest cost of a reached cell (None: none), read without a copy of the costs."""
        top = -math.inf
        flat = self.energy.reshape(-1)
        for lo in range(0, flat.size, _BLOCK):
            blk = flat[lo:lo + _BLOCK]
            top = max(top, float(np.max(blk, where=np.isfinite(blk), initial=-math.inf)))
        return top if top > -math.inf else None

    def route_to(self, x: float, y: float) -> Route:
        """The least-cost route between (x, y) (working CRS) and its best source: from the
        source to it, or with ``to`` from it to the source, as a :class:`Route` through
        the cells' centres (its ``energy_j`` is the surface's cost there, to rounding).
        :class:`ompl_field.NoRouteError` where the cell has no cost."""
        from .errors import NoRouteError

        f = self.field
        r, c = check_point(f, (float(x), float(y)), "point")
        i = int(self.nearest[r, c]) if self.nearest is not None else 0 if math.isfinite(self.energy[r, c]) else -1
        if i < 0:
            raise NoRouteError(f"no route for vehicle {self.physics.vehicle.name} between ({x:g}, {y:g}) and the "
                               f"sources{' within the budget' if math.isfinite(self.budget) else ''}")
        if not self.sweeps:
            raise ValueError("this surface was made with keep_routes=False: it keeps no routes")
        path = self.sweeps[i].route(r * f.shape[1] + c)
        if path is None:  # pragma: no cover - a reached cell always has its route
            raise NoRouteError(f"the route to ({x:g}, {y:g}) could not be read back")
        xs, ys = f.cell_to_world(path[0], path[1])
        return Route.from_points(self.physics, np.atleast_1d(xs), np.atleast_1d(ys), planner="cost-surface",
                                 objective=self.objective)

    def isochrones(self, levels: Sequence[float]) -> dict:
        """RFC 7946 GeoJSON (lon/lat): one MultiPolygon feature per level, the cells whose
        cost is at most that level (``properties.level`` in the objective's unit)."""
        return level_features(self.field, self.energy, levels)

    def write(self, tif: Union[str, Path], direction: Optional[Union[str, Path]] = None,
              isochrones: Optional[Union[str, Path]] = None, levels: Sequence[float] = (),
              png: Optional[Union[str, Path]] = None, release: bool = False) -> list[str]:
        """The cost GeoTIFF (float32, :data:`COST_NODATA` where there is no cost; the
        working grid and CRS), and optionally the direction GeoTIFF, the isochrones'
        GeoJSON at ``levels`` and a PNG map: all replaced or none. The rasters are
        written window by window (no whole-grid copy). ``release``: the surface's
        arrays are emptied once the rasters and isochrones are written, before the map
        is drawn (the memory of a surface that is only written out; nothing can be read
        of it after)."""
        return write_surface_outputs(self, tif, direction, isochrones, levels, png,
                                     self._release if release else None)

    def _release(self) -> None:
        self.energy = np.empty((0, 0))
        self.nearest = None
        self.moves = np.empty((0, 0), dtype=self.moves.dtype)
        self.sweeps = []


def cost_surface(field: FieldModel, vehicle: Union[str, Vehicle], sources: Sequence[tuple[float, float]], *,
                 to: bool = False, objective: str = "energy", moves: int = PAPER_MOVES, turning: bool = True,
                 budget: Optional[float] = None, constraints: bool = True, path_width: float = 6.0,
                 table: Optional[np.ndarray] = None, keep_routes: bool = True,
                 should_stop: Any = None) -> CostSurface:
    """The least cost from the ``sources`` ((x, y) in the field's working CRS; each on a
    passable cell, else :class:`ompl_field.ImpassablePointError` /
    :class:`ompl_field.OutOfBoundsError`) to every cell, or with ``to`` from every cell to
    the nearest source (up- and downhill costs differ), minimised over the arrival
    headings, under the lattice of EnergyAStar: ``objective``, ``moves`` (a size of
    :data:`ompl_field.move_sets.MOVE_SETS`), ``turning`` (the vehicle's turn table, the
    run counters where they bind, or the bend primitives on fine cells),
    ``constraints`` (the slope limits), ``path_width`` and ``table`` (a turn table
    ``[arrival, next]`` instead of the vehicle's) as for
    :func:`ompl_field.search.field_search`; ``should_stop()`` True ends the sweeps
    (status ``"stopped"``). ``keep_routes`` False drops each sweep's state costs once its
    cells are read (the memory of a surface that is only written out; :meth:`route_to`
    then raises). ``budget`` (> 0): the search stops once every
    state left costs more; cells over it have no cost. One sweep per source (memory: one
    search's state costs per source, 8 bytes per (cell, heading) state)."""
    veh = get_vehicle(vehicle)
    check_moves(moves, FieldError)
    if budget is not None and not (budget > 0):
        raise FieldError(f"budget must be a positive number, got {budget!r}")
    if not sources:
        raise FieldError("at least one source is needed")
    cells = [check_point(field, (float(x), float(y)), f"source {i}") for i, (x, y) in enumerate(sources)]
    phys = Physics(field, veh)
    stop = math.inf if budget is None else float(budget)
    rows, cols = field.shape
    n = rows * cols
    best = move = np.empty(0)
    # the nearest source of each cell, kept with several sources (one: every reached cell's is 0)
    index = np.full(n, -1, dtype=np.int8 if len(cells) < 128 else np.int32) if len(cells) > 1 else None
    sweeps: list[Sweep] = []
    azimuths = np.empty(0, dtype=np.float32)
    expansions, seconds, status = 0, 0.0, "exhausted"
    for i, cell in enumerate(cells):
        with compile_clock() as compiling:  # a first run's compilation is not sweeping time
            sw = field_sweep(phys, cell, objective=objective, constraints=constraints, turning=turning,
                             table=table, path_width=path_width, moves=moves, reverse=to, budget=stop,
                             should_stop=should_stop)
        if sw.status == "timeout":  # ``should_stop``: the sources swept so far
            status = "stopped"
            break
        if sw.status == "done":
            status = "budget"
        cost, arg = sw.cell_costs(consume=not keep_routes)
        if i == 0:  # (no copies: a large grid's one source)
            best, move = cost, arg
            azimuths = _azimuths(sw)  # (the same moves for every source)
        for lo in range(0, n if index is not None else 0, _BLOCK):  # (by blocks: no whole-grid temporaries)
            assert index is not None
            hi = min(n, lo + _BLOCK)
            c, b = cost[lo:hi], best[lo:hi]
            if i == 0:
                index[lo:hi][np.isfinite(c)] = 0
                continue
            better = c < b
            b[better] = c[better]
            index[lo:hi][better] = i
            move[lo:hi][better] = arg[lo:hi][better]
        del cost, arg
        expansions += sw.expansions
        swept = max(0.0, sw.seconds - compiling.seconds)
        seconds += swept
        log.info("cost surface: source %d of %d, %d expansions, %.3f s", i + 1, len(cells), sw.expansions, swept)
        if keep_routes:
            sweeps.append(sw)
        del sw  # (without keep_routes its state costs go now)
    if best.size == 0:  # (stopped before the first source was swept)
        best, move = np.full(n, np.inf), np.full(n, -1, dtype=np.int8)
    for lo in range(0, n, _BLOCK):  # over the budget: no cost, no source, no move
        b = best[lo:lo + _BLOCK]
        gone = ~(b <= stop)
        b[gone] = np.inf
        if index is not None:
            index[lo:lo + _BLOCK][gone] = -1
        move[lo:lo + _BLOCK][gone] = -1
    srcs = [tuple(float(v) for v in field.cell_to_world(r, c)) for r, c in cells]
    return CostSurface(field, phys, srcs, bool(to), objective, best.reshape(rows, cols),
                       index.reshape(rows, cols) if index is not None else None, move.reshape(rows, cols), azimuths,
                       stop, status, seconds, expansions, sweeps)


#: Cells per block of the whole-grid steps (a few MB of temporaries each).
_BLOCK = 1 << 20


def _azimuths(sw: Sweep) -> np.ndarray:
    """The azimuth (degrees clockwise from north, float32) of each of the sweep's moves."""
    mv = sw.source.move_set
    az = np.degrees(np.arctan2(np.asarray(mv.ux, dtype=np.float64), np.asarray(mv.uy, dtype=np.float64))) % 360.0
    return az.astype(np.float32)
