"""Worker processes for the route service (``ompl-field serve --processes``): forked
from the server's process once its field is loaded, so that each shares the field's
arrays (copy-on-write) and plans with its own interpreter, its own GIL: the parts of a
route that run in Python (the OMPL setup, the refinement, the figures) then run on
every core at once, where threads take turns."""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Mapping, Optional, Sequence

from .service import RouteService

__all__ = ["process_pool", "route_in_worker"]

#: the service the forked workers plan with (set before they are forked)
_SERVICE: Optional[RouteService] = None


def _pid(_: int) -> int:
    return os.getpid()


def _start_worker(close: Sequence[int]) -> None:
    """In each worker, once forked: die with the server (Linux ``PR_SET_PDEATHSIG``; a
    killed server leaves no worker holding the field), and close the server's
    descriptors ``close`` (the listening socket: the port is free once the server ends)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)
        except (OSError, AttributeError):
            pass
    for fd in close:
        try:
            os.close(fd)
        except OSError:
            pass


def process_pool(service: RouteService, workers: int, close: Sequence[int] = ()) -> ProcessPoolExecutor:
    """``workers`` processes forked now (before the server starts its threads), each
    holding ``service`` and closing the descriptors ``close``."""
    global _SERVICE
    _SERVICE = service
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                               initializer=_start_worker, initargs=(tuple(close),))
    list(pool.map(_pid, range(workers)))  # a fork pool starts all its workers on its first task
    return pool


def route_in_worker(query: Mapping[str, str], deadline: Optional[float] = None) -> dict[str, Any]:
    """``/route`` in a worker process (``deadline``: :func:`time.monotonic`, the same clock
    in every process of the machine)."""
    assert _SERVICE is not None, "process_pool() sets the service before the workers are forked"
    return _SERVICE.route(dict(query), deadline)
