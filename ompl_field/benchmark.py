"""Planner comparison studies: EnergyAStar beside OMPL's own planners on one field problem,
through ``ompl.tools.Benchmark``, with results in the formats OMPL's tools read.

:func:`run_benchmark` takes a setup from :func:`ompl_field.make_setup`, runs every chosen
planner ``runs`` times for ``time_limit`` seconds each, writes the OMPL benchmark
``.log`` and converts it to SQLite (the Planner Arena format) with the
``ompl_benchmark_statistics`` that ships in the ompl wheel. Every solution, whoever
planned it, is scored after the run by the same validators and the same energy model
(:class:`ompl_field.Route`), so the figures compare; the per-run figures are also added
to the database's ``runs`` table (``field_energy``, ``slope_violations``, ...).

PRM and PRM* (``PROXY_PLANNERS``) cannot run with a Python objective or with more than
one goal state on the ompl 2.0.1 wheel: PRM's solution thread calls Python (the
objective, or the motion validator for extra goal states) while ``solve()`` holds the
GIL and the thread holds the roadmap mutex, a deadlock. They run in a second experiment
of the same log set with OMPL's C++ path-length objective and a single goal state (the
first heading the vehicle may stand in at the goal); their paths are then scored for
energy like every other. The summary marks them ``objective = path-length (proxy)``.
"""

from __future__ import annotations

import logging
import math
import sqlite3
import subprocess
import sys
import time
from dataclasses import dataclass, field as dc_field
from pathlib import Path
from typing import Optional, Sequence, Union

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.tools as ot
import ompl.util as ou

from ._rasterio_io import atomic_write, output_set, registered_child, staged_path
from .errors import FieldError
from .export import save_figure
from .physics import ENERGY_KINDS
from .planner import PAPER_BASELINES, EnergyAStar
from .problem import lattice_yaw
from .route import Route

__all__ = ["OMPL_PLANNERS", "FIELD_PLANNERS", "PROXY_PLANNERS", "DEFAULT_PLANNERS", "planner_names",
           "check_planners", "check_run", "run_benchmark", "BenchResult", "seed_ompl"]

_logger = logging.getLogger("ompl_field")

#: Every geometric planner the ompl wheel binds, by class name.
OMPL_PLANNERS = {n: getattr(og, n) for n in sorted(dir(og))
                 if isinstance(getattr(og, n), type) and issubclass(getattr(og, n), ob.Planner)}
#: ompl-field's planners: EnergyAStar and the paper's configurations (PAPER_BASELINES, Fig. 9, Table 4).
FIELD_PLANNERS = ("EnergyAStar",) + tuple(n for n in PAPER_BASELINES if n != "energy-astar")
#: Planners that run in the proxy experiment (see the module docstring), with the reason.
PROXY_PLANNERS = {n: "PRM's solution thread deadlocks with Python objectives on the ompl 2.0.1 wheel; "
                     "planned with OMPL's path-length objective and scored for energy afterwards"
                  for n in ("PRM", "PRMstar") if n in OMPL_PLANNERS}
DEFAULT_PLANNERS = ("EnergyAStar", "RRTstar", "InformedRRTstar", "BITstar", "FMT", "PRMstar")
PROXY_OBJECTIVE = "path-length (proxy)"


def planner_names() -> list:
    return list(FIELD_PLANNERS) + list(OMPL_PLANNERS)


def check_planners(names: Union[str, Sequence[str]]) -> list:
    """Validated, de-duplicated planner names (a comma-separated string or a list)."""
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",") if n.strip()]
    names = list(dict.fromkeys(names))
    if not names:
        raise FieldError("no planners given; choose from " + ", ".join(planner_names()))
    bad = [n for n in names if n not in planner_names()]
    if bad:
        raise FieldError(f"unknown planner{'s' if len(bad) > 1 else ''} {', '.join(map(repr, bad))}; "
                         f"valid: {', '.join(planner_names())}")
    return names


def seed_ompl(seed: int) -> bool:
    """Seed OMPL's random number generator; call it first, before anything makes an OMPL
    random generator (planners, samplers, path simplifiers: ``make_setup`` already makes
    one, setting the goal creates the setup's path simplifier).

    ``seed``: an integer 0 .. 2**32 - 1 (OMPL takes 0 as 1). Seeded in time, every later
    run in the process draws the same samples in a fresh process running the same code,
    so RRT*'s path after a given number of iterations repeats (a time-limited run still
    stops wherever the clock stops it). Returns True when ``seed`` is OMPL's seed; seeding
    again with the seed the process already has changes nothing. When OMPL's generator has
    already started with another seed, OMPL only reseeds the generator of seeds (generators
    that exist keep their state and ``ompl.util.RNG.getSeed()`` keeps the first seed):
    this is logged as a warning on the ``ompl_field`` logger (OMPL's own "already
    started" error is not printed) and False is returned.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2 ** 32:
        raise FieldError(f"seed must be an integer from 0 to {2 ** 32 - 1}, got {seed!r}")
    s = int(seed) or 1
    first = ou.RNG.getSeed()
    if first == s:
        return True
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)  # OMPL's "already started" error: reported below instead
    try:
        ou.RNG.setSeed(s)
    finally:
        ou.setLogLevel(level)
    if ou.RNG.getSeed() == s:
        return True
    _logger.warning("seed %d set too late: OMPL's random number generator had already started with seed %d, whose "
                "generators keep their state, so runs may not repeat; seed first, e.g. "
                "ompl_field.benchmark.seed_ompl(%d) before make_setup", int(seed), first, int(seed))
    return False


def _make_planner(name: str, si):
    # ompl-field's planners build their lattice inside every timed run (no caches), as
    # OMPL's planners build their roadmaps and trees
    if name == "EnergyAStar":
        return EnergyAStar(si, reuse_lattice=False)
    if name in PAPER_BASELINES:
        return EnergyAStar.baseline(si, name, reuse_lattice=False)
    return OMPL_PLANNERS[name](si)


@dataclass
class BenchResult:
    """Per-run records, the progress traces and the files of one study."""

    runs: list                      # one dict per run (see _score)
    progress: dict                  # planner -> [[(t, best cost J), ...] per run]
    logs: list
    db: Optional[str]
    config: dict
    planners: list = dc_field(default_factory=list)

    def summary(self) -> list:
        """One row per planner: solved %, mean time, best and median energy of the exact
        solutions, the best energy among violation-free ones, and violation counts."""
        rows = []
        for name in self.planners:
            rs = [r for r in self.runs if r["planner"] == name]
            ok = [r for r in rs if r["exact"]]
            clean = [r for r in ok if r["violations"] == 0]
            energies = [r["energy_j"] for r in ok]
            best = min(ok, key=lambda r: r["energy_j"]) if ok else None
            rows.append({
                "planner": name, "objective": rs[0]["objective"] if rs else "", "runs": len(rs),
                "solved_pct": 100.0 * len(ok) / len(rs) if rs else 0.0,
                "time_s": float(np.mean([r["time_s"] for r in rs])) if rs else math.nan,
                "best_energy_j": best["energy_j"] if best else math.nan,
                "median_energy_j": float(np.median(energies)) if energies else math.nan,
                "best_valid_energy_j": min((r["energy_j"] for r in clean), default=math.nan),
                "length_m": best["length_m"] if best else math.nan,
                "slope_violations": int(sum(r["slope_violations"] for r in ok)),
                "turn_violations": int(sum(r["turn_violations"] for r in ok)),
                "invalid_motions": int(sum(r["invalid_motions"] for r in ok)),
                "invalid_states": int(sum(r["invalid_states"] for r in ok)),
                "valid_solutions": len(clean),
            })
        return rows

    def table(self) -> str:
        head = (f"{'planner':<26} {'objective':<20} {'solved':>7} {'time s':>8} {'best MJ':>9} "
                f"{'median MJ':>10} {'valid MJ':>9} {'length m':>9} {'slope':>6} {'turn':>5} {'motion':>6}")
        lines = [head, "-" * len(head)]

        def mj(v):
            return f"{v / 1e6:.2f}" if np.isfinite(v) else "-"

        for r in self.summary():
            lines.append(
                f"{r['planner']:<26} {r['objective']:<20} {r['solved_pct']:>6.0f}% {r['time_s']:>8.3f} "
                f"{mj(r['best_energy_j']):>9} {mj(r['median_energy_j']):>10} {mj(r['best_valid_energy_j']):>9} "
                f"{r['length_m']:>9.0f} {r['slope_violations']:>6} {r['turn_violations']:>5} "
                f"{r['invalid_motions']:>6}")
        lines.append("energies: every exact solution scored by the full energy model; 'valid': best among "
                     "solutions with no slope, turn or motion violation; violations summed over solutions")
        return "\n".join(lines)

    def plot(self, prefix: Union[str, Path]) -> list:
        """``<prefix>-energy.png`` (energy per planner) and ``<prefix>-progress.png``
        (best energy over time for the planners that report it, EnergyAStar as points);
        both files are replaced or neither."""
        with output_set():
            return self._plot(*plot_paths(prefix))

    def _plot(self, energy_png: Path, progress_png: Path) -> list:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        out = []
        fig, ax = plt.subplots(figsize=(max(6, 1.1 * len(self.planners)), 4.5), dpi=110)
        for i, name in enumerate(self.planners):
            rs = [r for r in self.runs if r["planner"] == name and r["exact"]]
            good = [r["energy_j"] / 1e6 for r in rs if r["violations"] == 0]
            bad = [r["energy_j"] / 1e6 for r in rs if r["violations"] > 0]
            jit = np.linspace(-0.15, 0.15, max(len(rs), 1))
            ax.plot(i + jit[:len(good)], good, "o", color="#1f77b4", ms=5)
            ax.plot(i + jit[len(good):len(good) + len(bad)], bad, "x", color="#d62728", ms=6)
        ax.plot([], [], "o", color="#1f77b4", label="valid solution")
        ax.plot([], [], "x", color="#d62728", label="solution with violations")
        ax.set_xticks(range(len(self.planners)))
        ax.set_xticklabels([n + ("*" if n in PROXY_PLANNERS else "") for n in self.planners],
                           rotation=30, ha="right")
        ax.set_ylabel("energy (MJ)")
        ax.set_title(f"energy per planner ({self.config.get('time_limit_s')} s, "
                     f"{self.config.get('runs')} runs; * planned with a path-length proxy)", fontsize=9)
        ax.legend(fontsize=8)
        fig.tight_layout()
        out.append(save_figure(fig, energy_png))

        energy = self.config.get("objective") in ENERGY_KINDS
        scale, unit = (1e6, "MJ") if energy else (1.0, "m")
        fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
        for name, traces in self.progress.items():
            if not traces:
                continue
            grid = np.linspace(0, self.config["time_limit_s"], 200)
            vals = []
            for tr in traces:
                if not tr:
                    vals.append(np.full(grid.shape, np.inf))
                    continue
                t = np.array([p[0] for p in tr])
                c = np.array([p[1] for p in tr])
                idx = np.searchsorted(t, grid, side="right") - 1
                vals.append(np.where(idx >= 0, c[np.clip(idx, 0, None)], np.inf))
            med = np.median(np.array(vals), axis=0)
            ax.step(grid, np.where(np.isfinite(med), med / scale, np.nan), where="post", label=f"{name} (median)")
        for name in self.planners if energy else []:  # field figures are energies
            if name in FIELD_PLANNERS:
                rs = [r for r in self.runs if r["planner"] == name and r["exact"]]
                if rs:
                    ax.plot([r["time_s"] for r in rs], [r["energy_j"] / 1e6 for r in rs], "D", label=name)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"best {'energy' if energy else 'cost'} found ({unit})")
        ax.set_title("energy over time" if energy else f"{self.config.get('objective')} cost over time", fontsize=9)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
        fig.tight_layout()
        out.append(save_figure(fig, progress_png))
        return out


def plot_paths(prefix: Union[str, Path]) -> list:
    """The files :meth:`BenchResult.plot` writes for ``prefix``."""
    prefix = Path(prefix)
    return [prefix.with_name(prefix.name + "-energy.png"), prefix.with_name(prefix.name + "-progress.png")]


def _score(ss, name: str, objective: str) -> dict:
    """Figures of the setup's current solution, checked with the setup's own validators."""
    prob = ss.field_problem
    si = ss.getSpaceInformation()
    rec = dict(planner=name, objective=objective, exact=False, approximate=False, energy_j=math.nan,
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


def _proxy_goal(ss) -> ob.GoalState:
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


def _experiment(ss, exp_name, names, req, objective, records, progress, bar):
    si = ss.getSpaceInformation()
    bm = ot.Benchmark(ss, exp_name)
    planners = [_make_planner(n, si) for n in names]
    for p in planners:
        bm.addPlanner(p)
    done = [0]  # Benchmark runs planner by planner, req.runCount runs each, in the order added

    def current() -> str:
        return names[min(done[0] // req.runCount, len(names) - 1)]

    def post(_planner, _run):
        records.append(_score(ss, current(), objective))
        done[0] += 1
        if bar is not None:
            bar.update(1)

    def pre(_planner):
        if bar is not None:
            bar.set_postfix_str(current())

    bm.setPostRunEvent(post)
    bm.setPreRunEvent(pre)
    bm.benchmark(req)
    data = bm.getRecordedExperimentData()
    timed = {}
    for pe, name in zip(data.planners, names):  # in the order they were added
        timed[name] = [float(r.to_dict().get("time REAL", "nan")) for r in pe.runs]
        if objective != PROXY_OBJECTIVE and "best cost REAL" in pe.progressPropertyNames:
            progress[name] = [[(float(p["time REAL"]), float(p["best cost REAL"])) for p in run]
                              for run in pe.runsProgressData]
    return bm, planners, timed


def run_benchmark(setup, planners: Union[str, Sequence[str]] = DEFAULT_PLANNERS, time_limit: float = 5.0,
                  runs: int = 3, seed: Optional[int] = None, log: Union[str, Path] = "bench.log",
                  db: Union[str, Path, None] = None, simplify: bool = False, max_mem_mb: float = 4096.0,
                  progress: bool = False, name: Optional[str] = None) -> BenchResult:
    """Benchmark ``planners`` on ``setup`` (from :func:`ompl_field.make_setup`).

    Writes the OMPL log to ``log`` (and, when PRM/PRM* are chosen, their proxy
    experiment to ``<log stem>.proxy.log``), and with ``db`` the SQLite database made by
    the wheel's ``ompl_benchmark_statistics`` from those logs, plus ompl-field's per-run
    figures as extra ``runs`` columns. ``seed`` seeds OMPL's RNG with :func:`seed_ompl`
    (None: left as it is); that works only before anything made an OMPL random generator,
    and ``make_setup`` makes one, so for reproducible runs call ``seed_ompl(seed)`` first,
    before building the setup: ``run_benchmark`` then finds the seed in place. A seed set
    too late is logged as a warning and ``config["seed_applied"]`` is False. EnergyAStar
    is deterministic anyway. ``simplify=False`` keeps each planner's raw solution, which
    is what gets scored. EnergyAStar and the paper configurations build their lattice
    inside every timed run (``reuse_lattice=False``), as OMPL's planners build theirs.
    """
    if getattr(setup, "field_problem", None) is None:
        raise FieldError("run_benchmark needs a setup built by ompl_field.make_setup")
    names = check_planners(planners)
    log = check_run(time_limit, runs, log)
    prob = setup.field_problem
    seed_applied = None if seed is None else seed_ompl(seed)
    req = ot.Request()
    req.maxTime = float(time_limit)
    req.maxMem = float(max_mem_mb)
    req.runCount = int(runs)
    req.displayProgress = False
    req.saveConsoleOutput = False  # else OMPL writes ompl_<host>_<date>.console files into the cwd
    req.simplify = bool(simplify)
    main = [n for n in names if n not in PROXY_PLANNERS]
    proxy = [n for n in names if n in PROXY_PLANNERS]
    # OMPL's log keeps the experiment name up to its first blank
    exp = (name or f"ompl-field_{prob.field.name}_{prob.vehicle.name}_{prob.space}").replace(" ", "_")
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(names) * runs, desc="bench", unit="run", leave=False)
    records, prog, logs, keep, timed = [], {}, [], [], {}
    try:
        if main:
            bm, ps, t = _experiment(setup, exp, main, req, prob.objective, records, prog, bar)
            keep.append((bm, ps))
            timed.update(t)
            logs.append(_save_log(bm, log))
        if proxy:
            obj, goal = prob.optimization_objective, prob.goal
            plen = ob.PathLengthOptimizationObjective(setup.getSpaceInformation())
            setup.setOptimizationObjective(plen)
            setup.setGoal(_proxy_goal(setup))
            try:
                bm, ps, t = _experiment(setup, exp + "_prm-path-length-proxy", proxy, req, PROXY_OBJECTIVE,
                                        records, prog, bar)
                keep.append((bm, ps, plen))
                timed.update(t)
                logs.append(_save_log(bm, log.with_name(log.stem + ".proxy.log") if main else log))
            finally:
                setup.setOptimizationObjective(obj)
                setup.setGoal(goal)
    finally:
        if bar is not None:
            bar.close()
    # the logged run time (OMPL's own clock) for every record, in run order per planner
    seen: dict = {}
    for r in records:
        i = seen.get(r["planner"], 0)
        seen[r["planner"]] = i + 1
        ts = timed.get(r["planner"], [])
        r["run"] = i
        r["time_s"] = ts[i] if i < len(ts) else math.nan
    config = dict(field=prob.field.name, vehicle=prob.vehicle.name, space=prob.space, objective=prob.objective,
                  start=list(prob.start_xy), goal=list(prob.goal_xy), time_limit_s=float(time_limit),
                  runs=int(runs), seed=None if seed is None else int(seed), seed_applied=seed_applied,
                  simplify=bool(simplify), planners=names,
                  proxy_reason=next(iter(PROXY_PLANNERS.values())) if proxy else None)
    res = BenchResult(records, prog, logs, None, config, planners=names)
    if db is not None:
        res.db = to_sqlite(logs, db, records)
    return res


def check_run(time_limit, runs, log) -> Path:
    """The run arguments, checked (one FieldError each); returns the log path."""
    if not (isinstance(time_limit, (int, float)) and math.isfinite(time_limit) and time_limit > 0):
        raise FieldError(f"time limit must be a positive number of seconds, got {time_limit!r}")
    if not (isinstance(runs, int) and runs >= 1):
        raise FieldError(f"runs must be a positive integer, got {runs!r}")
    log = Path(log)
    if log.suffix != ".log":
        raise FieldError(f"log file {log} must end in .log (the OMPL benchmark log format)")
    return log


def _save_log(bm, dest: Path) -> str:
    with atomic_write(dest) as tmp:
        if not bm.saveResultsToFile(str(tmp)):
            raise FieldError(f"OMPL could not write the benchmark log {dest}")
    return str(dest)


#: ompl-field's per-run columns added to the database's ``runs`` table.
DB_COLUMNS = {"field_energy": ("energy_j", "REAL"), "field_length": ("length_m", "REAL"),
              "slope_violations": ("slope_violations", "INTEGER"), "turn_violations": ("turn_violations", "INTEGER"),
              "invalid_states": ("invalid_states", "INTEGER"), "invalid_motions": ("invalid_motions", "INTEGER"),
              "field_objective": ("objective", "TEXT")}


def to_sqlite(logs: Sequence[Union[str, Path]], db: Union[str, Path], records: Optional[list] = None) -> str:
    """Convert OMPL logs to SQLite with the wheel's ``ompl_benchmark_statistics`` (a new
    database, written atomically); with ``records`` (from :func:`run_benchmark`) add
    ompl-field's per-run figures as columns of ``runs``."""
    db = Path(db)
    with atomic_write(db) as tmp:
        tmp.unlink()  # the statistics script creates the file
        # inside an output set the logs may still be temporaries (staged_path)
        # an interrupted CLI kills it before removing tmp
        with registered_child([sys.executable, "-m", "ompl.ompl_benchmark_statistics", "-d", str(tmp),
                               *(str(staged_path(p)) for p in logs)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as proc:
            try:
                _, err = proc.communicate()
            except BaseException:
                proc.kill()
                proc.wait()
                raise
        if proc.returncode != 0 or not tmp.exists():
            last = (err.strip().splitlines() or ["no output"])[-1]
            raise FieldError(f"ompl_benchmark_statistics could not convert {', '.join(map(str, logs))}: {last}")
        if records:
            _add_field_columns(tmp, records)
    return str(db)


def _add_field_columns(db: Path, records: list) -> None:
    con = sqlite3.connect(db)
    try:
        cur = con.cursor()
        for col, (_, typ) in DB_COLUMNS.items():
            cur.execute(f'ALTER TABLE runs ADD COLUMN "{col}" {typ}')
        rows = cur.execute("SELECT runs.id, plannerConfigs.name FROM runs JOIN plannerConfigs "
                           "ON runs.plannerid = plannerConfigs.id ORDER BY runs.id").fetchall()
        # the logs hold the runs planner by planner in the order they ran, as the records
        # do; OMPL may rename a planner after setup (BIT* logs as kBITstar), so match by position
        if len(rows) != len(records):
            raise FieldError(f"{db}: {len(rows)} runs in the database but {len(records)} scored runs")
        for (run_id, _), r in zip(rows, records):
            vals = [None if isinstance(r[k], float) and not math.isfinite(r[k]) else r[k]
                    for k, _ in DB_COLUMNS.values()]
            cur.execute("UPDATE runs SET " + ", ".join(f'"{c}" = ?' for c in DB_COLUMNS) + " WHERE id = ?",
                        (*vals, run_id))
        con.commit()
    finally:
        con.close()
