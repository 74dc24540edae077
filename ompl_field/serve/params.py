"""The route service's request parameters: query strings read into checked values, each
error a :class:`RequestError` naming the parameter and what is wrong with it.

Points are RFC 7946 longitude, latitude (degrees, WGS 84), ``LON,LAT``; lists of points
are separated by ``;``. No parameter names a file: vehicles are the presets'
names only (:data:`ompl_field.VEHICLES`), planners the lattice planners' configurations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Optional

__all__ = ["RequestError", "MAX_POINTS", "MAX_VIA", "MAX_SOURCES", "MAX_LEVELS", "read_point", "read_points",
           "read_vehicle", "read_bool", "read_timeout", "read_levels", "check_known"]

#: Most points a /tour or /matrix request takes: each is one search over the field.
MAX_POINTS = 12
#: Most via points a /route request takes (each adds one leg).
MAX_VIA = 8
#: Most sources a /reach request takes (each is one sweep of the search over the field).
MAX_SOURCES = 4
#: Most budgets a /reach request takes (one isochrone each).
MAX_LEVELS = 8


@dataclass
class RequestError(Exception):
    """A request the service refuses: HTTP ``status``, the ``parameter`` at fault (None:
    the request as a whole), ``message`` saying what is wrong, ``kind`` a stable word
    for programs (``bad_parameter``, ``out_of_bounds``, ``impassable``, ``no_route``,
    ``unknown_vehicle``, ``timeout``, ``busy``, ...)."""

    status: int
    parameter: Optional[str]
    message: str
    kind: str = "bad_parameter"

    def __str__(self) -> str:
        return self.message

    def __reduce__(self) -> tuple[Any, ...]:  # handed back from a worker process
        return (RequestError, (self.status, self.parameter, self.message, self.kind))

    def body(self) -> dict[str, Any]:
        """The JSON body of the error response."""
        return {"error": {"status": self.status, "kind": self.kind, "parameter": self.parameter,
                          "message": self.message}}


def check_known(query: Mapping[str, str], allowed: tuple[str, ...]) -> None:
    """RequestError for a parameter the endpoint does not take (a typo must not pass unseen)."""
    for key in query:
        if key not in allowed:
            raise RequestError(400, key, f"unknown parameter {key!r}; this endpoint takes "
                                         f"{', '.join(allowed)}")


def _number(text: str, name: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise RequestError(400, name, f"{name}: {what} {text.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise RequestError(400, name, f"{name}: {what} must be finite, got {text.strip()!r}")
    return v


def read_point(text: Optional[str], name: str) -> tuple[float, float]:
    """``LON,LAT`` as two finite numbers in range."""
    if text is None or not text.strip():
        raise RequestError(400, name, f"{name} is required: LON,LAT (degrees, WGS 84)")
    parts = text.split(",")
    if len(parts) != 2:
        raise RequestError(400, name, f"{name} must be LON,LAT (two numbers), got {text[:60]!r}")
    lon, lat = _number(parts[0], name, "longitude"), _number(parts[1], name, "latitude")
    if not -180.0 <= lon <= 180.0:
        raise RequestError(400, name, f"{name}: longitude {lon:g} is not in [-180, 180]")
    if not -90.0 <= lat <= 90.0:
        raise RequestError(400, name, f"{name}: latitude {lat:g} is not in [-90, 90] (LON,LAT: longitude first)")
    return lon, lat


def read_points(text: Optional[str], name: str, least: int, most: int) -> list[tuple[float, float]]:
    """``LON,LAT;LON,LAT;...``: between ``least`` and ``most`` points."""
    if text is None or not text.strip():
        if least == 0:
            return []
        raise RequestError(400, name, f"{name} is required: LON,LAT;LON,LAT;... (at least {least} points)")
    items = [t for t in text.split(";") if t.strip()]
    if len(items) > most:
        raise RequestError(400, name, f"{name}: {len(items)} points, at most {most} are taken")
    if len(items) < least:
        raise RequestError(400, name, f"{name}: {len(items)} point{'s' if len(items) != 1 else ''}, "
                                      f"at least {least} are needed")
    return [read_point(t, f"{name}[{i}]") for i, t in enumerate(items)]


def read_levels(text: Optional[str], name: str, most: int) -> list[float]:
    """``J,J,...``: between 1 and ``most`` positive finite numbers, sorted."""
    if text is None or not text.strip():
        raise RequestError(400, name, f"{name} is required: J[,J...] (energy budgets in joules, at most {most})")
    items = [t for t in text.split(",") if t.strip()]
    if not items:
        raise RequestError(400, name, f"{name} needs at least one budget, J[,J...]")
    if len(items) > most:
        raise RequestError(400, name, f"{name}: {len(items)} budgets, at most {most} are taken")
    out = [_number(t, name, "budget") for t in items]
    for v in out:
        if not v > 0:
            raise RequestError(400, name, f"{name}: a budget must be a positive number of joules, got {v:g}")
    return sorted(out)


def read_vehicle(text: Optional[str], name: str, known: Mapping[str, Any], default: str) -> Any:
    """A vehicle preset by name (never a file)."""
    key = default if text is None or not text.strip() else text.strip()
    got = known.get(key) or known.get(key.lower())
    if got is None:
        raise RequestError(400, name, f"unknown vehicle {key[:40]!r}; choose one of {', '.join(known)}",
                           "unknown_vehicle")
    return got


def read_bool(text: Optional[str], name: str, default: bool) -> bool:
    if text is None or not text.strip():
        return default
    v = text.strip().lower()
    if v in ("1", "true", "yes", "on"):
        return True
    if v in ("0", "false", "no", "off"):
        return False
    raise RequestError(400, name, f"{name} must be true or false, got {text[:20]!r}")


def read_timeout(text: Optional[str], name: str, most: float) -> float:
    """Seconds a request may take: at most the server's limit ``most`` (its default)."""
    if text is None or not text.strip():
        return most
    v = _number(text, name, "seconds")
    if not 0.0 < v <= most:
        raise RequestError(400, name, f"{name} must be in (0, {most:g}] seconds (the server's limit), got {v:g}")
    return v
