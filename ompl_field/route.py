"""Route figures: the rows of the paper's Table 4 and the passability of a path.

Every figure is computed with the full energy model of :mod:`ompl_field.physics`,
whatever objective the route was planned with, so routes can be compared.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field as dc_field
from typing import TYPE_CHECKING, Any, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike

from .lattice import DUBINS_SAMPLE_CELLS, TurnRule
from .physics import Physics
from .validators.motion import motion_points

if TYPE_CHECKING:
    import ompl.geometric as og

__all__ = ["Route", "FLAT_DEG", "SLOPE_BINS", "route_table"]

#: Pieces with |driving slope| below this count as flat ground (degrees).
FLAT_DEG = 2.0
#: Bin edges of the driving-direction slope histogram (Fig. 13), degrees.
SLOPE_BINS = np.arange(-50.0, 55.0, 5.0)


@dataclass
class Route:
    """A route's vertices and figures, computed with the full energy model whatever the
    route was planned with: ``energy_j`` in joules, lengths, ascent, descent and flat in
    metres (horizontal, ``surface_length_m`` along the terrain), ``slope_violations`` and
    ``turn_violations`` counted on the route's pieces and vertices (a turn the vehicle
    cannot make: :meth:`TurnRule.violations`), ``tightest_turn_m`` the least fillet radius
    of its corners in metres (:meth:`TurnRule.tightest_turn_m`; ``inf``, None in
    :meth:`stats`, with at most one corner), ``zs`` the vertices' elevations in metres. :meth:`stats` gives them as a JSON-ready dict."""

    xs: np.ndarray
    ys: np.ndarray
    energy_j: float
    length_m: float
    surface_length_m: float
    length_by_class_m: dict
    uphill_distance_m: float    # horizontal distance driven up slopes of FLAT_DEG or more
    downhill_distance_m: float  # ... down slopes of FLAT_DEG or more
    flat_distance_m: float      # ... on slopes under FLAT_DEG
    elevation_gain_m: float     # total elevation climbed (sum of the rises)
    elevation_loss_m: float     # total elevation descended (sum of the drops, positive)
    slope_violations: int
    turn_violations: int
    slope_histogram: dict
    turn_counts: dict
    planner: str = ""
    objective: str = ""
    vehicle: str = ""
    zs: Optional[np.ndarray] = None
    extra: dict = dc_field(default_factory=dict)
    tightest_turn_m: float = float("inf")  # the least fillet radius of the route's corners (TurnRule.tightest_turn_m)

    @classmethod
    def from_points(cls, physics: Physics, xs: ArrayLike, ys: ArrayLike, turn_rule: Optional[TurnRule] = None,
                    planner: str = "", objective: str = "",
                    vertices: Optional[tuple[np.ndarray, np.ndarray]] = None,
                    turn_tolerance: float = 0.0) -> "Route":
        """Figures of the polyline through ``(xs, ys)``; ``vertices`` (xs, ys) are the
        planner's own states, where turns are counted (default: the points);
        ``turn_tolerance``: of :meth:`TurnRule.violations` (the samples of a curve)."""
        xs = np.asarray(xs, float)
        ys = np.asarray(ys, float)
        fx, fy = physics.subdivide(xs, ys)
        p = physics.pieces(fx, fy, "energy")
        names = physics.field.class_names
        by_class: dict = {}
        for code in np.unique(p.class_mid):
            by_class[names.get(int(code), f"class{int(code)}")] = float(p.d[p.class_mid == code].sum())
        hist, _ = np.histogram(np.clip(p.alpha_deg, -49.999, 49.999), bins=SLOPE_BINS, weights=p.d)
        tr = turn_rule or TurnRule(physics.vehicle, physics.field.cell_size)
        vx, vy = (xs, ys) if vertices is None else vertices
        phis = tr.turn_angles(vx, vy)
        nearest = np.round(phis / 45.0) * 45.0  # Fig. 14 bins: turns rounded to 45 degrees
        counts = {f"{a}": int(np.sum(nearest == a)) for a in (0, 45, 90, 135, 180)}
        flat = np.abs(p.alpha_deg) < FLAT_DEG
        return cls(
            xs=xs, ys=ys, zs=physics.field.elevation_at(xs, ys),
            energy_j=float(p.energy.sum()), length_m=float(p.d.sum()),
            surface_length_m=float(np.hypot(p.d, p.dz).sum()), length_by_class_m=by_class,
            uphill_distance_m=float(p.d[(~flat) & (p.alpha_deg > 0)].sum()),
            downhill_distance_m=float(p.d[(~flat) & (p.alpha_deg < 0)].sum()),
            flat_distance_m=float(p.d[flat].sum()),
            elevation_gain_m=float(np.clip(p.dz, 0.0, None).sum()),
            elevation_loss_m=float(-np.clip(p.dz, None, 0.0).sum()),
            slope_violations=int((~p.valid).sum()), turn_violations=int(tr.violations(vx, vy, turn_tolerance)),
            slope_histogram={f"{lo:g}..{lo + 5:g}": float(w) for lo, w in zip(SLOPE_BINS[:-1], hist)},
            turn_counts=counts, planner=planner, objective=objective, vehicle=physics.vehicle.name,
            tightest_turn_m=tr.tightest_turn_m(vx, vy))

    @classmethod
    def from_setup(cls, setup: og.SimpleSetup, path: Optional[og.PathGeometric] = None) -> "Route":
        """Figures of the setup's solution path (or ``path``); NoRouteError when the setup
        has none. ``setup`` comes from :func:`ompl_field.make_setup`. Dubins paths are
        sampled along their curves; their turns are smooth by construction.

        >>> import ompl_field as of
        >>> field = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
        >>> setup = of.make_setup(field, "medium", start=(100.0, 100.0), goal=(250.0, 300.0))
        >>> setup.setPlanner(of.EnergyAStar(setup.getSpaceInformation()))
        >>> print(setup.solve(10.0))
        Exact solution
        >>> route = of.Route.from_setup(setup)
        >>> f"{route.energy_j / 1e6:.2f} MJ over {route.length_m:.1f} m, {len(route.xs)} vertices"
        '12.97 MJ over 577.3 m, 19 vertices'
        >>> route.passable, route.planner
        (True, 'EnergyAStar')
        """
        prob = setup.field_problem
        if path is None:
            if not setup.haveSolutionPath():
                from .errors import NoRouteError

                raise NoRouteError("the setup has no solution path")
            path = setup.getSolutionPath()
        states = path.getStates()
        si = setup.getSpaceInformation()
        vx = np.array([s.getX() for s in states])
        vy = np.array([s.getY() for s in states])
        tol = 0.0
        if prob.space == "dubins" and len(states) > 1:
            # sampled every DUBINS_SAMPLE_CELLS of a cell along curves of radius r_min: the
            # samples of such an arc fillet at r_min cos(d / 2 r_min)
            d = prob.physics.field.cell_size * DUBINS_SAMPLE_CELLS
            tol = 1.0 - math.cos(min(d / (2.0 * max(prob.vehicle.min_turning_radius_m, 1e-3)), math.pi / 2))
            parts_x, parts_y = [vx[:1]], [vy[:1]]
            for a, b in zip(states[:-1], states[1:]):
                px, py, _ = motion_points(si, a, b, prob.physics, True)
                parts_x.append(px[1:])
                parts_y.append(py[1:])
            xs, ys = np.concatenate(parts_x), np.concatenate(parts_y)
            verts: Optional[tuple[np.ndarray, np.ndarray]] = (xs, ys)
        else:
            xs, ys, verts = vx, vy, None
        try:
            name = setup.getSolutionPlannerName()
        except Exception:
            name = ""
        return cls.from_points(prob.physics, xs, ys, prob.turn_rule, planner=name,
                               objective=prob.objective, vertices=verts, turn_tolerance=tol)

    def saving_vs(self, other: "Route") -> float:
        """Energy saved against ``other`` in percent (positive: this route is cheaper)."""
        return 100.0 * (other.energy_j - self.energy_j) / other.energy_j if other.energy_j > 0 else 0.0

    def _deprecated(self, old: str, new: str) -> float:
        import warnings

        warnings.warn(f"Route.{old} is deprecated: it is the horizontal distance driven on slopes, now "
                      f"Route.{new} (elevation climbed/descended: elevation_gain_m/elevation_loss_m)",
                      DeprecationWarning, stacklevel=3)
        return getattr(self, new)

    @property
    def ascent_m(self) -> float:
        """Deprecated name of :attr:`uphill_distance_m` (a distance, not elevation gain)."""
        return self._deprecated("ascent_m", "uphill_distance_m")

    @property
    def descent_m(self) -> float:
        """Deprecated name of :attr:`downhill_distance_m` (a distance, not elevation loss)."""
        return self._deprecated("descent_m", "downhill_distance_m")

    @property
    def flat_m(self) -> float:
        """Deprecated name of :attr:`flat_distance_m`."""
        return self._deprecated("flat_m", "flat_distance_m")

    @property
    def passable(self) -> bool:
        return self.slope_violations == 0 and self.turn_violations == 0

    def stats(self) -> dict[str, Any]:
        """The figures as a JSON-ready dict (Table 4 rows and passability)."""
        return {
            "planner": self.planner, "objective": self.objective, "vehicle": self.vehicle,
            "energy_j": self.energy_j, "length_m": self.length_m, "surface_length_m": self.surface_length_m,
            "length_by_class_m": self.length_by_class_m, "uphill_distance_m": self.uphill_distance_m,
            "downhill_distance_m": self.downhill_distance_m, "flat_distance_m": self.flat_distance_m,
            "elevation_gain_m": self.elevation_gain_m, "elevation_loss_m": self.elevation_loss_m,
            "slope_violations": self.slope_violations,
            "turn_violations": self.turn_violations, "passable": self.passable,
            "tightest_turn_m": self.tightest_turn_m if np.isfinite(self.tightest_turn_m) else None,
            "slope_histogram_m": self.slope_histogram, "turn_counts": self.turn_counts,
            "n_vertices": int(len(self.xs)), **self.extra,
        }


def route_table(routes: Sequence[tuple[str, Route, float]], reference: Optional[str] = None,
                by_class: bool = False) -> str:
    """Table-4 rows of ``[(name, Route, seconds)]``: length (per landcover class with
    ``by_class``), the distances driven uphill, downhill and on the flat, the elevation
    gained and lost, energy, the energy saved against the route named ``reference``,
    violations and time; a last line says which column is which."""
    ref = next((r for n, r, *_ in routes if n == reference), None)
    classes = sorted({c for _, r, *_ in routes for c in r.length_by_class_m}) if by_class else []
    w = max([26] + [len(n) + 2 for n, *_ in routes])
    cw = {c: max(10, len(c) + 4) for c in classes}  # "<class> m" and a gap
    hdr = (f"{'method':<{w}}{'length m':>10}" + "".join(f"{c + ' m':>{cw[c]}}" for c in classes)
           + f"{'uphill m':>10}{'downhill m':>11}{'flat m':>10}{'gain m':>9}{'loss m':>9}"
           + f"{'energy J':>12}{'saved':>8}{'viol':>6}{'time s':>8}")
    lines = [hdr, "-" * len(hdr)]
    for n, r, dt in routes:
        saved = f"{r.saving_vs(ref):.1f}%" if ref is not None and n != reference else "/"
        lines.append(f"{n:<{w}}{r.length_m:>10.1f}"
                     + "".join(f"{r.length_by_class_m.get(c, 0.0):>{cw[c]}.1f}" for c in classes)
                     + f"{r.uphill_distance_m:>10.1f}{r.downhill_distance_m:>11.1f}{r.flat_distance_m:>10.1f}"
                     f"{r.elevation_gain_m:>9.1f}{r.elevation_loss_m:>9.1f}{r.energy_j:>12.4g}{saved:>8}"
                     f"{r.slope_violations + r.turn_violations:>6}{dt:>8.3f}")
    lines.append(f"uphill/downhill/flat: horizontal distance driven on slopes of {FLAT_DEG:g} deg or more up, "
                 f"down, and under {FLAT_DEG:g} deg; gain/loss: elevation climbed and descended")
    lines.append((f"saved: energy saved against {reference} ('/': {reference} itself)" if ref is not None
                  else "saved: '/' (no reference route)")
                 + "; viol: moves breaking the vehicle's slope limits or turning rule; time s: planning time")
    return "\n".join(lines)
