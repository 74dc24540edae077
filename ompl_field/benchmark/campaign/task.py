"""One campaign task run in the current process: the field of a task's spec, and the task
itself (seed OMPL, build the problem, one ``run_benchmark``, its records written beside
the log). :mod:`~ompl_field.benchmark.campaign.worker` starts the processes this runs in
(through :mod:`~ompl_field.benchmark.campaign.forkserver`), and watches them."""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Any

__all__ = ["load_field", "run_task"]


def load_field(fspec: dict) -> Any:
    """The field of a task's ``field`` spec (demo, or a DEM/landcover GeoTIFF pair), with its
    ``barriers`` file burnt in."""
    from ... import datasets
    from ...terrain import FieldModel

    cs = fspec.get("cell_size")
    if fspec.get("demo"):
        field = datasets.demo_field(90.0 if cs is None else float(cs))
    else:
        field = FieldModel.from_files(fspec["dem"], fspec["landcover"], friction=fspec.get("friction", "paper"),
                                      cell_size=None if cs is None else float(cs))
    if fspec.get("barriers"):
        from ...barriers import burn_barriers

        field = burn_barriers(field, fspec["barriers"])
    return field


def run_task(spec: dict, out: Path, field: Any = None, gated: bool = False) -> None:
    """Run task ``spec`` in this process (``field``: its field, already loaded), write its
    records, log and database into ``out``, and end the process (``os._exit(0)``).

    ``gated``: once set up, just before its run, mark ``out/ready`` and wait for
    ``out/go`` (the watcher's: the previous task's planner has returned), and mark
    ``out/planned`` as soon as the planner returned."""
    t0 = time.perf_counter()
    from .. import run_benchmark, seed_ompl

    seed_ompl(int(spec["seed"]))  # first: before anything creates OMPL's generator
    import ompl.util as ou

    ou.setLogLevel(ou.LogLevel.LOG_ERROR)
    from ...problem import make_setup

    if field is None:
        field = load_field(spec["field"])
    ss = make_setup(field, spec["vehicle"], spec["start"], spec["goal"], objective=spec["objective"],
                    space=spec["space"])
    t1 = time.perf_counter()
    from ...compiling import compile_marker

    def before_run() -> None:
        (out / "ready").touch()
        while not (out / "go").exists():
            time.sleep(0.001)

    (out / "planning").touch()
    with compile_marker(out / "compiling"):  # the watchdog does not count numba's first-run compiling
        res = run_benchmark(ss, [spec["planner"]], time_limit=spec["time_limit"], runs=1, seed=int(spec["seed"]),
                            log=out / "task.log", db=out / "task.db", name=spec["key"].replace(" ", "_"),
                            convert_in_process=True, before_run=before_run if gated else None,
                            after_run=(lambda: (out / "planned").touch()) if gated else None)
    t2 = time.perf_counter()
    # run_benchmark may write the PRM proxy log beside the main one: the task has one planner, one log
    if res.logs and Path(res.logs[0]) != out / "task.log":
        os.replace(res.logs[0], out / "task.log")
    tmp = out / "result.json.tmp"
    tmp.write_text(json.dumps({"records": res.runs, "config": res.config,
                               "timing": {"setup_s": t1 - t0, "bench_s": t2 - t1}}, default=float))
    os.replace(tmp, out / "result.json")
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)  # nothing after this (nanobind's leak report at exit)
