"""Running a campaign: its pending tasks on a Dask cluster (a scheduler address, or a
``LocalCluster`` of one-thread worker processes), or one after another without Dask
(``workers=0``); results stored as each task finishes; the summary and plots at the end."""

from __future__ import annotations

import contextlib
import logging
import math
import re
import sys
import uuid
import warnings
from dataclasses import dataclass, field as dc_field
from pathlib import Path
from typing import Any, Callable, Optional, Union

import numpy as np

from ...errors import FieldError
from .config import CampaignConfig, input_fingerprints, load_config
from .database import CampaignDB
from .worker import execute_task

__all__ = ["run_campaign", "CampaignResult", "summarize"]

_logger = logging.getLogger("ompl_field")
_TRACKER_QUIET = "ignore:resource_tracker:UserWarning"

#: Seconds to reach a ``--scheduler`` before the campaign is refused as unreachable.
CONNECT_TIMEOUT_S = 5.0
#: Seconds a scheduler may have no worker before the campaign stops, its tasks not run
#: (``$OMPL_FIELD_WORKER_WAIT`` overrides).
WORKER_WAIT_S = 60.0
WORKER_WAIT_ENV = "OMPL_FIELD_WORKER_WAIT"


@dataclass
class CampaignResult:
    """What a campaign run did and what its database holds."""

    db: str
    total: int                       # tasks in the campaign
    skipped: int                     # finished before this run (resumed)
    ran: int                         # finished in this run
    failed: int                      # of those, failed (crash, hang)
    lost: int                        # not finished: workers died too often, or the scheduler was lost
    rows: list = dc_field(default_factory=list)   # per task, from the database (CampaignDB.task_rows)
    why_lost: str = ""               # why tasks were not run ("" : workers died or the scheduler was lost)

    def summary(self) -> list:
        return summarize(self.rows)

    def table(self) -> str:
        rows = self.summary()
        pw = max([40] + [len(r["problem"]) for r in rows])  # whole names, the columns aligned
        nw = max([20] + [len(r["planner"]) for r in rows])
        head = (f"{'problem':<{pw}} {'time':>6} {'planner':<{nw}} {'runs':>5} {'failed':>6} {'solved':>7} "
                f"{'median MJ':>10} {'best MJ':>9} {'/EnergyA*':>9}")
        lines = [head, "-" * len(head)]

        def f(v: Optional[float], scale: float = 1e6, fmt: str = ".2f") -> str:
            return format(v / scale, fmt) if v is not None and math.isfinite(v) else "-"

        for r in rows:
            lines.append(f"{r['problem']:<{pw}} {r['time_limit']:>5g}s {r['planner']:<{nw}} {r['runs']:>5} "
                         f"{r['failed']:>6} {r['solved_pct']:>6.0f}% {f(r['median_energy_j']):>10} "
                         f"{f(r['best_energy_j']):>9} {f(r['ratio_to_energy_astar'], 1, '.3f'):>9}")
        lines.append("solved: exact solutions among all runs (failed ones count as unsolved); energies of the exact "
                     "solutions; /EnergyA*: median energy over EnergyAStar's on the same problem")
        return "\n".join(lines)

    def plot(self, directory: Union[str, Path]) -> list:
        """Per experiment ``<dir>/<experiment>-energy.png`` and ``-progress.png`` (as
        :meth:`ompl_field.benchmark.BenchResult.plot`) and ``<dir>/campaign-ratio.png``
        (each planner's median energy over EnergyAStar's, one point per experiment)."""
        return plot_campaign(self, Path(directory))


def summarize(rows: list) -> list:
    """One row per (problem, time limit, planner): runs, failed, solved %, median and best
    energy of the exact solutions, and the median's ratio to EnergyAStar's median."""
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["problem"], r["time_limit"], r["planner"]), []).append(r)
    out = []
    for (prob, t, planner), rs in sorted(groups.items()):
        ok = [r for r in rs if _exact(r)]
        en = [r["field_energy"] for r in ok if r.get("field_energy") is not None]
        out.append(dict(problem=prob, time_limit=t, planner=planner, runs=len(rs),
                        failed=sum(r["status"] == "failed" for r in rs),
                        solved_pct=100.0 * len(ok) / len(rs),
                        median_energy_j=float(np.median(en)) if en else math.nan,
                        best_energy_j=float(min(en)) if en else math.nan,
                        violations=int(sum(sum(r.get(c) or 0 for c in ("slope_violations", "turn_violations",
                                                                        "invalid_states", "invalid_motions"))
                                           for r in ok))))
    ref = {(r["problem"], r["time_limit"]): r["median_energy_j"] for r in out if r["planner"] == "EnergyAStar"}
    for r in out:
        e = ref.get((r["problem"], r["time_limit"]), math.nan)
        r["ratio_to_energy_astar"] = r["median_energy_j"] / e if math.isfinite(e) and e > 0 else math.nan
    return out


def _exact(r: dict) -> bool:
    return r["status"] == "done" and bool(r.get("solved")) and not bool(r.get("approximate_solution"))


def run_campaign(config: Union[str, Path, CampaignConfig], scheduler: Optional[str] = None, workers: int = 2,
                 db: Union[str, Path, None] = None, retry_failed: bool = False, progress: bool = False,
                 only: Optional[list] = None) -> CampaignResult:
    """Run (or resume) the campaign ``config`` (a file path or a :class:`CampaignConfig`).

    ``scheduler``: a Dask scheduler address (``tcp://host:8786``); else a ``LocalCluster``
    of ``workers`` one-thread worker processes; ``workers=0`` runs the tasks one after
    another from this process (no Dask; each still in a fresh process). Tasks already in
    the database (``db``, default the config's) are not run again (``retry_failed``: the
    failed ones are). ``only``: run just these task keys. ``progress``: a tqdm bar."""
    from .worker import close_server, start_server

    serial = workers == 0 and scheduler is None
    if serial:  # the fork servers' imports and warm-up overlap the config's checks (ended if unused)
        start_server(SERIAL_SERVERS)
    try:
        cfg = config if isinstance(config, CampaignConfig) else load_config(config, database=db)
        if db is not None:
            cfg.database = Path(db)
        if not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 0):
            raise FieldError(f"workers must be a non-negative integer, got {workers!r}")
        tasks = cfg.tasks()
        if only is not None:
            keys = {t["key"] for t in tasks}
            bad = [k for k in only if k not in keys]
            if bad:
                raise FieldError(f"no task {bad[0]!r} in this campaign")
            tasks = [t for t in tasks if t["key"] in set(only)]
        return _run(cfg, tasks, scheduler, workers, retry_failed, progress)
    finally:
        if serial:
            close_server()


def _run(cfg: CampaignConfig, tasks: list, scheduler: Optional[str], workers: int, retry_failed: bool,
         progress: bool) -> CampaignResult:
    from .worker import sweep_leftovers

    sweep_leftovers()  # task folders of campaigns killed before they could remove them
    store = CampaignDB(cfg.database)
    try:
        store.check_config(cfg.seed, cfg.problems, input_fingerprints(cfg.inputs))
        store.check_writable()
        done = store.finished(retry_failed)
        pending = [t for t in tasks if t["key"] not in done]
        overlap = False  # workers = 0: the next task sets up while one runs, and ends while the next runs
        if pending and scheduler is None:  # the task processes at once here (a scheduler's workers are elsewhere)
            from ...errors import GridTooLargeError
            from ...memory import check_campaign_memory

            shapes = _grid_shapes([p.field for p in cfg.problems])
            if workers == 0:
                try:
                    check_campaign_memory(shapes, SERIAL_SERVERS)
                    overlap = True
                except GridTooLargeError:
                    pass
            if not overlap:
                check_campaign_memory(shapes, workers)
        counts = dict(ran=0, failed=0, lost=0)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(tasks), initial=len(tasks) - len(pending), desc="campaign", unit="run",
                       smoothing=0.1)

        def finished(spec: dict, result: dict) -> None:
            store.add(spec, result)
            counts["ran"] += 1
            if result["status"] == "failed":
                counts["failed"] += 1
                _logger.warning("%s: %s", spec["key"], result["reason"])
            if bar is not None:
                bar.update(1)
                bar.set_postfix(failed=counts["failed"], refresh=False)

        why: list = []
        try:
            if pending and scheduler is None and workers == 0:
                _run_serial(pending, finished, overlap)
            elif pending:
                _run_dask(pending, scheduler, workers, finished, counts, why)
        finally:
            if bar is not None:
                bar.close()
        return CampaignResult(str(cfg.database), len(tasks), len(tasks) - len(pending), counts["ran"],
                              counts["failed"], counts["lost"], rows=store.task_rows(), why_lost="".join(why[:1]))
    finally:
        store.close()


#: Fork servers of a campaign with ``workers = 0``: one task's process sets up and waits
#: while the other's planner runs, then scores and stores its run while the next one plans.
SERIAL_SERVERS = 2


def _run_serial(pending: list, finished: Callable[[dict, dict], None], overlap: bool = True) -> None:
    """The tasks one run at a time, in order: with ``overlap``, two threads hand them to
    this process's two fork servers and a gate lets one planner run at a time (a task's
    setup and its scoring, log and database overlap its neighbours' runs); each task is
    stored while the next one runs."""
    import threading
    from concurrent.futures import ThreadPoolExecutor

    from .worker import close_server

    overlap = overlap and len(pending) > 1
    gate = threading.Semaphore(1) if overlap else None
    pool = ThreadPoolExecutor(max_workers=SERIAL_SERVERS if overlap else 1, thread_name_prefix="ompl-field-task")
    try:
        futures = [pool.submit(execute_task, spec, None, gate) for spec in pending]
        for spec, fut in zip(pending, futures):
            finished(spec, fut.result())
    finally:
        pool.shutdown(wait=False, cancel_futures=True)
        close_server()  # a task still running dies with its server
        pool.shutdown(wait=True)


def _grid_shapes(fields: list) -> list:
    """``(name, rows, cols)`` of each distinct field spec's grid (the demo's from its cached
    field, a GeoTIFF's from the DEM's header)."""
    from ... import datasets
    from ..._rasterio_io import grid_shape

    out = {}
    for f in fields:
        key = (bool(f.get("demo", False)), f.get("dem"), f.get("cell_size"))
        if key not in out:
            cs = key[2]
            rows, cols = (datasets.demo_field(90.0 if cs is None else float(cs)).shape if key[0]
                          else grid_shape(Path(str(f["dem"])), None if cs is None else float(cs)))
            out[key] = (str(f.get("name") or f.get("dem")), rows, cols)
    return list(out.values())


def _worker_wait_s() -> float:
    import os

    try:
        v = float(os.environ.get(WORKER_WAIT_ENV, WORKER_WAIT_S))
    except ValueError:
        return WORKER_WAIT_S
    return v if math.isfinite(v) and v > 0 else WORKER_WAIT_S


def _connect(scheduler: str) -> Any:
    """A Client of the scheduler at ``scheduler``, reached within :data:`CONNECT_TIMEOUT_S`,
    or FieldError naming the address and what is wrong."""
    import dask
    from distributed import Client

    try:
        with dask.config.set({"distributed.comm.timeouts.connect": f"{CONNECT_TIMEOUT_S}s"}):
            return Client(scheduler, set_as_default=False, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:
        raise FieldError(f"--scheduler {scheduler}: no Dask scheduler reached within {CONNECT_TIMEOUT_S:g} s "
                         f"({type(exc).__name__}); is `dask scheduler` running there?") from None
    except (ValueError, TypeError, KeyError) as exc:
        raise FieldError(f"--scheduler {scheduler}: not a scheduler address such as tcp://host:8786 "
                         f"({type(exc).__name__}: {exc})") from None


def _run_dask(pending: list, scheduler: Optional[str], workers: int, finished: Callable[[dict, dict], None],
              counts: dict, why: list) -> None:
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise FieldError("campaigns on a cluster need Dask's distributed (pip install 'ompl-field[campaign]'); "
                         "or run them one after another with workers = 0") from None
    # Dask's own reports (a lost connection, a restarted worker, its dashboard) on stderr:
    # the campaign reports what they mean (tasks lost, to be run again), with -v Dask's too
    levels = {}
    if not _logger.isEnabledFor(logging.INFO):
        for name in ["distributed", *(n for n in logging.root.manager.loggerDict if n.startswith("distributed."))]:
            levels[name] = logging.getLogger(name).level
            logging.getLogger(name).setLevel(logging.CRITICAL)
    from ...outputs import registered_directory
    from .worker import task_dir_prefix

    cluster = client = None
    try:
        if scheduler is None:
            # an interrupted campaign ends with os._exit: multiprocessing's resource tracker
            # would then warn about the cluster's semaphores on stderr (after the one line)
            if _TRACKER_QUIET not in sys.warnoptions:
                sys.warnoptions.append(_TRACKER_QUIET)
            with warnings.catch_warnings():
                # without a dashboard the scheduler still serves HTTP (health, metrics) on port
                # 8787, or another when a second campaign holds it, and warns of the move
                warnings.filterwarnings("ignore", message=r"Port \d+ is already in use")
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=logging.ERROR,
                                       preload=["ompl_field.benchmark.campaign.preload"])  # servers start at once
        if cluster is not None:
            client = Client(cluster, set_as_default=False)
        else:
            assert scheduler is not None
            client = _connect(scheduler)
            wait = _worker_wait_s()
            try:
                client.wait_for_workers(1, timeout=wait)
            except (TimeoutError, OSError):
                counts["lost"] += len(pending)
                why.append(f"no workers connected to {scheduler} after {wait:g} s; start workers "
                           "(dask worker ADDRESS) or use --workers")
                return
        if cluster is None:
            from .worker import start_server

            with contextlib.suppress(Exception):  # each worker's fork server starts now, not on its first task
                client.run(start_server)
        with contextlib.ExitStack() as stack:
            # the local workers' task folders in one of this process's, which an interrupt removes
            root = None if cluster is None else str(stack.enter_context(registered_directory(task_dir_prefix())))
            _gather(client, pending, root, finished, counts, why, scheduler)
    finally:
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=CONNECT_TIMEOUT_S)
        if cluster is not None:
            cluster.close()
        for name, level in levels.items():  # as they were
            logging.getLogger(name).setLevel(level)


def _gather(client: Any, pending: list, root: Optional[str], finished: Callable[[dict, dict], None], counts: dict,
            why: list, scheduler: Optional[str]) -> None:
    """Submit the tasks and store each as it finishes; a lost scheduler ends the loop, the
    tasks not stored counted as lost (the campaign is incomplete, to be run again)."""
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]  # two campaigns on one scheduler never share a key
    futures = {client.submit(execute_task, spec, root, pure=False, key=f"ompl-field-{token}-{i}-{_slug(spec['key'])}"):
               spec for i, spec in enumerate(pending)}
    stored = 0
    try:
        for fut in as_completed(list(futures), loop=client.loop):
            spec = futures[fut]
            if fut.status == "finished":
                result = fut.result()
                finished(spec, result)
                stored += 1
                continue
            stored += 1
            exc = fut.exception()
            if type(exc).__name__ == "KilledWorker":
                counts["lost"] += 1
                _logger.info("%s: lost (its workers died: %s)", spec["key"], exc)
            elif fut.status == "cancelled":
                counts["lost"] += 1
            else:
                finished(spec, dict(key=spec["key"], status="failed", reason=f"task error: {type(exc).__name__}: "
                                    f"{exc}", records=[], host=None, wall_s=None))
    except FieldError:
        raise
    except Exception as exc:  # the scheduler lost (CommClosedError, a cancelled gather, ...)
        if client.status == "running" and type(exc).__name__ not in _LOST:
            raise
        counts["lost"] += len(futures) - stored
        why.append(f"the Dask scheduler {scheduler or ''} was lost ({type(exc).__name__})".replace("  ", " "))


#: Exceptions that mean the connection to the scheduler is gone
_LOST = ("CommClosedError", "CancelledError", "FutureCancelledError", "StreamClosedError", "TimeoutError",
         "OSError", "ConnectionResetError", "ConnectionRefusedError")


def _slug(key: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.@-]+", "_", key)


def plot_campaign(res: CampaignResult, directory: Path) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .. import BenchResult
    from ...export import save_figure
    from ...outputs import output_set

    directory.mkdir(parents=True, exist_ok=True)
    store = CampaignDB(res.db)
    files = []
    try:
        with output_set():
            groups: dict = {}
            for r in res.rows:
                groups.setdefault((r["problem"], r["time_limit"]), []).append(r)
            for (prob, t), rs in sorted(groups.items()):
                planners = list(dict.fromkeys(r["planner"] for r in sorted(rs, key=lambda r: r["key"])))
                runs = [dict(planner=r["planner"], exact=_exact(r), time_s=r.get("time") or math.nan,
                             energy_j=r.get("field_energy") if r.get("field_energy") is not None else math.nan,
                             violations=sum(r.get(c) or 0 for c in ("slope_violations", "turn_violations",
                                                                    "invalid_states", "invalid_motions")))
                        for r in rs]
                ids = {r["key"]: r for r in rs}
                prog_rows = store.con.execute(
                    "SELECT key, runid FROM campaign_tasks WHERE runid IS NOT NULL AND problem = ? AND time_limit = ?",
                    (prob, t)).fetchall()
                traces = store.progress_of([rid for _, rid in prog_rows])
                progress: dict = {}
                for key, rid in prog_rows:
                    r = ids.get(key)
                    if r is not None and rid in traces and r.get("field_objective") != "path-length (proxy)":
                        progress.setdefault(r["planner"], []).append(traces[rid])
                br = BenchResult(runs, progress, [], res.db, dict(field=prob, time_limit_s=t, runs=max(
                    sum(r["planner"] == p for r in rs) for p in planners), objective="energy"), planners=planners)
                files += br.plot(directory / f"{_slug(prob)}_{t:g}s")
            ratios: dict = {}  # planner -> [(experiment, ratio)]
            for r in res.summary():
                if r["planner"] != "EnergyAStar" and math.isfinite(r["ratio_to_energy_astar"]):
                    ratios.setdefault(r["planner"], []).append((f"{r['problem']} {r['time_limit']:g}s",
                                                                r["ratio_to_energy_astar"]))
            experiments = sorted({e for vals in ratios.values() for e, _ in vals})
            style = {e: (("o", "s", "^", "D", "v", "P", "X", "*")[i % 8], f"C{i % 10}") for i, e in enumerate(experiments)}
            fig, ax = plt.subplots(figsize=(max(6, 1.1 * len(ratios)), 4.5), dpi=110)
            for i, (name, vals) in enumerate(sorted(ratios.items())):
                xs = i + np.linspace(-0.15, 0.15, len(vals))
                for x, (e, v) in zip(xs, vals):  # one marker and colour per experiment, named in the legend
                    ax.plot([x], [v], style[e][0], color=style[e][1], ms=6)
                ax.plot([i - 0.25, i + 0.25], [np.median([v for _, v in vals])] * 2, "-", color="k")
            ax.axhline(1.0, color="#2ca02c", lw=1, label="EnergyAStar")
            for e in experiments:
                ax.plot([], [], style[e][0], color=style[e][1], ms=6, ls="", label=e)
            ax.set_xticks(range(len(ratios)))
            ax.set_xticklabels(sorted(ratios), rotation=30, ha="right")
            ax.set_ylabel("median energy / EnergyAStar's")
            ax.set_title("one point per experiment (problem, time limit)\nbar: median over experiments", fontsize=9)
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
            fig.tight_layout()
            files.append(save_figure(fig, directory / "campaign-ratio.png", bbox_inches="tight"))  # legend beside
    finally:
        store.close()
    return files
