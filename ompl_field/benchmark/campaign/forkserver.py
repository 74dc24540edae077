"""The campaign's fork server: one process per campaign worker (a Dask worker, or the
campaign process itself with ``workers = 0``) that imports OMPL, numba and ompl-field
once, compiles the search kernels once, keeps each field it has loaded, and forks one
process per task. A task's process is as separate as a fresh interpreter (its own
memory, OMPL generator and file descriptors; a crash or hang kills only it), without
paying the interpreter start, the imports and the field load again.

Protocol (JSON lines): the client writes ``{"spec": SPEC.json, "out": DIR, "err": FILE,
"gate": BOOL}`` (``gate``: the task waits for its turn before its run, see
:func:`~ompl_field.benchmark.campaign.task.run_task`); the server
answers ``{"pid": PID}`` once the task's process runs, then ``{"exit": CODE}`` when it
ended (``-N``: killed by signal N). The client kills a hung task by its PID.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import traceback
from pathlib import Path
from typing import Any

__all__ = ["serve", "SERVE_FLAG"]

#: The argument that makes ``python -m ompl_field.benchmark.campaign.worker`` a fork server.
SERVE_FLAG = "--serve"


def _die_with_parent() -> None:
    """On Linux, be killed when the parent process ends (``PR_SET_PDEATHSIG``)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)
        except Exception:
            pass


def _warm() -> None:
    """Import what every task needs and compile the search kernels, without starting
    OMPL's random generator (each task seeds it first, after the fork)."""
    import numpy as np

    import ompl.geometric  # noqa: F401
    import ompl.tools  # noqa: F401

    from ...physics import Physics
    from ...terrain import FieldModel
    from ...search import field_search
    from ...vehicles import vehicle
    from .. import run_benchmark  # noqa: F401  (the runner, scoring, registry)

    # a gentle 6 x 6 slope of grass (from arrays: a synthetic field would import scipy)
    rr, cc = np.mgrid[0:6, 0:6]
    f = FieldModel.from_arrays(200.0 + 2.0 * cc + rr, np.full((6, 6), 3), 30.0, "paper", name="warm-up")
    cells = [(int(r), int(c)) for r, c in np.argwhere(f.passable)]
    ph = Physics(f, vehicle("medium"))
    if len(cells) >= 2:
        field_search(ph, cells[0], [cells[-1]], objective="energy")
    # the kernels a sampling planner's validators, objective and scoring call (else each
    # task's process would load them from numba's cache again)
    (x0, y0), (x1, y1) = f.cell_to_world(0, 0), f.cell_to_world(5, 5)
    ph.state_ok(x0, y0, 0.0)
    ph.states_ok(np.array([x0, x1]), np.array([y0, y1]), np.zeros(2))
    ph.pieces(np.array([x0, x1]), np.array([y0, y1]))
    ph.cost(np.array([x0, x1]), np.array([y0, y1]))
    ph.segment(x0, y0, x1, y1)  # a straight motion's motionCost and checkMotion
    ph.rise(x0, y0, x1, y1)  # the objective's cost-to-go bound


def serve() -> None:  # pragma: no cover - runs in the server process (tested through execute_task)
    """The server loop on stdin/stdout; ends when stdin closes."""
    from .task import load_field, run_task

    _die_with_parent()
    reply = os.fdopen(os.dup(1), "w")
    devnull = os.open(os.devnull, os.O_RDWR)
    os.dup2(devnull, 1)  # nothing but the protocol on the reply pipe
    _warm()
    fields: dict[str, Any] = {}
    for line in sys.stdin:
        job = json.loads(line)
        spec = json.loads(Path(job["spec"]).read_text())
        key = json.dumps(spec["field"], sort_keys=True)
        if key not in fields:
            try:
                fields[key] = load_field(spec["field"])
            except Exception:  # the task's process loads it again and reports why it cannot
                fields[key] = None
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            try:
                _die_with_parent()
                os.dup2(devnull, 0)
                os.dup2(os.open(job["err"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600), 2)
                reply.close()
                run_task(spec, Path(job["out"]), fields[key], gated=bool(job.get("gate")))  # leaves with os._exit(0)
            except BaseException:
                traceback.print_exc()
                sys.stderr.flush()
            os._exit(1)
        reply.write(json.dumps({"pid": pid}) + "\n")
        reply.flush()
        _, status = os.waitpid(pid, 0)
        reply.write(json.dumps({"exit": os.waitstatus_to_exitcode(status)}) + "\n")
        reply.flush()
    sys.stdout.flush()
    os._exit(0)
