"""The route service's work, without HTTP: one field and its vehicles held in memory,
queries in lon/lat answered as GeoJSON-ready dicts with the figures ``ompl-field plan``
gives (:meth:`ompl_field.Route.stats`).

A route is planned exactly as ``plan`` plans it (the same planner configuration, its
refinement included), so the same query gives the same route and energy. Every method
is safe to call from several threads at once: the field is read-only and the compiled
search releases the GIL.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Any, Callable, Mapping, Optional

import numpy as np

from ..errors import FieldError, ImpassablePointError, NoRouteError, OutOfBoundsError, TourError
from ..planner_settings import PlannerSettings
from .params import (MAX_LEVELS, MAX_POINTS, MAX_SOURCES, MAX_VIA, RequestError, check_known, read_bool,
                     read_levels, read_point, read_points, read_timeout, read_vehicle)

__all__ = ["RouteService", "PROFILE_POINTS", "LONLAT"]

log = logging.getLogger("ompl_field")

#: The CRS of every point the service takes and gives (RFC 7946).
LONLAT = "EPSG:4326"
#: Most samples of an elevation profile in a response (the page draws it; a route's own
#: profile has one sample every half cell).
PROFILE_POINTS = 400

#: A hook called in the worker before each search with the endpoint's name and the
#: request's query (tests hold a request there; None: nothing).
BeforeSolve = Optional[Callable[[str, Mapping[str, str]], None]]


class RouteService:
    """Routes, tours and energy matrices on ``field`` (a :class:`ompl_field.FieldModel`
    with a CRS), for the vehicle presets :data:`ompl_field.VEHICLES`.

    ``time_limit``: seconds a request may plan for at most (a request may ask for less
    with ``timeout``); ``default_vehicle``: the vehicle of a request that names none."""

    def __init__(self, field: Any, time_limit: float = 10.0, default_vehicle: str = "medium",
                 before_solve: BeforeSolve = None) -> None:
        from .. import VEHICLES

        if field.crs is None:
            raise FieldError(f"{field.name}: the route service needs a field with a CRS (it speaks lon/lat)")
        if not (math.isfinite(time_limit) and time_limit > 0):
            raise FieldError(f"time_limit must be a positive number of seconds, got {time_limit!r}")
        self.field = field
        self.time_limit = float(time_limit)
        self.vehicles = dict(VEHICLES)
        if default_vehicle not in self.vehicles:
            raise FieldError(f"unknown default vehicle {default_vehicle!r}; choose one of {', '.join(self.vehicles)}")
        self.default_vehicle = default_vehicle
        self.before_solve = before_solve

    # -- points ---------------------------------------------------------------------------

    def place(self, lonlat: tuple[float, float], name: str) -> tuple[float, float]:
        """A lon/lat point as working-CRS coordinates on a passable cell; RequestError 422
        naming ``name`` when it is outside the raster or on an impassable cell."""
        from ..problem import place_point

        try:
            x, y = place_point(self.field, lonlat, name, LONLAT)[:2]
        except OutOfBoundsError as exc:
            raise RequestError(422, name, str(exc), "out_of_bounds") from None
        except ImpassablePointError as exc:
            raise RequestError(422, name, str(exc), "impassable") from None
        except FieldError as exc:
            raise RequestError(400, name, str(exc)) from None
        return float(x), float(y)

    def lonlat(self, xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from ..export import to_lonlat

        return to_lonlat(self.field, xs, ys)

    def _line(self, route: Any) -> dict[str, Any]:
        """A route's GeoJSON LineString, lon/lat and elevation (metres)."""
        lon, lat = self.lonlat(route.xs, route.ys)
        zs = route.zs if route.zs is not None else self.field.elevation_at(route.xs, route.ys)
        return {"type": "LineString",
                "coordinates": [[float(a), float(b), round(float(z), 3)] for a, b, z in zip(lon, lat, zs)]}

    def _profile(self, xs: np.ndarray, ys: np.ndarray) -> dict[str, list[float]]:
        """The elevation profile (:func:`ompl_field.profile.profile_of`), at most
        :data:`PROFILE_POINTS` samples, the first and last kept."""
        from ..profile import profile_of

        d, z = profile_of(self.field, xs, ys)
        if len(d) > PROFILE_POINTS:
            keep = np.unique(np.linspace(0, len(d) - 1, PROFILE_POINTS).round().astype(int))
            d, z = d[keep], z[keep]
        return {"distance_m": [round(float(v), 2) for v in d], "elevation_m": [round(float(v), 2) for v in z]}

    # -- planning -------------------------------------------------------------------------

    def planner_config(self, text: Optional[str]) -> tuple[str, PlannerSettings]:
        """The name and EnergyAStar arguments of a planner configuration, as ``plan``
        makes them from ``--planner`` (EnergyAStar refined by default; the paper's
        searches as written)."""
        from ..benchmark.configs import field_settings, parse_config
        from ..benchmark.registry import PLAN_PLANNERS
        from ..planner import PAPER_BASELINES, PLAN_REFINE_TIME

        try:
            pc = parse_config((text or "EnergyAStar").strip() or "EnergyAStar", PLAN_PLANNERS, "planner")
        except FieldError as exc:
            msg = str(exc)
            raise RequestError(400, "planner", msg if msg.startswith("planner") else f"planner: {msg}") from None
        key = name = "energy-astar" if pc.planner == "EnergyAStar" else pc.planner
        cfg = PAPER_BASELINES[key]
        if cfg.search == "heading" and key == "energy-astar":
            cfg = cfg.replace(refine=True, refine_time=PLAN_REFINE_TIME)
            name = f"{name}+refine"
        if pc.params:
            try:
                cfg = field_settings(pc, cfg)
            except FieldError as exc:
                raise RequestError(400, "planner", f"planner: {exc}") from None
            name = pc.name
        return name, cfg

    def _plan(self, veh: Any, a: tuple[float, float], b: tuple[float, float], name: str, cfg: PlannerSettings,
              deadline: float, what: str) -> Any:
        """One leg from ``a`` to ``b`` (working CRS), as ``plan`` plans it, within the deadline."""
        from ..planner import plan_configs

        left = deadline - time.monotonic()
        if left <= 0:
            raise RequestError(504, None, f"{what}: the request's time limit ran out before it was planned", "timeout")
        if cfg.refine:  # the refinement stays within what is left of the request's time
            cfg = cfg.replace(refine_time=min(cfg.refine_time, left))
        try:
            return plan_configs(self.field, veh, a, b, [(name, cfg)], left)[0][1]
        except TimeoutError:
            raise RequestError(504, None, f"{what}: no route within the request's time limit", "timeout") from None
        except NoRouteError as exc:
            raise RequestError(422, None, f"{what}: no route for vehicle {veh.name}: {exc}", "no_route") from None

    def _hook(self, endpoint: str, query: Mapping[str, str]) -> None:
        if self.before_solve is not None:
            self.before_solve(endpoint, query)

    def route(self, query: Mapping[str, str], deadline: Optional[float] = None) -> dict[str, Any]:
        """``/route``: a GeoJSON Feature, the LineString lon/lat (and elevation), the
        properties :meth:`ompl_field.Route.stats` (as ``plan --json``), ``seconds``, the
        ``profile`` and, with via points, ``legs``. Via points split the route into legs
        planned one after another; the figures are those of the whole polyline.
        ``deadline`` (:func:`time.monotonic`): when the request's time is up, counted from
        its arrival (default: ``timeout`` from now)."""
        from .. import Physics, Route

        check_known(query, ("start", "goal", "via", "vehicle", "planner", "timeout"))
        t0 = time.monotonic()
        timeout = read_timeout(query.get("timeout"), "timeout", self.time_limit)
        deadline = min(t0 + timeout, deadline) if deadline is not None else t0 + timeout
        start = read_point(query.get("start"), "start")
        goal = read_point(query.get("goal"), "goal")
        via = read_points(query.get("via"), "via", 0, MAX_VIA)
        veh = read_vehicle(query.get("vehicle"), "vehicle", self.vehicles, self.default_vehicle)
        name, cfg = self.planner_config(query.get("planner"))
        names = ["start", *[f"via[{i}]" for i in range(len(via))], "goal"]
        pts = [self.place(p, n) for p, n in zip([start, *via, goal], names)]
        for i in range(len(pts) - 1):
            if pts[i] == pts[i + 1]:
                raise RequestError(422, names[i + 1], f"{names[i]} and {names[i + 1]} are the same point: there is "
                                                      f"no route to plan", "same_point")
        self._hook("route", query)
        legs = [self._plan(veh, a, b, name, cfg, deadline, f"{na} -> {nb}")
                for a, b, na, nb in zip(pts[:-1], pts[1:], names[:-1], names[1:])]
        if len(legs) == 1:
            route = legs[0]
        else:  # the legs joined at the via points: the figures of the whole polyline
            xs = np.concatenate([legs[0].xs] + [r.xs[1:] for r in legs[1:]])
            ys = np.concatenate([legs[0].ys] + [r.ys[1:] for r in legs[1:]])
            route = Route.from_points(Physics(self.field, veh), xs, ys, planner=name, objective=cfg.objective or "energy")
        props = route.stats()
        props.update(seconds=time.monotonic() - t0, vehicle=veh.name,
                     profile=self._profile(route.xs, route.ys))
        if len(legs) > 1:
            props["legs"] = [{"from": na, "to": nb, **{k: r.stats()[k] for k in (
                "energy_j", "length_m", "elevation_gain_m", "elevation_loss_m")}}
                for r, na, nb in zip(legs, names[:-1], names[1:])]
        return {"type": "Feature", "geometry": self._line(route), "properties": props}

    def _targets(self, query: Mapping[str, str]) -> dict[str, tuple[float, float]]:
        pts = read_points(query.get("points"), "points", 2, MAX_POINTS)
        return {f"P{i}": self.place(p, f"points[{i}]") for i, p in enumerate(pts)}

    def matrix(self, query: Mapping[str, str]) -> dict[str, Any]:
        """``/matrix``: the energy (J) of the least-energy lattice leg between every
        ordered pair of ``points`` (:func:`ompl_field.leg_matrix`, one multi-goal search
        per point; not refined), null where unreachable."""
        from .. import leg_matrix

        check_known(query, ("points", "vehicle"))
        veh = read_vehicle(query.get("vehicle"), "vehicle", self.vehicles, self.default_vehicle)
        targets = self._targets(query)
        self._hook("matrix", query)
        t0 = time.monotonic()
        M = leg_matrix(self.field, veh, targets, executor=_Inline())
        costs = [[float(c) if math.isfinite(c) else None for c in row] for row in M.costs]
        return {"vehicle": veh.name, "points": list(targets), "energy_j": costs,
                "unit": "J, from row to column (lattice legs, not refined)", "seconds": time.monotonic() - t0}

    def reach(self, query: Mapping[str, str], deadline: Optional[float] = None) -> dict[str, Any]:
        """``/reach``: the isochrones at the energy ``budgets`` (J) from the ``source``
        points (``to``: towards them), as a GeoJSON FeatureCollection of one MultiPolygon
        (lon/lat) per budget, the cells whose least energy is at most it
        (:func:`ompl_field.cost_surface`, swept up to the largest budget, and
        :meth:`ompl_field.CostSurface.isochrones`); the sweep stops at the request's
        deadline (504)."""
        from .. import cost_surface

        check_known(query, ("source", "budgets", "vehicle", "to", "timeout"))
        t0 = time.monotonic()
        timeout = read_timeout(query.get("timeout"), "timeout", self.time_limit)
        deadline = min(t0 + timeout, deadline) if deadline is not None else t0 + timeout
        sources = read_points(query.get("source"), "source", 1, MAX_SOURCES)
        levels = read_levels(query.get("budgets"), "budgets", MAX_LEVELS)
        veh = read_vehicle(query.get("vehicle"), "vehicle", self.vehicles, self.default_vehicle)
        to = read_bool(query.get("to"), "to", False)
        pts = [self.place(p, f"source[{i}]") for i, p in enumerate(sources)]
        self._hook("reach", query)
        end = deadline
        surf = cost_surface(self.field, veh, pts, to=to, budget=levels[-1], keep_routes=False,
                            should_stop=lambda: time.monotonic() >= end)
        if surf.status == "stopped":
            raise RequestError(504, None, "/reach: the sweep ran out of the request's time limit", "timeout")
        out = surf.isochrones(levels)
        out["properties"] = {"vehicle": veh.name, "to": to, "budgets_j": levels, "unit": "J",
                             "reached_cells": surf.reached, "expansions": surf.expansions,
                             "seconds": time.monotonic() - t0}
        return out

    def tour(self, query: Mapping[str, str]) -> dict[str, Any]:
        """``/tour``: the least-energy order visiting ``points`` from the first
        (:func:`ompl_field.plan_tour`, legs refined as ``plan`` refines a route), as a
        FeatureCollection of one LineString per leg with its figures; ``order`` and
        ``energy_j`` in the collection's properties."""
        from .. import plan_tour

        check_known(query, ("points", "vehicle", "closed", "refine"))
        veh = read_vehicle(query.get("vehicle"), "vehicle", self.vehicles, self.default_vehicle)
        closed = read_bool(query.get("closed"), "closed", False)
        refine = read_bool(query.get("refine"), "refine", True)
        targets = self._targets(query)
        self._hook("tour", query)
        t0 = time.monotonic()
        try:
            tour = plan_tour(self.field, veh, targets, start="P0", closed=closed, executor=_Inline(), refine=refine)
        except NoRouteError as exc:
            raise RequestError(422, "points", f"no tour for vehicle {veh.name}: {exc}", "no_route") from None
        except TourError as exc:
            raise RequestError(400, "points", str(exc)) from None
        feats = [{"type": "Feature", "geometry": self._line(leg["route"]),
                  "properties": {"from": leg["from"], "to": leg["to"], **leg["route"].stats(),
                                 "energy_j": leg["energy_j"]}} for leg in tour.legs]
        summary = tour.summary()
        return {"type": "FeatureCollection", "features": feats,
                "properties": {"vehicle": veh.name, "order": summary["order"], "energy_j": tour.energy_j,
                               "lattice_energy_j": tour.lattice_energy_j, "solver": tour.solver, "gap": tour.gap,
                               "length_m": float(sum(leg["route"].length_m for leg in tour.legs)),
                               "seconds": time.monotonic() - t0}}

    # -- descriptions ---------------------------------------------------------------------

    def vehicles_info(self) -> dict[str, Any]:
        return {"default": self.default_vehicle, "vehicles": [v.as_dict() for v in self.vehicles.values()]}

    def planners_info(self) -> dict[str, Any]:
        from ..benchmark.registry import PLAN_PLANNERS, planner_rows

        rows = [r for r in planner_rows() if r["name"] in PLAN_PLANNERS]
        return {"default": "EnergyAStar", "planners": rows,
                "note": "a configuration NAME[param=value,...] sets the planner's parameters, e.g. "
                        "EnergyAStar[moves=16,refine=0.5]; EnergyAStar is refined for 0.25 s by default, as plan does"}

    def field_info(self) -> dict[str, Any]:
        from ..crs import field_crs_label

        left, bottom, right, top = self.field.bounds
        lon, lat = self.lonlat(np.array([left, right, right, left]), np.array([bottom, bottom, top, top]))
        rows, cols = self.field.shape
        return {"name": self.field.name, "rows": int(rows), "cols": int(cols), "cell_size_m": self.field.cell_size,
                "crs": field_crs_label(self.field),
                "bounds_lonlat": [float(lon.min()), float(lat.min()), float(lon.max()), float(lat.max())],
                "time_limit_s": self.time_limit}


class _Inline:
    """An executor that runs each submitted call at once in the caller's thread: a
    request's searches stay on its own worker (no pool of threads inside a worker)."""

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        from concurrent.futures import Future

        fut: Future = Future()
        try:
            fut.set_result(fn(*args))
        except BaseException as exc:  # handed to the caller through the future, as a pool does
            fut.set_exception(exc)
        return fut
