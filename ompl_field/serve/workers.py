"""Worker processes for the route service (``ompl-field serve --processes``): forked
from the server's process once its field is loaded, so that each shares the field's
arrays (copy-on-write) and plans with its own interpreter, its own GIL: the parts of a
route that run in Python (the OMPL setup, the refinement, the figures) then run on
every core at once, where threads take turns."""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Mapping, Optional

from .service import RouteService

__all__ = ["process_pool", "route_in_worker"]

#: the service the forked workers plan with (set before they are forked)
_SERVICE: Optional[RouteService] = None


def _pid(_: int) -> int:
    return os.getpid()


def process_pool(service: RouteService, workers: int) -> ProcessPoolExecutor:
    """``workers`` processes forked now (before the server starts its threads), each
    holding ``service``."""
    global _SERVICE
    _SERVICE = service
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"))
    list(pool.map(_pid, range(workers)))  # a fork pool starts all its workers on its first task
    return pool


def route_in_worker(query: Mapping[str, str], deadline: Optional[float] = None) -> dict[str, Any]:
    """``/route`` in a worker process (``deadline``: :func:`time.monotonic`, the same clock
    in every process of the machine)."""
    assert _SERVICE is not None, "process_pool() sets the service before the workers are forked"
    return _SERVICE.route(dict(query), deadline)
