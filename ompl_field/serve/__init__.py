"""The route service: ``ompl-field serve``, an HTTP API (JSON, lon/lat) and a web map over
one field held in memory.

Needs the ``serve`` extra (``pip install "ompl-field[serve]"``: Starlette and uvicorn);
nothing else in the package imports this subpackage. :class:`RouteService` is the work
without HTTP; :func:`ompl_field.serve.app.create_app` the ASGI application around it.
"""

from __future__ import annotations

from .params import RequestError
from .service import RouteService

__all__ = ["RouteService", "RequestError"]
