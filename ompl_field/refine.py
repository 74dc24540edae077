"""Continuous refinement of a lattice route: shortcuts and vertex sliding that only ever
lower its cost and keep every rule the OMPL validators apply.

EnergyAStar is optimal over its move set (the 8-direction lattice): an 8-direction path
can be up to 8.2 % longer than a straight line. :func:`refine_route` post-optimises the
lattice route in continuous space, so the refined route is an upper bound of the
continuous optimum (and never above the lattice optimum). Two moves, repeated until the
budget is spent or nothing improves:

- **shortcut**: replace the sub-polyline between vertices ``i`` and ``j`` by one straight
  segment (every ``j`` up to ``window + 1`` vertices ahead is tried at once, the largest
  saving is taken);
- **slide**: move an interior vertex by a step ``h`` in one of eight compass directions or
  toward its neighbours' chord, ``h`` halved from one cell down to ``min_step`` cells when
  a sweep finds nothing.

At a local optimum (nothing moves at the smallest step, no shortcut is left) the shortcut
window is widened four-fold up to ``max_window`` (by default no widening) and both moves
go on; else the refinement ends there.

A change is accepted only if the route's cost strictly decreases and every rule still
holds, judged by the same code the OMPL components use:

- each segment is valid as the motion validator sees it: cut into the pieces of
  :meth:`Physics.subdivide`, every piece valid (:attr:`Pieces.valid`: passable end cells,
  ascent, descent, cross slope, the test of :meth:`Physics.segment_valid`) and the vehicle
  able to stand at every piece's end facing the segment (:meth:`Physics.states_ok`);
- the start stance: the vehicle may stand on the start facing the first segment (the
  lattice's own start rule, :meth:`Physics.start_headings`);
- the turning rule at every interior vertex: the ring rule (docs/architecture.md, "The turning model") with the
  tangent length the longer adjacent segment (:meth:`TurnRule.violations`, what
  :class:`ompl_field.Route` counts), and, where the motion validator applies the lattice
  table (the outgoing segment is one lattice step and both directions are lattice
  headings), that table (:meth:`FieldMotionValidator.checkMotion`);
- with bend primitives (:attr:`TurnRule.primitives`, fine cells), instead of the ring
  rule: every corner of the route has a fillet radius of at least the vehicle's minimum
  turning radius, judged for each change on the corners it can change (two on either
  side: a fillet depends on the neighbouring corners, :meth:`_Checker.fillets_ok`) and on
  the whole result (:meth:`TurnRule.violations`; a result that breaks it returns the input
  route);
- no new segment crosses an impassable cell (sampled every :data:`CROSS_SAMPLE_CELLS`
  of a cell; stricter than the validators, which see the pieces' end cells);
- the cost is the objective's piece cost, the same pieces as :meth:`Physics.cost` and
  OMPL's ``path.cost(objective)`` (each segment subdivided on its own).

The result is checked once more with :meth:`Physics.cost`, :meth:`Physics.segment_valid`
and :meth:`Physics.states_ok` on the whole route; when that check does not confirm a
strict decrease the input route is returned unchanged. The vertices' yaws
(:attr:`RefineResult.yaws`) are each segment's driving direction on arrival (the start:
the first segment's), as the motion validator checks the stances.

``method="ompl"`` runs OMPL's ``og.PathSimplifier`` (``partialShortcutPath``,
``reduceVertices``, ``perturbPath``) driven by the setup's objective and motion validator
instead, and keeps its result only where the same checks confirm an improvement; it needs
the setup's SpaceInformation (``si=``). Measured on the demo
(``examples/benchmark_any_angle.py --compare-methods``), the hand-written loop gives more
energy reduction per second; it is the default.

Examples
--------
>>> import numpy as np
>>> import ompl_field as of
>>> field = of.FieldModel.from_arrays(np.full((8, 8), 100.0), np.full((8, 8), 2), cell_size=10.0)
>>> phys = of.Physics(field, of.vehicle("medium"))
>>> xs = np.array([5.0, 15.0, 25.0, 35.0, 45.0, 55.0])   # a staircase east, north-east ...
>>> ys = np.array([5.0, 5.0, 15.0, 15.0, 25.0, 25.0])
>>> res = refine_route(phys, xs, ys, time_limit=5.0)
>>> res.refined_energy < res.lattice_energy, res.xs[[0, -1]].tolist(), res.ys[[0, -1]].tolist()
(True, [5.0, 55.0], [5.0, 25.0])
>>> straight = phys.weight * 0.4 * float(np.hypot(50.0, 20.0))   # m g mu d on flat soil
>>> bool(abs(res.refined_energy - straight) < 1e-6 * straight)
True
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field as dc_field
from typing import Any, Callable, Optional

import numpy as np

from ._segment_kernel import segments_figures, segments_passable
from .lattice import PIECE_CELLS, TurnRule, heading_index, is_lattice_step, turn_allowed, wrap_yaw
from .physics import Physics
from .turning import leaves_start

__all__ = ["RefineResult", "refine_route", "route_checks", "METHODS"]

#: Refinement methods: ``numpy`` (the hand-written loop, default) and ``ompl``
#: (``og.PathSimplifier`` with the setup's objective and motion validator, checked).
METHODS = ("numpy", "ompl")

#: Segments shorter than this many cells are never created (no zero-length segments).
MIN_SEGMENT_CELLS = 1e-3
#: Besides the physics' pieces, a new segment's cells are sampled this many cells apart and
#: must all be passable, so no shortcut cuts the corner of a water (impassable) cell between
#: two piece ends (stricter than the validators, which see the pieces' end cells).
CROSS_SAMPLE_CELLS = 1.0 / 16.0


@dataclass
class RefineResult:
    """What :func:`refine_route` returns: the refined vertices (``xs``, ``ys`` in map
    units, ``yaws`` in radians: each vertex's arrival direction, the start's first
    segment's), the cost of the input route (``lattice_energy``) and of the refined one
    (``refined_energy``; in the objective's unit, joules for energy), the rounds run
    (``iterations``), the seconds spent, the method, and the accepted changes by kind."""

    xs: np.ndarray
    ys: np.ndarray
    yaws: np.ndarray
    lattice_energy: float
    refined_energy: float
    iterations: int
    seconds: float
    method: str = "numpy"
    accepted: dict = dc_field(default_factory=dict)

    @property
    def reduction(self) -> float:
        """Relative cost reduction, ``1 - refined / lattice`` (0 when nothing improved)."""
        if not self.lattice_energy > 0:
            return 0.0
        return 1.0 - self.refined_energy / self.lattice_energy


def _arrival_yaws(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Each vertex's arrival direction (the start: its first segment's), in [-pi, pi)."""
    n = len(xs)
    if n < 2:
        return np.zeros(n)
    seg = [wrap_yaw(math.atan2(ys[i + 1] - ys[i], xs[i + 1] - xs[i])) for i in range(n - 1)]
    return np.array([seg[0]] + seg)


class _Checker:
    """The rules and costs of segments and turns for one physics, turn rule and objective."""

    def __init__(self, physics: Physics, turn_rule: Optional[TurnRule], kind: str, constraints: bool,
                 start_xy: Optional[tuple[float, float]]) -> None:
        self.physics = physics
        self.turn_rule = turn_rule
        self.kind = kind
        self.constraints = constraints
        self.s = physics.field.cell_size
        self.step = self.s * PIECE_CELLS
        self.min_len = MIN_SEGMENT_CELLS * self.s
        self.start_xy = start_xy
        # the field's planning arrays and the objective's codes, for the compiled segments
        f = physics.field
        self.z, self.ci, self.mu_lut, self.pass_lut = f.z_filled, f.class_index, f.mu_lut, f.pass_lut
        self.bounds = np.asarray(f.bounds, dtype=np.float64)
        self.uniform, self.terrain, self.cost_code = physics._objective_codes(kind)
        if turn_rule is not None:
            v = turn_rule.vehicle
            self.inner, self.outer, self.width = v.inner_ring_m, v.outer_ring_m, turn_rule.path_width

    # ------------------------------------------------------------ segments
    def segments(self, px: np.ndarray, py: np.ndarray, qx: np.ndarray, qy: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Cost and validity of the straight segments p -> q (1-D arrays), each cut into
        the pieces of :func:`ompl_field.lattice.subdivide`: the compiled
        :func:`ompl_field._segment_kernel.segments_figures`, Physics' pieces and stances
        point by point."""
        k = len(px)
        if k == 0:
            return np.zeros(0), np.zeros(0, dtype=bool)
        px, py, qx, qy = (np.ascontiguousarray(a, dtype=np.float64) for a in (px, py, qx, qy))
        cost = np.empty(k)
        bad = np.empty(k, dtype=np.int64)
        ph = self.physics
        segments_figures(self.z, self.ci, self.mu_lut, self.pass_lut, self.bounds, self.s, px, py, qx, qy,
                             self.step, ph.weight, ph.uniform_mu, ph.tan_asc, ph.tan_desc, ph.tan_cross,
                             float(ph.max_cross), self.uniform, self.terrain, self.cost_code, bool(self.constraints),
                             cost, bad)
        d = np.hypot(qx - px, qy - py)
        valid = (bad == 0) & (d >= self.min_len) & np.isfinite(cost)
        return cost, valid

    def warm(self, xs: np.ndarray, ys: np.ndarray) -> None:
        """Run the compiled segment checks once on the route's first segment: their code is
        compiled (a first run) or read from numba's cache before the refinement's clock
        starts, so that neither is spent from its time limit."""
        self.segments(xs[:1], ys[:1], xs[1:2], ys[1:2])
        self.crossed_passable(xs[:1], ys[:1], xs[1:2], ys[1:2])

    def crosses_ok(self, px: float, py: float, qx: float, qy: float) -> bool:
        """:meth:`crossed_passable` of one segment (checked only for a change about to be
        made: the costly check last)."""
        return bool(self.crossed_passable(np.array([px]), np.array([py]), np.array([qx]), np.array([qy]))[0])

    def crossed_passable(self, px: np.ndarray, py: np.ndarray, qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
        """Whether every cell a segment p -> q crosses is passable, sampled
        :data:`CROSS_SAMPLE_CELLS` cells apart."""
        px, py, qx, qy = (np.ascontiguousarray(a, dtype=np.float64) for a in (px, py, qx, qy))
        out = np.empty(len(px), dtype=np.bool_)
        segments_passable(self.physics.field.passable, self.bounds, self.s, px, py, qx, qy,
                              CROSS_SAMPLE_CELLS * self.s, out)
        return out

    def start_ok(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        """The vehicle may stand on the start facing the first segment (with constraints)."""
        if not self.constraints:
            return True
        return bool(self.physics.states_ok(np.array([x0]), np.array([y0]),
                                           np.array([math.atan2(y1 - y0, x1 - x0)]))[0])

    # ------------------------------------------------------------ turns
    def turn_ok(self, ax: float, ay: float, px: float, py: float, bx: float, by: float) -> bool:
        """The turn at p between a -> p and p -> b, as :meth:`TurnRule.violations` and the
        motion validator judge it (see the module docstring)."""
        if self.turn_rule is None:
            return True
        l1 = math.hypot(px - ax, py - ay)
        l2 = math.hypot(bx - px, by - py)
        if l1 < self.min_len or l2 < self.min_len:
            return False
        if self.turn_rule.primitives:  # a fillet depends on the neighbouring corners: judged on the whole route
            return True
        a1 = math.atan2(py - ay, px - ax)
        a2 = math.atan2(by - py, bx - px)
        phi = abs(math.degrees(float(np.angle(np.exp(1j * (a2 - a1))))))
        if not turn_allowed(round(phi, 6), max(l1, l2), self.width, self.inner, self.outer):
            return False
        if leaves_start(px, py, self.start_xy, self.s):
            return True  # the motion validator does not turn-check motions leaving the start
        if is_lattice_step(l2, self.s):
            h1 = heading_index(wrap_yaw(a1))
            h2 = heading_index(a2)
            if h1 is not None and h2 is not None:
                return self.turn_rule.lattice_ok(h1, h2)
        return True

    def fillets_ok(self, xs: list, ys: list, c: int, jn: int, mid_x: tuple = (), mid_y: tuple = ()) -> bool:
        """With bend primitives, whether the route with its vertices strictly between ``c``
        and ``jn`` replaced by ``mid_x, mid_y`` keeps every corner it changes drivable:
        a fillet radius (:func:`ompl_field.fillet.fillet_radii`) of at least the vehicle's
        minimum turning radius. Only corners near the change can change (a corner's radius
        depends on its two segments and its neighbours' turns), so the test reads a window
        from two corners before ``c`` to two corners after ``jn`` (and one vertex more on
        each side, so that those corners are corners of the window too); other rules: True."""
        if self.turn_rule is None or not self.turn_rule.primitives:
            return True
        from .fillet import fillet_radii

        n = len(xs)

        def corner(v: int) -> bool:
            a1 = math.atan2(ys[v] - ys[v - 1], xs[v] - xs[v - 1])
            a2 = math.atan2(ys[v + 1] - ys[v], xs[v + 1] - xs[v])
            return abs(math.remainder(a2 - a1, 2.0 * math.pi)) > 1e-9

        a, found = c, 0
        while a > 0 and found < 2:
            a -= 1
            found += a > 0 and corner(a)
        a = max(a - 1, 0)
        b, found = jn, 0
        while b < n - 1 and found < 2:
            b += 1
            found += b < n - 1 and corner(b)
        b = min(b + 1, n - 1)
        r = fillet_radii(np.array(xs[a:c + 1] + list(mid_x) + xs[jn:b + 1]),
                         np.array(ys[a:c + 1] + list(mid_y) + ys[jn:b + 1]))
        if a > 0:  # the window's first corner: its outer segment is cut, and it did not change
            r = r[1:]
        if b < n - 1:
            r = r[:-1]
        return bool(np.all(r >= self.turn_rule.vehicle.min_turning_radius_m * (1.0 - 1e-9)))

    def turns_ok(self, xs: np.ndarray, ys: np.ndarray) -> bool:
        if self.turn_rule is not None and self.turn_rule.fillets and self.turn_rule.violations(xs, ys) > 0:
            return False
        return all(self.turn_ok(xs[i - 1], ys[i - 1], xs[i], ys[i], xs[i + 1], ys[i + 1])
                   for i in range(1, len(xs) - 1))

    def lattice_move(self, xs: np.ndarray, ys: np.ndarray) -> bool:
        """Whether the segment is one lattice move (valid by the lattice's own rules, the
        corner-cutting rule among them): kept from the input as it is."""
        return is_lattice_step(math.hypot(xs[1] - xs[0], ys[1] - ys[0]), self.s)

    # ------------------------------------------------------------ whole routes
    def verify(self, xs: np.ndarray, ys: np.ndarray) -> tuple[bool, float]:
        """Every rule on the whole route with the public physics, and its cost
        (:meth:`Physics.cost`, subdivided)."""
        phys = self.physics
        if len(xs) < 2:
            return True, 0.0
        ok = self.turns_ok(xs, ys) and self.start_ok(xs[0], ys[0], xs[1], ys[1])
        for i in range(len(xs) - 1):
            if not ok:
                break
            sx, sy = phys.subdivide(xs[i:i + 2], ys[i:i + 2])
            if math.hypot(xs[i + 1] - xs[i], ys[i + 1] - ys[i]) < self.min_len:
                ok = False
            elif not (self.lattice_move(xs[i:i + 2], ys[i:i + 2])
                      or self.crossed_passable(xs[i:i + 1], ys[i:i + 1], xs[i + 1:i + 2], ys[i + 1:i + 2])[0]):
                ok = False
            elif self.constraints:
                yaw = math.atan2(ys[i + 1] - ys[i], xs[i + 1] - xs[i])
                ok = phys.segment_valid(xs[i:i + 2], ys[i:i + 2]) and \
                    bool(phys.states_ok(sx[1:], sy[1:], np.full(len(sx) - 1, yaw)).all())
            else:
                ok = bool(phys.pieces(sx, sy).passable.all())
        return ok, phys.cost(xs, ys, self.kind)


def route_checks(physics: Physics, xs: Any, ys: Any, turn_rule: Optional[TurnRule] = None,
                 kind: str = "energy", constraints: bool = True,
                 start_xy: Optional[tuple[float, float]] = None) -> tuple[bool, float]:
    """``(valid, cost)`` of a polyline under the rules :func:`refine_route` keeps (segments,
    stances, the start stance, turns) and its :meth:`Physics.cost` under ``kind``."""
    chk = _Checker(physics, turn_rule, kind, constraints, start_xy)
    return chk.verify(np.asarray(xs, float), np.asarray(ys, float))


class _Deadline:
    """The time limit and the caller's stop condition."""

    def __init__(self, end: float, should_stop: Optional[Callable[[], bool]]) -> None:
        self.end = end
        self.should_stop = should_stop

    def passed(self) -> bool:
        return time.perf_counter() > self.end or (self.should_stop is not None and bool(self.should_stop()))


# ------------------------------------------------------------------ the numpy loop

def _shortcut_pass(chk: _Checker, xs: list, ys: list, costs: list, window: int, deadline: "_Deadline",
                   block: int = 16) -> int:
    """One pass of greedy shortcuts from the start; returns how many were made.

    Sequential greedy (at each vertex the largest saving of a shortcut up to ``window``
    vertices ahead, then on from the shortcut's end), with the candidates of ``block``
    consecutive vertices computed in one physics call: a shortcut changes nothing after
    its end, so the candidates of the vertices behind it stay exact."""
    made = 0
    i = 0
    while i < len(xs) - 2:
        if deadline.passed():
            break
        n = len(xs)
        X, Y = np.asarray(xs), np.asarray(ys)
        starts = np.arange(i, min(n - 2, i + block))
        S = np.concatenate([np.full(min(n, s + 2 + window) - (s + 2), s) for s in starts])
        J = np.concatenate([np.arange(s + 2, min(n, s + 2 + window)) for s in starts])
        cost, valid = chk.segments(X[S], Y[S], X[J], Y[J])
        cum = np.concatenate([[0.0], np.cumsum(costs)])
        old = cum[J] - cum[S]
        gain = old - cost
        removed = 0
        k = int(starts[0])  # index at the time of the physics call
        while k <= starts[-1]:
            c = k - removed  # its index now
            sel = np.flatnonzero(S == k)
            nxt = k + 1
            for o in sel[np.argsort(-gain[sel], kind="stable")]:
                if not (valid[o] and gain[o] > 1e-12 * max(old[o], 1.0)):
                    if gain[o] <= 0:
                        break
                    continue
                jn = int(J[o]) - removed
                if c > 0 and not chk.turn_ok(xs[c - 1], ys[c - 1], xs[c], ys[c], xs[jn], ys[jn]):
                    continue
                if jn < len(xs) - 1 and not chk.turn_ok(xs[c], ys[c], xs[jn], ys[jn], xs[jn + 1], ys[jn + 1]):
                    continue
                if c == 0 and not chk.start_ok(xs[0], ys[0], xs[jn], ys[jn]):
                    continue
                if not chk.crosses_ok(xs[c], ys[c], xs[jn], ys[jn]):
                    continue
                if not chk.fillets_ok(xs, ys, c, jn):
                    continue
                del xs[c + 1:jn], ys[c + 1:jn]
                costs[c:jn] = [float(cost[o])]
                removed += jn - c - 1
                made += 1
                nxt = int(J[o])
                break
            k = nxt
        i = k - removed
    return made


#: Rounds between two shortcut passes once a pass found nothing (slides open new ones).
SHORTCUT_EVERY = 4

#: Slide directions: the eight compass directions (the ninth, toward the chord, is added per vertex).
_DIRS = np.array([(math.cos(a), math.sin(a)) for a in np.arange(8) * math.pi / 4.0])


def _slide_sweep(chk: _Checker, xs: list, ys: list, costs: list, h: float, deadline: "_Deadline") -> int:
    """Try to move every interior vertex by ``h`` (m); odd vertices first, then even ones
    (a vertex's two segments depend only on neighbours of the other parity)."""
    made = 0
    for parity in (1, 0):
        if deadline.passed():
            break
        n = len(xs)
        idx = np.arange(1 if parity else 2, n - 1, 2)
        if len(idx) == 0:
            continue
        X, Y = np.asarray(xs), np.asarray(ys)
        ax, ay, px, py, bx, by = X[idx - 1], Y[idx - 1], X[idx], Y[idx], X[idx + 1], Y[idx + 1]
        mx, my = 0.5 * (ax + bx) - px, 0.5 * (ay + by) - py
        ml = np.hypot(mx, my)
        with np.errstate(invalid="ignore", divide="ignore"):
            chord = np.stack([np.where(ml > 0, mx / ml, 0.0), np.where(ml > 0, my / ml, 0.0)], axis=1)
        dirs = np.concatenate([np.broadcast_to(_DIRS, (len(idx), 8, 2)), chord[:, None, :]], axis=1)
        step = np.minimum(h, np.where(ml > 0, ml, h))[:, None]  # toward the chord: at most onto it
        steps = np.concatenate([np.full((len(idx), 8), h), step], axis=1)
        cx = px[:, None] + dirs[:, :, 0] * steps
        cy = py[:, None] + dirs[:, :, 1] * steps
        m = cx.shape[1]
        c1, v1 = chk.segments(np.repeat(ax, m), np.repeat(ay, m), cx.ravel(), cy.ravel())
        c2, v2 = chk.segments(cx.ravel(), cy.ravel(), np.repeat(bx, m), np.repeat(by, m))
        old = np.array([costs[i - 1] + costs[i] for i in idx])
        new = (c1 + c2).reshape(-1, m)
        ok = (v1 & v2).reshape(-1, m) & (new < old[:, None] - 1e-12 * np.maximum(old[:, None], 1.0))
        for r, i in enumerate(idx):
            if not ok[r].any():
                continue
            for o in np.argsort(np.where(ok[r], new[r], np.inf)):
                if not ok[r, o]:
                    break
                qx, qy = float(cx[r, o]), float(cy[r, o])
                if i - 1 == 0 and not chk.start_ok(xs[0], ys[0], qx, qy):
                    continue
                if i - 1 > 0 and not chk.turn_ok(xs[i - 2], ys[i - 2], xs[i - 1], ys[i - 1], qx, qy):
                    continue
                if not chk.turn_ok(xs[i - 1], ys[i - 1], qx, qy, xs[i + 1], ys[i + 1]):
                    continue
                if i + 1 < len(xs) - 1 and not chk.turn_ok(qx, qy, xs[i + 1], ys[i + 1], xs[i + 2], ys[i + 2]):
                    continue
                if not (chk.crosses_ok(xs[i - 1], ys[i - 1], qx, qy) and chk.crosses_ok(qx, qy, xs[i + 1], ys[i + 1])):
                    continue
                if not chk.fillets_ok(xs, ys, i - 1, i + 1, (qx,), (qy,)):
                    continue
                xs[i], ys[i] = qx, qy
                costs[i - 1], costs[i] = float(c1[r * m + o]), float(c2[r * m + o])
                made += 1
                break
    return made


def _refine_numpy(chk: _Checker, xs: np.ndarray, ys: np.ndarray, deadline: "_Deadline", max_iterations: int,
                  window: int, min_step: float, max_window: int) -> tuple[np.ndarray, np.ndarray, int, dict]:
    X, Y = [float(v) for v in xs], [float(v) for v in ys]
    c, _ = chk.segments(np.asarray(X[:-1]), np.asarray(Y[:-1]), np.asarray(X[1:]), np.asarray(Y[1:]))
    costs = [float(v) for v in c]
    acc = {"shortcuts": 0, "slides": 0}
    h = chk.s
    it = 0
    last_a, idle = 1, 0  # a shortcut pass that found nothing is repeated every SHORTCUT_EVERY rounds
    while it < max_iterations and not deadline.passed():
        it += 1
        run_sc = last_a > 0 or idle >= SHORTCUT_EVERY
        if run_sc:
            last_a = a = _shortcut_pass(chk, X, Y, costs, window, deadline)
            idle = 0
        else:
            a = 0
            idle += 1
        b = _slide_sweep(chk, X, Y, costs, h, deadline)
        acc["shortcuts"] += a
        acc["slides"] += b
        if b == 0:
            if h > min_step * chk.s:
                h = max(h / 2.0, min_step * chk.s)
            elif run_sc and a == 0:
                # a local optimum for this window: widen it (longer shortcuts, the slides
                # again from one cell) up to max_window, then stop
                if window >= max_window:
                    break
                window = min(max_window, window * 4)
                h = chk.s
                last_a = 1
                acc["widened"] = acc.get("widened", 0) + 1
            else:
                idle = SHORTCUT_EVERY  # one more shortcut pass before giving up
    return np.asarray(X), np.asarray(Y), it, acc


# ------------------------------------------------------------------ OMPL's PathSimplifier

def _refine_ompl(chk: _Checker, si: Any, xs: np.ndarray, ys: np.ndarray, deadline: "_Deadline",
                 max_iterations: int) -> tuple[np.ndarray, np.ndarray, int, dict]:
    """``og.PathSimplifier`` with the setup's objective and motion validator; each round's
    result is kept only when :meth:`_Checker.verify` confirms it is valid and cheaper."""
    import ompl.geometric as og

    from .problem import problem_of

    prob = problem_of(si)
    simp = og.PathSimplifier(si, prob.goal, prob.optimization_objective)
    best_x, best_y = np.asarray(xs, float), np.asarray(ys, float)
    _, best = chk.verify(best_x, best_y)
    acc: dict = {"rejected": 0}
    it = 0
    ops = (("partialShortcutPath", lambda p: simp.partialShortcutPath(p)),
           ("perturbPath", lambda p: simp.perturbPath(p, chk.s)),
           ("reduceVertices", lambda p: simp.reduceVertices(p)))
    while it < max_iterations and not deadline.passed():
        it += 1
        improved = False
        for name, op in ops:
            if deadline.passed():
                break
            path = og.PathGeometric(si)
            tmp = si.allocState()
            for x, y, yaw in zip(best_x, best_y, _arrival_yaws(best_x, best_y)):
                tmp.setX(float(x))
                tmp.setY(float(y))
                tmp.setYaw(float(yaw))
                path.append(tmp)
            op(path)
            states = path.getStates()
            nx = np.array([s.getX() for s in states])
            ny = np.array([s.getY() for s in states])
            keep = np.concatenate([[True], np.hypot(np.diff(nx), np.diff(ny)) >= chk.min_len])
            nx, ny = nx[keep], ny[keep]
            nx[-1], ny[-1] = best_x[-1], best_y[-1]
            ok, c = chk.verify(nx, ny)
            if ok and c < best:
                best_x, best_y, best = nx, ny, c
                acc[name] = acc.get(name, 0) + 1
                improved = True
            else:
                acc["rejected"] += 1
        if not improved and it > 20:
            break
    return best_x, best_y, it, acc


# ------------------------------------------------------------------ entry

def refine_route(physics: Physics, xs: Any, ys: Any, turn_rule: Optional[TurnRule] = None, *,
                 kind: str = "energy", constraints: bool = True, time_limit: float = 1.0,
                 max_iterations: int = 1000, window: int = 8, max_window: int = 8,
                 min_step: float = 1.0 / 64.0,
                 method: str = "numpy", si: Any = None,
                 start_xy: Optional[tuple[float, float]] = None,
                 should_stop: Optional[Callable[[], bool]] = None) -> RefineResult:
    """Refine the route through ``(xs, ys)`` (map units; e.g. the lattice path's cell
    centres) in continuous space; see the module docstring for the moves and the rules.

    Parameters
    ----------
    physics : the problem's :class:`Physics` (field and vehicle).
    turn_rule : the vehicle's :class:`TurnRule` (``FieldProblem.turn_rule``); None: no
        turning rule.
    kind : the objective whose cost is lowered (default ``energy``; see
        :data:`ompl_field.OBJECTIVES`).
    constraints : keep the slope limits and stances (False: passable cells only, as
        ``EnergyAStar(constraints=False)``).
    time_limit : seconds to spend at most (checked between moves), counted once the
        compiled segment checks are ready (a first run's compilation is not spent from
        it); ``max_iterations``:
        rounds at most (one round: a shortcut pass and a slide sweep).
    window : a shortcut reaches up to ``window + 1`` vertices ahead (default 8: on the
        demo short windows, repeated, gave more reduction per second than long ones);
        at a local optimum it is widened four-fold, up to ``max_window`` (default 8: no
        widening; on the demo widening to 128 gained 0.04-0.11 % for 2-3 times the time),
        and the refinement goes on (the slides again from one cell).
    min_step : the smallest slide step, in cells.
    method : ``numpy`` (default) or ``ompl`` (``og.PathSimplifier``; needs ``si``, a
        SpaceInformation from :func:`ompl_field.make_setup`).
    start_xy : the setup's start position (the motion validator does not turn-check
        motions leaving it); default the route's first vertex.
    should_stop : called between moves with the time limit; True ends the refinement
        (what it has found so far is kept), e.g. an OMPL termination condition.

    Returns a :class:`RefineResult`; its route starts and ends at the input's first and
    last vertex and never costs more than the input (when nothing improves, it is the
    input).
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if method == "ompl" and si is None:
        raise ValueError("method 'ompl' needs the setup's SpaceInformation (si=)")
    t0 = time.perf_counter()
    xs = np.asarray(xs, dtype=np.float64).copy()
    ys = np.asarray(ys, dtype=np.float64).copy()
    if xs.shape != ys.shape or xs.ndim != 1:
        raise ValueError("xs and ys must be 1-D arrays of the same length")
    if start_xy is None and len(xs):
        start_xy = (float(xs[0]), float(ys[0]))
    chk = _Checker(physics, turn_rule, kind, constraints, start_xy)
    base = physics.cost(xs, ys, kind) if len(xs) > 1 else 0.0
    if len(xs) < 3:
        return RefineResult(xs, ys, _arrival_yaws(xs, ys), base, base, 0, time.perf_counter() - t0, method)
    chk.warm(xs, ys)
    end = time.perf_counter() + float(time_limit)  # (the clock starts once the compiled code is ready)
    deadline = _Deadline(end, should_stop)
    if method == "numpy":
        rx, ry, it, acc = _refine_numpy(chk, xs, ys, deadline, max_iterations, window, min_step,
                                        max(window, max_window))
    else:
        rx, ry, it, acc = _refine_ompl(chk, si, xs, ys, deadline, max_iterations)
    rx[0], ry[0], rx[-1], ry[-1] = xs[0], ys[0], xs[-1], ys[-1]
    ok, cost = chk.verify(rx, ry)
    if not (ok and cost < base):
        rx, ry, cost = xs, ys, base
    return RefineResult(rx, ry, _arrival_yaws(rx, ry), base, cost, it, time.perf_counter() - t0, method, acc)
