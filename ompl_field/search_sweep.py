"""Sweeps: the least cost from one cell to every cell, or from every cell to it, with no goal.

:func:`field_sweep` runs the search kernel as one Dijkstra over the lattice of
:func:`ompl_field.search.field_search` (the same move set, costs, slope and turning rules:
the turn table, the bend primitives or the run counters, :func:`ompl_field.search_sources.turning_moves`)
until every state left costs more than a budget; the :class:`Sweep` it returns keeps the
kernel's state costs, from which the per-cell costs (:meth:`Sweep.cell_costs`) and the
route to any cell (:meth:`Sweep.route`) are read without searching again. The cost
surfaces (:mod:`ompl_field.surface`) are made of sweeps. :func:`grid_sweep` is the same
on an isotropic weight grid (the model of :func:`ompl_field.search.grid_search`).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field as dc_field
from typing import TYPE_CHECKING, Any, Callable, Optional

import numpy as np

from . import _astar_kernel as K
from ._kernel_records import H_NONE
from .move_sets import PAPER_MOVES, check_moves
from .search_driver import StopFn, drive, runner, stopped
from .search_result import Cell
from .search_routes import headings_of, offset_moves, route_headings, route_to
from .search_sources import Source, field_source, turning_moves, weights_source
from .search_store import Store, calendar_width
from .search_strategy import as_cell
from .turning import expand_primitive_path, primitive_headings, primitive_moves, primitive_start_allowed, primitive_turn_table

if TYPE_CHECKING:
    from .physics import Physics

__all__ = ["Sweep", "field_sweep", "grid_sweep"]

Path3 = tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclass
class Sweep:
    """A search from one cell to every cell it reaches, or from every cell to it
    (``reverse``), with no goal (:func:`field_sweep`): the kernel's state costs kept in
    its stored form, read as per-cell costs (:meth:`cell_costs`) and routes
    (:meth:`route`) without searching again. ``moves`` is the search's move count (the
    bend primitives (twice the headings) when ``source.runs``, the labelled moves of the run counters when
    ``source.labels``), ``allowed`` its turn table (reversed with ``reverse``; None: a
    search over cells, forward only)."""

    source: Source
    store: Store
    allowed: Optional[np.ndarray]
    cell: int
    start_allowed: np.ndarray
    reverse: bool
    depart_ok: Optional[np.ndarray]  # reverse: (n_cells, moves) the first moves each cell's stance allows
    status: str
    expansions: int
    seconds: float
    redo: Optional[Callable[[], "Sweep"]] = None  # a sweep over cells without parents: the same one keeping them
    _kept: Optional["Sweep"] = dc_field(default=None, repr=False)

    @property
    def moves(self) -> int:
        return self.source.moves

    def _bits(self, lo: int, hi: int) -> np.ndarray:
        nd = self.moves if self.allowed is not None else 1
        return self.store.state_costs(lo * nd, hi * nd).reshape(hi - lo, nd)

    def cell_costs(self, block: int = 1 << 20, consume: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """``(cost, state)``: per cell (flat), the least cost over its states (``inf``: not
        reached) and the best state's move index (int8, int16 past 127 moves: the arrival
        move; with ``reverse`` the first move out of the cell; -1 where not reached or at
        the sweep's own cell). ``consume``: a sweep over cells decodes its costs and
        arrival moves in place (no copies; :meth:`route` cannot be used after)."""
        n_cells = self.source.rows * self.source.cols
        half = self.moves // 2
        mtype = np.int8 if self.moves <= 127 else np.int16
        if self.allowed is None:
            return self._cell_moves(n_cells, block, consume, mtype)
        arg = np.full(n_cells, -1, dtype=mtype)
        cost = np.full(n_cells, np.inf)
        for lo in range(0, n_cells, block):
            hi = min(n_cells, lo + block)
            v = self._bits(lo, hi)
            if self.reverse:
                assert self.depart_ok is not None
                dep = np.roll(self.depart_ok[lo:hi], -half, axis=1)  # state a leaves in a + half
                v = np.where(dep, v, np.inf)
            a = np.argmin(v, axis=1)
            c = v[np.arange(hi - lo), a]
            cost[lo:hi] = c
            ok = np.isfinite(c)
            arg[lo:hi] = np.where(ok, (a + half) % self.moves if self.reverse else a, -1)
        cost[self.cell] = 0.0
        arg[self.cell] = -1
        return cost, arg

    def _cell_moves(self, n_cells: int, block: int, consume: bool, mtype: Any) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`cell_costs` of a sweep over cells: the arrival moves it kept (+ 1), or
        those of its parents (``parents``)."""
        par = self.store.parent
        assert par is not None
        if par.dtype.itemsize <= 2:  # the arrival move + 1 (0: none)
            if consume:  # (in place: the store's arrivals are used up)
                arg = par[:n_cells]
                arg -= 1
                self.store.parent = None
            else:
                arg = np.empty(n_cells, dtype=mtype)
                np.subtract(par[:n_cells], 1, out=arg, casting="unsafe")
        else:  # the parent cell + 1 (the start slot's: n_cells + 1): the move from it
            arg = np.full(n_cells, -1, dtype=mtype)
            cols = self.source.cols
            reach, table = offset_moves(self.moves, self.source.runs)
            for lo in range(0, n_cells, block):
                hi = min(n_cells, lo + block)
                p = par[lo:hi].astype(np.int64) - 1
                p[p == n_cells] = self.cell
                q = np.arange(lo, hi)
                idx = (q // cols - p // cols + reach) * (2 * reach + 1) + (q % cols - p % cols + reach)
                np.clip(idx, 0, table.shape[0] - 1, out=idx)
                arg[lo:hi] = np.where(p >= 0, table[idx], -1)
        cost = self.store.costs(n_cells) if consume else self.store.state_costs(0, n_cells)
        cost[self.cell] = 0.0
        arg[self.cell] = -1
        return cost, arg

    def route(self, cell: int) -> Optional[Path3]:
        """The least-cost route between the sweep's cell and ``cell`` (from it, or with
        ``reverse`` to it): ``(rows, cols, headings)`` with the move set's headings for
        the bend primitives and 8-move headings for the run counters, as :func:`ompl_field.search.field_search` gives
        routes; None where ``cell`` is not reached."""
        src = self.source
        cols, nd = src.cols, src.moves
        if cell == self.cell:
            r, c = divmod(cell, cols)
            return np.array([r]), np.array([c]), np.array([0])
        if self.allowed is None:
            if not np.isfinite(self.store.value(cell)):
                return None
            cells = route_to(src, self.store, self.cell, self.start_allowed, cell)
            if cells is None:  # (zero-cost ground can defeat reading it back) the same sweep keeping parents
                if self.redo is None:
                    return None
                if self._kept is None:
                    self._kept = self.redo()
                return self._kept.route(cell)
            heads = headings_of(cells, cols, nd, src.runs)
        else:
            v = self._bits(cell, cell + 1)[0]
            if self.reverse:
                assert self.depart_ok is not None
                v = np.where(np.roll(self.depart_ok[cell], -(nd // 2)), v, np.inf)
            a = int(np.argmin(v))
            if not np.isfinite(v[a]):
                return None
            states = route_headings(src, self.store, self.allowed, self.cell, self.start_allowed, cell * nd + a,
                                    backward=self.reverse)
            if states is None:
                return None
            sh = src.move_set.shift
            if self.reverse:  # from the cell towards the sweep's: each state entered by its reversed move
                tk = [int(s) % nd for s in states]
                tc = [int(s) >> sh for s in states]
                cl, hl = [cell], []
                for i in range(len(states) - 1, -1, -1):
                    cl.append(tc[i - 1] if i > 0 else self.cell)
                    hl.append((tk[i] + nd // 2) % nd)
                cells = np.array(cl, dtype=np.int64)
                heads = np.array([hl[0]] + hl, dtype=np.int64)
            else:
                cells = np.concatenate([[self.cell], states >> sh]).astype(np.int64)
                hk = (states % nd).astype(np.int64)
                heads = np.concatenate([[hk[0]], hk])
        rows_, cols_ = cells // cols, cells % cols
        if src.runs:
            return expand_primitive_path(rows_, cols_, heads, tuple(src.runs))
        if src.labels is not None:
            out: Path3 = src.labels.expand((rows_, cols_, heads))
            return out
        return rows_, cols_, heads


def _lifted(ok: np.ndarray, nd: int, lift: Optional[Callable[[np.ndarray], np.ndarray]]) -> np.ndarray:
    """(n, 8) headings a cell may leave in as (n, nd) first moves of the sweep's move set
    (``lift``: one row's, :func:`ompl_field.turning.primitive_start_allowed` or a labelled
    set's ``start_allowed``; None: the moves are the headings)."""
    if lift is None:
        return np.ascontiguousarray(ok, dtype=np.bool_)
    out = np.zeros((ok.shape[0], nd), dtype=np.bool_)
    for h in range(ok.shape[1]):
        one = np.zeros(ok.shape[1], dtype=np.bool_)
        one[h] = True
        out[:, np.flatnonzero(lift(one))] = ok[:, h:h + 1]
    return out


def field_sweep(physics: Physics, cell: Cell, *, objective: str = "energy", constraints: bool = True,
                turning: bool = True, table: Optional[np.ndarray] = None, path_width: float = 6.0,
                moves: int = PAPER_MOVES, reverse: bool = False, budget: float = np.inf, should_stop: StopFn = None,
                chunk: int = 1 << 20, parents: bool = False) -> Sweep:
    """The least cost from ``cell`` to every cell (``reverse``: from every cell to ``cell``)
    on the lattice of :func:`ompl_field.search.field_search` (the same moves, costs,
    slope and turning rules, :func:`ompl_field.search_sources.turning_moves`), by one
    Dijkstra of the search kernel over (cell, heading) states (over cells when
    ``turning`` is False and not ``reverse``) with no goal, stopped once every state left
    costs more than ``budget``. A state's stored cost is final once reached, so the costs
    up to ``budget`` are exact. A sweep over cells keeps each cell's arrival move (1 byte:
    its direction; its routes are read back from the costs) instead of its parent (4
    bytes), unless ``parents``. ``status``:
    ``"done"`` (the budget reached), ``"exhausted"`` (every reachable state) or
    ``"timeout"`` (``should_stop``)."""
    t0 = time.perf_counter()
    check_moves(moves)
    f = physics.field
    rows, cols = f.shape
    r0, c0 = as_cell(cell)
    if not (0 <= r0 < rows and 0 <= c0 < cols):
        raise ValueError(f"cell ({r0}, {c0}) is outside the {rows}x{cols} grid")
    n_cells = rows * cols
    source = field_source(physics, objective, constraints, moves)
    tm = turning_moves(physics, moves, turning, table, path_width)
    lift: Optional[Callable[[np.ndarray], np.ndarray]] = None
    base = moves  # the headings a stance is read in
    allowed: Optional[np.ndarray] = tm.allowed
    if tm.runs:
        source = source._replace(moves=primitive_moves(tm.runs), runs=tm.runs)
        allowed, lift, base = primitive_turn_table(primitive_headings(tm.runs)), primitive_start_allowed, moves
    elif tm.labels is not None:
        source = source._replace(moves=tm.labels.n_moves, labels=tm.labels)
        allowed, lift, base = tm.labels.turn_table, tm.labels.start_allowed, PAPER_MOVES
    elif allowed is None and reverse:
        allowed = np.ones((moves, moves), dtype=np.bool_)  # (the first move's stance is read per cell)
    nd = source.moves
    sh0 = physics.start_headings((r0, c0), base) if constraints else np.ones(base, dtype=np.bool_)
    start_allowed = _lifted(sh0[None, :], nd, lift)[0]
    depart = None
    if reverse:
        d0 = (physics.start_headings_grid(base).reshape(-1, base) if constraints
              else np.ones((n_cells, base), dtype=np.bool_))
        depart = _lifted(d0, nd, lift)
        del d0
    heading = allowed is not None
    if allowed is not None:
        allowed = np.ascontiguousarray(allowed, dtype=np.bool_)
        if reverse:
            turn = (np.arange(nd) + nd // 2) % nd
            allowed = np.ascontiguousarray(allowed[np.ix_(turn, turn)].T)
    elif parents:  # over cells: routes read back from the costs, unless parents are asked for
        source = source._replace(parents=True)
    n_states = n_cells * nd + 1 if heading else n_cells + 1
    seed = n_cells * nd if heading else n_cells
    # the cover mask and the calendar queue of the full heading search (forward only: they
    # skip states whose moves cheaper states of the cell cover, which a reverse sweep's
    # per-cell first-move rule may need)
    full = heading and not reverse
    # over cells: each cell's arrival move kept (its direction), 1 byte, or with ``parents`` the parent cell
    st = Store(n_states, [seed], track=not heading, arrivals=0 if heading or parents else nd,
               cover_cells=n_cells if full else 0,
               calendar=calendar_width(physics.heuristic_params(objective)[0], source.cell_size) if full else 0.0)
    first = np.ones(nd, dtype=np.bool_) if reverse else start_allowed
    step = runner(source, st, allowed=allowed, goal_id=None, n_goals=1, hmode=H_NONE, h_a=0.0, h_b=0.0,
                  goal=(0, 0), ht=None, stop_key=float(budget), settled=np.full(1, -1, dtype=np.int64),
                  chunk=int(chunk), start_cell=r0 * cols + c0, start_allowed=first, single=-1, reverse=reverse)
    code = None if stopped(should_stop) else drive(step, should_stop)
    status = "timeout" if code is None else "done" if code == K.DONE else "exhausted"
    redo: Optional[Callable[[], Sweep]] = None
    if not heading and not parents:
        redo = functools.partial(field_sweep, physics, cell, objective=objective, constraints=constraints,
                                 turning=turning, table=table, path_width=path_width, moves=moves, reverse=reverse,
                                 budget=budget, chunk=chunk, parents=True)
    return Sweep(source, st, allowed, r0 * cols + c0, first, reverse, depart, status, int(st.counters[2]),
                 time.perf_counter() - t0, redo)


#: The isotropic sweep's ring of buckets holds at most this many (else the heap's Dijkstra runs).
MAX_BUCKETS = 1024


def grid_sweep(weights: np.ndarray, cell: Cell, *, cell_size: float = 1.0, budget: float = np.inf,
               should_stop: StopFn = None, chunk: int = 1 << 20) -> tuple[np.ndarray, int]:
    """The least cost from ``cell`` to every cell of an isotropic weight grid (the model of
    :func:`ompl_field.search.grid_search`: a move costs ``(w_p + w_q) / 2 * length``,
    8-connected, ``inf`` weights impassable), by one Dijkstra with no goal, stopped once
    every cell left costs more than ``budget``. Returns ``(costs, expansions)``, costs a
    (rows, cols) float64 array (``inf``: not reached, or over the budget).

    Where every weight is positive and the largest over the smallest is at most about
    :data:`MAX_BUCKETS` / 1.4, its queue is a ring of buckets as wide as the cheapest move
    (:func:`ompl_field._bucket_kernel.bucket_sweep`: every cell of the lowest bucket is
    final, no heap); else it is the search kernel's heap. Both give the same costs, bit
    for bit."""
    w = np.asarray(weights)
    w = np.ascontiguousarray(w, dtype=np.float32 if w.dtype == np.float32 else np.float64)
    if w.ndim != 2:
        raise ValueError(f"weights must be a 2-D array, got shape {w.shape}")
    rows, cols = w.shape
    r0, c0 = as_cell(cell)
    if not (0 <= r0 < rows and 0 <= c0 < cols):
        raise ValueError(f"cell ({r0}, {c0}) is outside the {rows}x{cols} grid")
    n_cells = rows * cols
    src = weights_source(w, float(cell_size))
    mv = src.move_set
    fin = np.isfinite(w)
    w_lo = float(np.min(w, where=fin, initial=np.inf))
    w_hi = float(np.max(w, where=fin, initial=-np.inf))
    del fin
    delta = w_lo * float(cell_size) * (1.0 - 2.0 ** -20)  # the cheapest move, rounded down
    n_buckets = int(math.ceil(w_hi * float(np.max(mv.step)) * float(cell_size) / delta)) + 3 if delta > 0 else 0
    if 0 < n_buckets <= MAX_BUCKETS:
        costs, expansions = _bucket_sweep(w, float(cell_size), r0 * cols + c0, n_buckets, delta, float(budget), mv,
                                          should_stop, chunk)
    else:
        st = Store(n_cells + 1, [n_cells], track=False)
        step = runner(src, st, allowed=None, goal_id=None, n_goals=1, hmode=H_NONE, h_a=0.0, h_b=0.0, goal=(0, 0),
                      ht=None, stop_key=float(budget), settled=np.full(1, -1, dtype=np.int64), chunk=int(chunk),
                      start_cell=r0 * cols + c0, start_allowed=np.ones(src.moves, dtype=np.bool_), single=-1,
                      reverse=False)
        if stopped(should_stop) or drive(step, should_stop) is None:
            raise InterruptedError("the sweep was stopped")
        expansions = int(st.counters[2])
        costs = st.costs(n_cells)
    out = costs.reshape(rows, cols)
    out[r0, c0] = 0.0
    if np.isfinite(budget):
        out[out > budget] = np.inf
    return out, expansions


def _bucket_sweep(w: np.ndarray, cell_size: float, seed: int, n_buckets: int, delta: float, budget: float,
                  mv: Any, should_stop: StopFn, chunk: int) -> tuple[np.ndarray, int]:
    """:func:`grid_sweep` on :func:`ompl_field._bucket_kernel.bucket_sweep`: the costs (flat,
    float64, ``inf`` not reached) and the expansions."""
    from . import _bucket_kernel as B

    nb = 1 << max(1, (n_buckets - 1).bit_length())
    g = np.full(w.size, np.inf)
    bk = np.empty((nb, max(16, (1 << 15) // nb)), dtype=np.int64)
    cnt = np.zeros(nb, dtype=np.int64)
    g[seed] = 0.0
    bk[0, 0] = seed
    cnt[0] = 1
    stt = np.array([0, 1, 1, 0], dtype=np.int64)
    inv = 1.0 / delta
    while True:
        if stopped(should_stop):
            raise InterruptedError("the sweep was stopped")
        code = B.bucket_sweep(w, cell_size, g, bk, cnt, stt, inv, nb - 1, mv.dr, mv.dc, mv.step, int(chunk), budget,
                              delta)
        if code == B.GROW:
            wider = np.empty((nb, 2 * bk.shape[1]), dtype=np.int64)
            wider[:, :bk.shape[1]] = bk
            bk = wider
        elif code != B.RUNNING:
            break
    np.abs(g, out=g)  # (closed costs carry the sign bit)
    return g, int(stt[3])
