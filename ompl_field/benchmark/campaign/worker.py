"""One campaign task in a fresh process.

:func:`execute_task` (what a Dask worker, or the serial loop, calls) starts
``python -m ompl_field.benchmark.campaign.worker SPEC OUTDIR``, a new interpreter that seeds OMPL's
generator before anything creates it (:func:`ompl_field.benchmark.seed_ompl`), builds the
problem, runs one :func:`ompl_field.benchmark.run_benchmark` (``runs=1``) into a
temporary log and database (the wheel's ``ompl_benchmark_statistics``) and writes its
records. A crashed process, or one still running ``time_limit + timeout_margin`` seconds
after planning began (or ``setup_timeout`` seconds before it began), is killed and the
task is returned as failed with the reason; nothing of it reaches the next task. On
Linux the child dies with its parent (``PR_SET_PDEATHSIG``): a killed Dask worker takes
its runs in flight with it.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Optional

__all__ = ["execute_task", "load_field", "main", "sweep_leftovers", "task_dir_prefix", "TASK_DIR_PREFIX"]

_POLL_S = 0.02


def load_field(fspec: dict) -> Any:
    """The field of a task's ``field`` spec (demo, or a DEM/landcover GeoTIFF pair)."""
    from ... import datasets
    from ...terrain import FieldModel

    cs = fspec.get("cell_size")
    if fspec.get("demo"):
        return datasets.demo_field(90.0 if cs is None else float(cs))
    return FieldModel.from_files(fspec["dem"], fspec["landcover"], friction=fspec.get("friction", "paper"),
                                 cell_size=None if cs is None else float(cs))


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except Exception:
        pass
    os.setsid()  # a terminal's Ctrl-C goes to the campaign process, which ends this one


#: The prefix of a task's temporary folder; the process that made it follows (its PID), so
#: that a later campaign can tell the folders of processes that are gone (:func:`sweep_leftovers`).
TASK_DIR_PREFIX = "ompl-field-task-"


def task_dir_prefix() -> str:
    return f"{TASK_DIR_PREFIX}{os.getpid()}-"


def sweep_leftovers(parent: Optional[str] = None) -> int:
    """Remove the task folders in ``parent`` (default the temporary folder) that this user's
    processes left when they were killed: only ``ompl-field-task-<pid>-*`` folders of a
    process that no longer runs. Returns how many were removed."""
    import re
    import shutil

    parent = parent or tempfile.gettempdir()
    pat = re.compile(re.escape(TASK_DIR_PREFIX) + r"(\d+)-")
    n = 0
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return 0
    for e in entries:
        m = pat.match(e.name)
        if m is None or not e.is_dir(follow_symlinks=False):
            continue
        try:
            if e.stat(follow_symlinks=False).st_uid != os.getuid():
                continue
            os.kill(int(m.group(1)), 0)
            continue  # its process still runs
        except ProcessLookupError:
            pass
        except (OSError, OverflowError):
            continue  # another user's process (EPERM), or not a PID
        shutil.rmtree(e.path, ignore_errors=True)
        n += 1
    return n


def execute_task(spec: dict, tmp_root: Optional[str] = None) -> dict:
    """Run the task ``spec`` (from :meth:`CampaignConfig.tasks`) in a fresh process, its
    files in a temporary folder (in ``tmp_root`` when that folder exists: the campaign's,
    which an interrupted campaign removes; else in the temporary folder).

    Returns ``{"key", "status": "done" | "failed", "reason", "records", "log", "db"
    (bytes of the task's SQLite database), "wall_s", "host", "timing"}``."""
    from ...outputs import registered_child, registered_directory

    t0 = time.perf_counter()
    out = dict(key=spec["key"], seed=spec["seed"], status="failed", reason="", records=[], log="", db=b"",
               host=socket.gethostname(), timing={})
    parent = tmp_root if tmp_root is not None and os.path.isdir(tmp_root) else None
    with registered_directory(task_dir_prefix(), parent) as tmp:
        (tmp / "spec.json").write_text(json.dumps(spec))
        with open(tmp / "stderr.txt", "wb") as err, registered_child(
                [sys.executable, "-m", "ompl_field.benchmark.campaign.worker", str(tmp / "spec.json"), str(tmp)],
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err,
                preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None,
                start_new_session=not sys.platform.startswith("linux")) as proc:
            started = time.perf_counter()
            planning = None
            reason = ""
            try:
                while proc.poll() is None:
                    now = time.perf_counter()
                    if planning is None and (tmp / "planning").exists():
                        planning = now
                    if planning is not None and now - planning > spec["time_limit"] + spec["timeout_margin"]:
                        reason = (f"hung: still running {now - planning:.1f} s after planning began "
                                  f"(time limit {spec['time_limit']:g} s + margin {spec['timeout_margin']:g} s); "
                                  "killed")
                    elif planning is None and now - started > spec["setup_timeout"]:
                        reason = f"hung: no planning after {now - started:.0f} s of setup; killed"
                    if reason:
                        proc.kill()
                        break
                    time.sleep(_POLL_S)
            finally:
                if proc.poll() is None:
                    proc.kill()
                proc.wait()
        code = proc.returncode
        res_path = tmp / "result.json"
        if not reason and code == 0 and res_path.exists():
            res = json.loads(res_path.read_text())
            out.update(status="done", records=res["records"], timing=res["timing"],
                       log=(tmp / "task.log").read_text() if (tmp / "task.log").exists() else "",
                       db=(tmp / "task.db").read_bytes())
        elif not reason:
            tail = [ln for ln in (tmp / "stderr.txt").read_text(errors="replace").splitlines()
                    if ln.strip() and "leaked" not in ln and not ln.startswith((" - ", "nanobind", "See https"))]
            if code is not None and code < 0:
                try:
                    sig = signal.Signals(-code).name
                except ValueError:
                    sig = str(-code)
                reason = f"crashed: killed by {sig}"
            else:
                reason = f"crashed: exit code {code}"
            if tail:
                reason += f": {tail[-1][:300]}"
        out["reason"] = reason
    out["wall_s"] = time.perf_counter() - t0
    return out


def main(argv: Optional[list] = None) -> None:
    """The child: ``python -m ompl_field.benchmark.campaign.worker SPEC.json OUTDIR``."""
    argv = sys.argv[1:] if argv is None else argv
    t0 = time.perf_counter()
    spec = json.loads(Path(argv[0]).read_text())
    out = Path(argv[1])
    from .. import run_benchmark, seed_ompl

    seed_ompl(int(spec["seed"]))  # first: before anything creates OMPL's generator
    import ompl.util as ou

    ou.setLogLevel(ou.LogLevel.LOG_ERROR)
    from ...problem import make_setup

    field = load_field(spec["field"])
    ss = make_setup(field, spec["vehicle"], spec["start"], spec["goal"], objective=spec["objective"],
                    space=spec["space"])
    t1 = time.perf_counter()
    (out / "planning").touch()
    res = run_benchmark(ss, [spec["planner"]], time_limit=spec["time_limit"], runs=1, seed=int(spec["seed"]),
                        log=out / "task.log", db=out / "task.db", name=spec["key"].replace(" ", "_"))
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


if __name__ == "__main__":
    main()
