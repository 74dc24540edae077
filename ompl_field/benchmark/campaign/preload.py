"""Dask preload of a campaign's local workers: each worker starts its fork server as the
worker process starts (``LocalCluster(preload=[this module])``), so the server's imports
overlap the worker's own start and its registration with the scheduler."""

from __future__ import annotations

from typing import Any

__all__ = ["dask_setup"]


def dask_setup(worker: Any) -> None:  # pragma: no cover - runs in a Dask worker process
    from .worker import start_server

    start_server()
