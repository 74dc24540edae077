"""One campaign task in a process of its own.

:func:`execute_task` (what a Dask worker, or the serial loop, calls) hands the task to
an idle fork server of this process (:mod:`~ompl_field.benchmark.campaign.forkserver`,
``python -m ompl_field.benchmark.campaign.worker --serve``; started ahead by
:func:`start_server`, else on the task), which forks a process for it from an interpreter
that has imported everything and loaded the field already. That process seeds OMPL's
generator before anything creates it (:func:`ompl_field.benchmark.seed_ompl`), builds the
problem, runs one :func:`ompl_field.benchmark.run_benchmark` (``runs=1``) into a
temporary log and database (the wheel's ``ompl.tools.readBenchmarkLog``, in process) and
writes its records. With a ``gate`` (a campaign with ``workers = 0``: two servers, two
tasks at a time) the task's process waits before its run until the previous task's
planner has returned, so one planner runs at a time while a task's setup and its end
overlap its neighbours' runs. A crashed process, or one still running ``time_limit +
timeout_margin`` seconds after planning began (time numba spends compiling a kernel on a
first run restarts that clock; a gated task's clock starts at its turn) or
``setup_timeout`` seconds before it began (not counting a gated task's wait for its
turn), is killed and the task is returned as failed with the reason; nothing of it
reaches the next task. On Linux the
server dies with its parent and the task's process with the server
(``PR_SET_PDEATHSIG``): a killed Dask worker takes its runs in flight with it.
"""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Optional

from .forkserver import SERVE_FLAG
from .task import load_field, run_task

__all__ = ["execute_task", "load_field", "main", "run_task", "sweep_leftovers", "task_dir_prefix", "TASK_DIR_PREFIX",
           "close_server", "start_server"]

_POLL_S = 0.02
_GATE_POLL_S = 0.002  # while a task waits for its turn, or holds it: its start and its end are the next one's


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


class _Server:
    """One fork server of this process and what it holds (it runs one task at a time)."""

    def __init__(self) -> None:
        import contextlib

        from ...outputs import registered_child

        self.stack = contextlib.ExitStack()
        # registered for the interrupt cleanup as long as it runs (its task processes die with it)
        self.proc: subprocess.Popen[str] = self.stack.enter_context(registered_child(
            [sys.executable, "-m", "ompl_field.benchmark.campaign.worker", SERVE_FLAG], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
            preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None,
            start_new_session=not sys.platform.startswith("linux")))
        self.used = False  # a task was sent to it

    def alive(self) -> bool:
        return self.proc.poll() is None

    def close(self) -> None:
        proc = self.proc
        if not self.used:  # started ahead and never given a task: nothing of it to wait for
            proc.kill()
        for f in (proc.stdin, proc.stdout):
            try:
                if f is not None:
                    f.close()
            except OSError:
                pass
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        self.stack.close()


class _Pool:
    """This process's fork servers: a task takes an idle one (or starts one), and gives it
    back when it ended; tasks in several threads of one process each have their own."""

    lock = threading.Lock()
    idle: list[_Server] = []
    everyone: list[_Server] = []


def _take() -> _Server:
    with _Pool.lock:
        while _Pool.idle:
            srv = _Pool.idle.pop(0)
            if srv.alive():
                return srv
            _drop(srv)
        srv = _Server()
        _Pool.everyone.append(srv)
        return srv


def _give_back(srv: _Server) -> None:
    with _Pool.lock:
        if srv in _Pool.everyone:
            if srv.alive():
                _Pool.idle.append(srv)
            else:
                _drop(srv)


def _drop(srv: _Server) -> None:
    """(with the pool's lock) forget ``srv`` and end it."""
    if srv in _Pool.everyone:
        _Pool.everyone.remove(srv)
    if srv in _Pool.idle:
        _Pool.idle.remove(srv)
    srv.close()


def start_server(count: int = 1) -> None:
    """Have at least ``count`` fork servers in this process, starting the missing ones now
    without waiting for them: they import and warm up while the caller prepares (the
    first tasks then find them ready, or nearly)."""
    with _Pool.lock:
        for _ in range(count - len(_Pool.everyone)):
            srv = _Server()
            _Pool.everyone.append(srv)
            _Pool.idle.append(srv)


def close_server() -> None:
    """End this process's fork servers (the next task starts a new one); a task still
    running in one dies with it."""
    with _Pool.lock:
        for srv in list(_Pool.everyone):
            if srv not in _Pool.idle:  # busy: its task would only hold up the end
                srv.proc.kill()
            _drop(srv)


def _read(proc: subprocess.Popen[str], timeout: float) -> Optional[dict]:
    """The server's next reply within ``timeout`` s, None when there is none yet; EOFError
    when the server is gone."""
    assert proc.stdout is not None
    ready, _, _ = select.select([proc.stdout], [], [], timeout)
    if not ready:
        return None
    line = proc.stdout.readline()
    if not line:
        raise EOFError
    return dict(json.loads(line))


def execute_task(spec: dict, tmp_root: Optional[str] = None, gate: Optional[threading.Semaphore] = None) -> dict:
    """Run the task ``spec`` (from :meth:`CampaignConfig.tasks`) in a process of its own,
    forked by one of this process's fork servers, its files in a temporary folder (in
    ``tmp_root`` when that folder exists: the campaign's, which an interrupted campaign
    removes; else in the temporary folder).

    ``gate``: a semaphore shared by tasks in other threads; the task's process sets up
    and then waits before its run until it holds the gate, which it gives back as soon as
    its planner returned (its scoring, log and database then overlap the next task's
    run, while only one planner runs at a time).

    Returns ``{"key", "status": "done" | "failed", "reason", "records", "log", "db"
    (bytes of the task's SQLite database), "wall_s", "host", "timing"}``."""
    from ...outputs import registered_directory

    t0 = time.perf_counter()
    out = dict(key=spec["key"], seed=spec["seed"], status="failed", reason="", records=[], log="", db=b"",
               host=socket.gethostname(), timing={})
    parent = tmp_root if tmp_root is not None and os.path.isdir(tmp_root) else None
    with registered_directory(task_dir_prefix(), parent) as tmp:
        (tmp / "spec.json").write_text(json.dumps(spec))
        srv = _take()
        try:
            code, reason = _run_in_server(srv, spec, tmp, gate)
        finally:
            _give_back(srv)
        res_path = tmp / "result.json"
        if not reason and code == 0 and res_path.exists():
            res = json.loads(res_path.read_text())
            out.update(status="done", records=res["records"], timing=res["timing"],
                       log=(tmp / "task.log").read_text() if (tmp / "task.log").exists() else "",
                       db=(tmp / "task.db").read_bytes())
        elif not reason:
            err = tmp / "stderr.txt"
            tail = [ln for ln in (err.read_text(errors="replace").splitlines() if err.exists() else [])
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


def _run_in_server(srv: _Server, spec: dict, tmp: Path,
                   gate: Optional[threading.Semaphore] = None) -> tuple[Optional[int], str]:
    """Run the task through the fork server ``srv`` and watch it; (exit code, reason it was killed)."""
    proc = srv.proc
    started = time.perf_counter()
    pid: Optional[int] = None
    planning = None
    reason = ""
    holding = False  # the gate, from the task's go until its planner returned
    go = gate is None
    try:
        assert proc.stdin is not None
        srv.used = True
        proc.stdin.write(json.dumps({"spec": str(tmp / "spec.json"), "out": str(tmp),
                                     "err": str(tmp / "stderr.txt"), "gate": gate is not None}) + "\n")
        proc.stdin.flush()
        while True:
            msg = _read(proc, _GATE_POLL_S if holding or not go else _POLL_S)
            if msg is not None and "pid" in msg:
                pid = int(msg["pid"])
            elif msg is not None and "exit" in msg:
                return (None if reason else int(msg["exit"])), reason
            now = time.perf_counter()
            if reason:
                continue  # killed: wait for the server to reap it
            if not go and (tmp / "ready").exists():
                assert gate is not None
                if gate.acquire(blocking=False):  # the previous run's planner has returned
                    holding = go = True
                    (tmp / "go").touch()
                    planning = now = time.perf_counter()
                else:
                    started = now  # set up and waiting for its turn: not hung
            if holding and (tmp / "planned").exists():
                assert gate is not None
                gate.release()
                holding = False
            if go and planning is None and (tmp / "planning").exists():
                planning = now
            if planning is not None and (tmp / "compiling").exists():
                planning = now  # numba compiling a kernel on a first run: not planning, not hung
            if planning is not None and now - planning > spec["time_limit"] + spec["timeout_margin"]:
                reason = (f"hung: still running {now - planning:.1f} s after planning began "
                          f"(time limit {spec['time_limit']:g} s + margin {spec['timeout_margin']:g} s); killed")
            elif planning is None and now - started > spec["setup_timeout"]:
                reason = f"hung: no planning after {now - started:.0f} s of setup; killed"
            if reason:
                if pid is None:  # the server itself does not answer
                    proc.kill()
                else:
                    try:
                        os.kill(pid, signal.SIGKILL)
                    except ProcessLookupError:
                        pass
    except (EOFError, BrokenPipeError, OSError, ValueError):
        # the server is gone (killed with its task, or it crashed): the task crashed with it
        proc.wait()
        return (None if reason else proc.returncode), reason
    finally:
        if holding:
            assert gate is not None
            gate.release()


def main(argv: Optional[list] = None) -> None:
    """``python -m ompl_field.benchmark.campaign.worker --serve``: the fork server;
    ``... worker SPEC.json OUTDIR``: one task in this process."""
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == SERVE_FLAG:
        from .forkserver import serve

        serve()
        return
    run_task(json.loads(Path(argv[0]).read_text()), Path(argv[1]))


if __name__ == "__main__":
    main()
