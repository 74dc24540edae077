"""The runner: OMPL's seed, the run arguments, and :func:`run_benchmark`, which runs the
chosen planners through ``ompl.tools.Benchmark`` (the PRM family in the proxy
experiment), scores every solution and writes the logs and, on request, the database."""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any, Callable, Optional, Sequence, Union

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.tools as ot
import ompl.util as ou

from ..compiling import compile_clock
from ..errors import FieldError
from .proxy import PROXY_OBJECTIVE, proxy_problem
from .configs import parse_config
from .registry import DEFAULT_PLANNERS, PROXY_PLANNERS, check_planners, make_planner
from .results import BenchResult
from .scoring import score_solution
from .sqlite import save_log, to_sqlite

__all__ = ["seed_ompl", "run_benchmark", "check_run"]

_logger = logging.getLogger("ompl_field")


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


def _experiment(ss: og.SimpleSetup, exp_name: str, names: list[str], req: ot.Request, objective: str,
                records: list[dict[str, Any]], progress: dict[str, list[list[tuple[float, float]]]],
                bar: Any, before_run: Optional[Callable[[], None]] = None,
                after_run: Optional[Callable[[], None]] = None
                ) -> tuple[ot.Benchmark, list[ob.Planner], dict[str, list[float]]]:
    si = ss.getSpaceInformation()
    bm = ot.Benchmark(ss, exp_name)
    planners = [make_planner(n, si) for n in names]
    for p in planners:
        bm.addPlanner(p)
    done = [0]  # Benchmark runs planner by planner, req.runCount runs each, in the order added

    def current() -> str:
        return names[min(done[0] // req.runCount, len(names) - 1)]

    compiled: list[float] = []  # per run, in run order: numba's compilation (a first run's), not planning
    mark = [0.0]

    def post(_planner: ob.Planner, _run: Any) -> None:
        compiled.append(clock.seconds - mark[0])
        if after_run is not None:
            after_run()
        records.append(score_solution(ss, current(), objective))
        done[0] += 1
        if bar is not None:
            bar.update(1)

    def pre(_planner: ob.Planner) -> None:
        if before_run is not None:
            before_run()
        mark[0] = clock.seconds
        if bar is not None:
            bar.set_postfix_str(current())

    bm.setPostRunEvent(post)
    bm.setPreRunEvent(pre)
    with compile_clock() as clock:
        bm.benchmark(req)
    data = bm.getRecordedExperimentData()
    timed = {}
    for k, (pe, name) in enumerate(zip(data.planners, names)):  # in the order they were added
        own = compiled[k * req.runCount:(k + 1) * req.runCount]
        timed[name] = [float(r.to_dict().get("time REAL", "nan")) - (own[i] if i < len(own) else 0.0)
                       for i, r in enumerate(pe.runs)]
        # the best cost's type differs by planner (BIT*: DOUBLE, the RRT* family: REAL)
        cost = next((k for k in ("best cost REAL", "best cost DOUBLE") if k in pe.progressPropertyNames), None)
        if objective != PROXY_OBJECTIVE and cost is not None:
            progress[name] = [[(float(p["time REAL"]), float(p[cost])) for p in run]
                              for run in pe.runsProgressData]
    return bm, planners, timed


def run_benchmark(setup: og.SimpleSetup, planners: Union[str, Sequence[str]] = DEFAULT_PLANNERS,
                  time_limit: float = 5.0, runs: int = 3, seed: Optional[int] = None, log: Union[str, Path] = "bench.log",
                  db: Union[str, Path, None] = None, simplify: bool = False, max_mem_mb: float = 4096.0,
                  progress: bool = False, name: Optional[str] = None,
                  convert_in_process: bool = False, before_run: Optional[Callable[[], None]] = None,
                  after_run: Optional[Callable[[], None]] = None) -> BenchResult:
    """Benchmark ``planners`` on ``setup`` (from :func:`ompl_field.make_setup`).

    Writes the OMPL log to ``log`` (and, when PRM/PRM* are chosen, their proxy
    experiment to ``<log stem>.proxy.log``), and with ``db`` the SQLite database made by
    the wheel's ``ompl_benchmark_statistics`` from those logs, plus ompl-field's per-run
    figures as extra ``runs`` columns. ``seed`` seeds OMPL's RNG with :func:`seed_ompl`
    (None: left as it is); that works only before anything made an OMPL random generator,
    and ``make_setup`` makes one, so for reproducible runs call ``seed_ompl(seed)`` first,
    before building the setup: ``run_benchmark`` then finds the seed in place. A seed set
    too late is logged as a warning and ``config["seed_applied"]`` is False. EnergyAStar
    is deterministic anyway. ``convert_in_process``: convert the logs with
    ``ompl.tools.readBenchmarkLog`` in this process (a campaign task does) instead of the
    ``ompl_benchmark_statistics`` script in a child process. ``before_run`` / ``after_run``:
    called just before each run's clock starts (OMPL's pre-run event) and as soon as its
    planner returned (the post-run event, before the scoring). ``simplify=False`` keeps each planner's raw solution, which
    is what gets scored. EnergyAStar and the paper configurations build their lattice
    inside every timed run (``reuse_lattice=False``), as OMPL's planners build theirs.

    Returns a :class:`BenchResult`: ``runs`` (one dict per run: ``planner``, ``exact``,
    ``energy_j`` in joules by the full energy model, ``length_m``, the violation counts,
    ``time_s``), ``progress``, ``logs``, ``db`` and ``config``; ``summary()`` and
    ``table()`` give one row per planner.

    >>> import ompl_field as of
    >>> from ompl_field.benchmark import run_benchmark
    >>> field = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
    >>> setup = of.make_setup(field, "medium", start=(100.0, 100.0), goal=(250.0, 300.0))
    >>> res = run_benchmark(setup, ["EnergyAStar", "paper-astar"], time_limit=1.0, runs=2,
    ...                     log="bench.log")          # writes ./bench.log
    >>> for row in res.summary():
    ...     print(f"{row['planner']:<12} solved {row['solved_pct']:.0f}%, best {row['best_energy_j'] / 1e6:.2f} MJ")
    EnergyAStar  solved 100%, best 12.97 MJ
    paper-astar  solved 100%, best 13.43 MJ
    >>> res.logs
    ['bench.log']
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
    main = [n for n in names if parse_config(n).planner not in PROXY_PLANNERS]
    proxy = [n for n in names if parse_config(n).planner in PROXY_PLANNERS]
    # OMPL's log keeps the experiment name up to its first blank
    exp = (name or f"ompl-field_{prob.field.name}_{prob.vehicle.name}_{prob.space}").replace(" ", "_")
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(names) * runs, desc="bench", unit="run", leave=False)
    records: list[dict[str, Any]] = []                         # score_solution's, in run order
    prog: dict[str, list[list[tuple[float, float]]]] = {}       # planner -> [[(t, best cost)] per run]
    logs: list[str] = []
    keep: list[tuple[Any, ...]] = []  # (Benchmark, planners[, proxy objective]): held while OMPL may use them
    timed: dict[str, list[float]] = {}
    try:
        if main:
            bm, ps, t = _experiment(setup, exp, main, req, prob.objective, records, prog, bar, before_run, after_run)
            keep.append((bm, ps))
            timed.update(t)
            logs.append(save_log(bm, log, main, ps))
        if proxy:
            with proxy_problem(setup) as plen:
                bm, ps, t = _experiment(setup, exp + "_prm-path-length-proxy", proxy, req, PROXY_OBJECTIVE,
                                        records, prog, bar, before_run, after_run)
                keep.append((bm, ps, plen))
                timed.update(t)
                logs.append(save_log(bm, log.with_name(log.stem + ".proxy.log") if main else log, proxy, ps))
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
        res.db = to_sqlite(logs, db, records, in_process=convert_in_process)
    return res


def check_run(time_limit: Any, runs: Any, log: Union[str, Path]) -> Path:
    """The run arguments, checked (one FieldError each); returns the log path."""
    if not (isinstance(time_limit, (int, float)) and math.isfinite(time_limit) and time_limit > 0):
        raise FieldError(f"time limit must be a positive number of seconds, got {time_limit!r}")
    if not (isinstance(runs, int) and runs >= 1):
        raise FieldError(f"runs must be a positive integer, got {runs!r}")
    log = Path(log)
    if log.suffix != ".log":
        raise FieldError(f"log file {log} must end in .log (the OMPL benchmark log format)")
    return log
