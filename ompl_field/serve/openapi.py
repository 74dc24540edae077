"""The route service's OpenAPI 3.1 description (served at ``/openapi.json``)."""

from __future__ import annotations

from typing import Any

__all__ = ["openapi"]


def _param(name: str, description: str, required: bool = False, example: str = "",
           schema: Any = None) -> dict[str, Any]:
    p: dict[str, Any] = {"name": name, "in": "query", "required": required, "description": description,
                         "schema": schema or {"type": "string"}}
    if example:
        p["example"] = example
    return p


_ERROR = {"description": "a refused request: the parameter at fault and what is wrong",
          "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}}
_POINT = "LON,LAT in degrees (WGS 84, RFC 7946 order: longitude first)"
_POINTS = "LON,LAT;LON,LAT;... (2 to 12 points)"
_VEHICLE = _param("vehicle", "a vehicle preset's name (GET /vehicles; default medium)", example="medium")


def _get(summary: str, params: list[dict[str, Any]], ok: str, errors: tuple[int, ...]) -> dict[str, Any]:
    responses: dict[str, Any] = {"200": {"description": ok, "content": {"application/json": {}}}}
    for code in errors:
        responses[str(code)] = _ERROR
    return {"get": {"summary": summary, "parameters": params, "responses": responses}}


def openapi() -> dict[str, Any]:
    """The description, as a JSON-ready dict."""
    from .. import __version__

    planning = (400, 413, 414, 422, 503, 504)
    return {
        "openapi": "3.1.0",
        "info": {"title": "ompl-field route service", "version": __version__,
                 "description": "Energy-optimal routes for ground vehicles on one terrain field held in memory. "
                                "Points are lon/lat; energies in joules, lengths and elevations in metres."},
        "paths": {
            "/route": _get("the least-energy route from start to goal (through via points), as ompl-field plan "
                           "plans it: a GeoJSON Feature, its figures and elevation profile in its properties",
                           [_param("start", _POINT, True, "-98.5,32.6"), _param("goal", _POINT, True),
                            _param("via", "points to pass in order, " + _POINTS.replace("2 to 12", "at most 8")),
                            _VEHICLE,
                            _param("planner", "a lattice planner configuration NAME[param=value,...] "
                                              "(GET /planners; default EnergyAStar, refined)"),
                            _param("timeout", "seconds this request may take, at most the server's limit",
                                   schema={"type": "number"})],
                           "a GeoJSON Feature (LineString lon/lat/elevation)", planning),
            "/tour": _get("the least-energy order visiting the points from the first (and back with closed)",
                          [_param("points", _POINTS, True), _VEHICLE,
                           _param("closed", "return to the first point (default false)", schema={"type": "boolean"}),
                           _param("refine", "refine each leg as plan does (default true)",
                                  schema={"type": "boolean"})],
                          "a GeoJSON FeatureCollection, one LineString per leg; order and energy_j in properties",
                          planning),
            "/matrix": _get("the energy (J) of the least-energy lattice leg between every ordered pair of points",
                            [_param("points", _POINTS, True), _VEHICLE],
                            "energy_j[from][to], null where unreachable", planning),
            "/reach": _get("isochrones at energy budgets: the cells reached from the sources (or, with to, from "
                           "which the sources are reached) within each budget, as ompl-field reach computes them",
                           [_param("source", "the sources, LON,LAT;LON,LAT;... (1 to 4 points)", True),
                            _param("budgets", "energy budgets in joules, J,J,... (1 to 8)", True, "2e6,5e6"),
                            _VEHICLE,
                            _param("to", "towards the sources instead of from them (default false)",
                                   schema={"type": "boolean"}),
                            _param("timeout", "seconds this request may take, at most the server's limit",
                                   schema={"type": "number"})],
                           "a GeoJSON FeatureCollection, one MultiPolygon (lon/lat) per budget: level, cells, "
                           "area_m2 in its properties", planning),
            "/vehicles": _get("the vehicle presets and their parameters", [], "the vehicles", ()),
            "/planners": _get("the planners a route may use, with their parameters", [], "the planners", ()),
            "/field": _get("the field: size, cell size, CRS, lon/lat bounds, landcover classes", [], "the field", ()),
            "/health": _get("the server is up; requests running or waiting", [], "status ok", ()),
            "/terrain.png": {"get": {"summary": "hillshade and landcover of the field in Web Mercator (bounds: "
                                                "GET /field image_bounds)",
                                     "responses": {"200": {"description": "PNG",
                                                           "content": {"image/png": {}}}}}},
        },
        "components": {"schemas": {"Error": {
            "type": "object",
            "properties": {"error": {"type": "object", "properties": {
                "status": {"type": "integer"},
                "kind": {"type": "string", "description": "bad_parameter, out_of_bounds, impassable, no_route, "
                                                          "same_point, unknown_vehicle, timeout, busy, too_large, "
                                                          "not_found, method, internal"},
                "parameter": {"type": ["string", "null"], "description": "the query parameter at fault"},
                "message": {"type": "string"}}}}}}},
    }
