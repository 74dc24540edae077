"""The route service's HTTP application (Starlette, ASGI): the JSON API, the web page and
its files, the OpenAPI description.

Concurrency: each /route runs on a pool of ``workers`` threads (the compiled search
releases the GIL) or forked processes (``processes``: the Python parts of a route run in
parallel too; if one dies, the pool goes on in threads), /tour, /matrix and /reach on a pool of their own (one thread: a
tour's and a matrix's searches cannot be stopped part way, and a reach's sweeps over the
field are large, so they never hold up the routes; a reach's sweep stops at its deadline). A request
waits for a worker and plans within its time limit: one that has not started by then
is answered 503 (busy), one that runs out of it 504 (the route's planner stops at the
limit itself; a tour's or matrix's search finishes in the background and its result
is dropped). At most ``queue`` requests wait at once; past that 503 at once.

Limits: GET only (and HEAD), a query of at most :data:`MAX_QUERY_BYTES`, no request
body; every error is a JSON body naming the parameter (:class:`RequestError`), and an
unexpected one is a 500 with the exception's type, logged with its traceback.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import threading
import time
from concurrent.futures import BrokenExecutor, Executor, Future, ThreadPoolExecutor
from importlib import resources
from typing import Any, AsyncIterator, Callable, Optional, Sequence
from urllib.parse import parse_qsl

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import JSONResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from ..export import to_jsonable
from .openapi import openapi
from .params import RequestError
from .service import RouteService
from .terrain_image import class_legend, terrain_png

__all__ = ["create_app", "MAX_QUERY_BYTES", "MAX_BODY_BYTES"]

log = logging.getLogger("ompl_field")

#: Longest query string taken (12 points of LON,LAT with 15 digits each fit in 500 bytes).
MAX_QUERY_BYTES = 4096
#: Largest request body taken: the API is GET only.
MAX_BODY_BYTES = 0


def _json(obj: Any, status: int = 200) -> JSONResponse:
    return JSONResponse(to_jsonable(obj), status_code=status)


def _error(exc: RequestError) -> JSONResponse:
    return JSONResponse(exc.body(), status_code=exc.status)


class _Pool:
    """A pool of workers (threads, or ``executor``'s processes) with a bounded queue and
    the request's time limit. When a worker process dies (a crash, the kernel's OOM
    killer), the process pool is broken for good: the request it was planning is
    answered 500, and from then on the pool plans in ``workers`` threads, logged once,
    so the server goes on answering."""

    def __init__(self, workers: int, queue: int, name: str, executor: Optional[Executor] = None) -> None:
        self.executor = executor or ThreadPoolExecutor(workers, thread_name_prefix=f"ompl-field-{name}")
        self.processes = executor is not None
        self.workers, self.queue, self.name = workers, queue, name
        self.pending = 0
        self.lock = threading.Lock()

    def _submit(self, fn: Callable[[], Any]) -> Future:
        try:
            return self.executor.submit(fn)
        except BrokenExecutor:  # a worker died while idle: the pool noticed before this request
            self._to_threads()
            return self.executor.submit(fn)

    def _to_threads(self) -> None:
        with self.lock:
            if not self.processes:
                return
            broken, self.processes = self.executor, False
            self.executor = ThreadPoolExecutor(self.workers, thread_name_prefix=f"ompl-field-{self.name}")
        broken.shutdown(wait=False, cancel_futures=True)
        log.warning("a %s worker process died; %s requests are planned in %d threads from now on",
                    self.name, self.name, self.workers)

    async def run(self, fn: Callable[[], Any], timeout: float) -> Any:
        with self.lock:
            if self.pending >= self.workers + self.queue:
                raise RequestError(503, None, f"the server is busy: {self.pending} {self.name} requests are "
                                              f"running or waiting; try again shortly", "busy")
            self.pending += 1
        try:
            fut = self._submit(fn)
        except BaseException:
            self._done(None)
            raise
        fut.add_done_callback(self._done)
        try:
            return await asyncio.wait_for(asyncio.shield(asyncio.wrap_future(fut)), timeout)
        except asyncio.TimeoutError:
            if fut.cancel():  # it had not started: no worker was free in time
                raise RequestError(503, None, f"the server is busy: no worker was free within the request's time "
                                              f"limit of {timeout:g} s", "busy") from None
            raise RequestError(504, None, f"the request ran out of its time limit of {timeout:g} s",
                               "timeout") from None
        except BrokenExecutor:
            self._to_threads()
            raise RequestError(500, None, "the worker process planning this request died; the server plans in "
                                          "threads from now on: ask again", "worker_died") from None

    def _done(self, fut: Optional[Future]) -> None:
        with self.lock:
            self.pending -= 1

    def shutdown(self) -> None:
        self.executor.shutdown(wait=False, cancel_futures=True)


def create_app(service: RouteService, workers: int = 2, queue: int = 64, processes: bool = False,
               close_in_workers: Sequence[int] = ()) -> Starlette:
    """The ASGI application serving ``service``: ``workers`` threads (with ``processes``,
    worker processes forked now: :mod:`ompl_field.serve.workers`, which close the file
    descriptors ``close_in_workers``, e.g. the listening socket) plan routes at once,
    ``queue`` more requests may wait for them."""
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    route_fn: Callable[..., Any] = service.route
    if processes:
        from .workers import process_pool, route_in_worker

        routes_pool = _Pool(workers, queue, "route", process_pool(service, workers, close_in_workers))
        route_fn = route_in_worker
    else:
        routes_pool = _Pool(workers, queue, "route")
    batch_pool = _Pool(1, max(1, queue // 8), "tour and matrix")
    image: dict[str, Any] = {}
    image_lock = threading.Lock()

    def terrain() -> tuple[bytes, list]:
        with image_lock:  # drawn once, on first use
            if "png" not in image:
                image["png"], image["bounds"] = terrain_png(service.field)
            return image["png"], image["bounds"]

    def query_of(request: Request) -> dict[str, str]:
        raw = request.scope.get("query_string", b"")
        if len(raw) > MAX_QUERY_BYTES:
            raise RequestError(414, None, f"the query is {len(raw)} bytes; at most {MAX_QUERY_BYTES} are taken",
                               "too_large")
        pairs = parse_qsl(raw.decode("latin-1"), keep_blank_values=True)
        out: dict[str, str] = {}
        for k, v in pairs:
            if k in out:
                raise RequestError(400, k, f"{k} is given twice", "bad_parameter")
            out[k] = v
        return out

    def endpoint(method: Callable[..., Any], pool: Optional[_Pool], timed: bool = False) -> Callable[..., Any]:
        """``timed``: ``method`` takes the request's deadline (from its arrival: the time
        it waited for a worker counts)."""
        async def handle(request: Request) -> Response:
            try:
                q = query_of(request)
                if pool is None:
                    return _json(method(q))
                limit = service.time_limit
                if "timeout" in q:  # the route's own (shorter) limit; checked again by the service
                    from .params import read_timeout

                    limit = read_timeout(q["timeout"], "timeout", service.time_limit)
                call = (functools.partial(method, q, time.monotonic() + limit) if timed
                        else functools.partial(method, q))
                return _json(await pool.run(call, limit))
            except RequestError as exc:
                return _error(exc)
            except Exception as exc:  # never the server's end: one JSON 500, the traceback logged
                log.exception("%s %s failed", request.method, request.url.path)
                return _json({"error": {"status": 500, "kind": "internal", "parameter": None,
                                        "message": f"internal error: {type(exc).__name__}: {exc}"}}, 500)
        return handle

    async def terrain_png_endpoint(request: Request) -> Response:
        png, _ = await asyncio.get_running_loop().run_in_executor(batch_pool.executor, terrain)
        return Response(png, media_type="image/png", headers={"Cache-Control": "max-age=3600"})

    def field_json(_q: dict[str, str]) -> dict[str, Any]:
        _, bounds = terrain()
        return {**service.field_info(), "image_bounds": bounds, "classes": class_legend(service.field),
                "default_vehicle": service.default_vehicle, "vehicles": list(service.vehicles)}

    def health(_q: dict[str, str]) -> dict[str, Any]:
        return {"status": "ok", "field": service.field.name, "workers": workers,
                "processes": routes_pool.processes,
                "running_or_waiting": {"route": routes_pool.pending, "tour_matrix": batch_pool.pending}}

    async def page(request: Request) -> Response:
        html = resources.files("ompl_field.serve").joinpath("static/index.html").read_bytes()
        return Response(html, media_type="text/html; charset=utf-8")

    async def openapi_endpoint(request: Request) -> Response:
        return _json(openapi())

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        yield
        routes_pool.shutdown()
        batch_pool.shutdown()

    static = StaticFiles(packages=[("ompl_field.serve", "static")])
    app = Starlette(routes=[
        Route("/", page, methods=["GET"]),
        Route("/route", endpoint(route_fn, routes_pool, timed=True), methods=["GET"]),
        Route("/tour", endpoint(service.tour, batch_pool), methods=["GET"]),
        Route("/matrix", endpoint(service.matrix, batch_pool), methods=["GET"]),
        Route("/reach", endpoint(service.reach, batch_pool, timed=True), methods=["GET"]),
        Route("/vehicles", endpoint(lambda q: service.vehicles_info(), None), methods=["GET"]),
        Route("/planners", endpoint(lambda q: service.planners_info(), None), methods=["GET"]),
        Route("/health", endpoint(health, None), methods=["GET"]),
        Route("/field", endpoint(field_json, None), methods=["GET"]),
        Route("/terrain.png", terrain_png_endpoint, methods=["GET"]),
        Route("/openapi.json", openapi_endpoint, methods=["GET"]),
        Mount("/static", app=static, name="static"),
    ], exception_handlers={404: _not_found, 405: _not_allowed}, lifespan=lifespan)
    app.state.service = service
    return _Limits(app)  # type: ignore[return-value]


async def _not_found(request: Request, exc: Exception) -> Response:
    return JSONResponse(RequestError(404, None, f"no such endpoint {request.url.path!r}; see /openapi.json",
                                     "not_found").body(), status_code=404)


async def _not_allowed(request: Request, exc: Exception) -> Response:
    return JSONResponse(RequestError(405, None, f"{request.method} is not allowed on {request.url.path}: "
                                                "the API is GET only", "method").body(), status_code=405)


class _Limits:
    """ASGI middleware: a request with a body (a ``Content-Length`` over
    :data:`MAX_BODY_BYTES`, or chunked) is answered 413 before it reaches the app."""

    def __init__(self, app: Starlette) -> None:
        self.app = app
        self.state = app.state

    async def __call__(self, scope: dict, receive: Callable[..., Any], send: Callable[..., Any]) -> None:
        if scope["type"] == "http":
            headers = dict(scope.get("headers") or [])
            length = headers.get(b"content-length", b"0")
            chunked = b"chunked" in headers.get(b"transfer-encoding", b"")
            if chunked or not length.isdigit() or int(length) > MAX_BODY_BYTES:
                body = RequestError(413, None, f"a request body is not taken (at most {MAX_BODY_BYTES} bytes): the "
                                               "API is GET only", "too_large").body()
                await JSONResponse(body, status_code=413)(scope, receive, send)
                return
        await self.app(scope, receive, send)
