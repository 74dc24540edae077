"""Route outputs: RFC 7946 GeoJSON (lon/lat, elevation as Z), CSV of states, GPX 1.1,
PNG map (:mod:`ompl_field.maps`) and elevation profile (:mod:`ompl_field.profile`).

Every file is written to a temporary file beside its destination and renamed into
place, so an interrupted run never leaves a half-written output; the files of one route
set are replaced together or not at all (``output_set``).
"""

from __future__ import annotations

import csv
import math
import json
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike

from .outputs import Dest, atomic_write, output_set
from .errors import FieldError
from .maps import MAP_SAMPLES, display_grid, save_figure, write_png
from .route import Route
from .terrain import FieldModel

__all__ = ["to_lonlat", "to_jsonable", "write_geojson", "write_csv", "write_gpx", "write_png", "write_json",
           "save_figure", "route_set_paths", "write_route_set", "MAP_SAMPLES", "display_grid"]


def to_lonlat(field: FieldModel, xs: ArrayLike, ys: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Longitudes and latitudes (degrees, WGS 84) of map points ``xs, ys`` of the field's
    CRS; FieldError for a field without a CRS."""
    if field.crs is None:
        raise FieldError(f"{field.name}: cannot write lon/lat GeoJSON for a field without a CRS")
    from rasterio.warp import transform

    lon, lat = transform(field.crs, "EPSG:4326", np.asarray(xs, dtype=np.float64).ravel().tolist(),
                         np.asarray(ys, dtype=np.float64).ravel().tolist())
    return np.asarray(lon), np.asarray(lat)


def to_jsonable(v: Any) -> Any:
    """``v`` with numpy scalars as Python numbers, tuples as lists, keys as strings and
    non-finite floats as None (JSON has no inf or NaN)."""
    if isinstance(v, dict):
        return {str(k): to_jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [to_jsonable(x) for x in v]
    if isinstance(v, (np.floating, float)):
        return float(v) if np.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    return v


def _route_zs(field: FieldModel, r: Route) -> np.ndarray:
    """The route's vertex elevations: its own, or looked up on ``field`` for a Route made
    without them (``zs`` is optional in the constructor)."""
    return r.zs if r.zs is not None else field.elevation_at(r.xs, r.ys)


def write_json(obj: Any, dest: Dest) -> None:
    with atomic_write(dest) as tmp:
        tmp.write_text(json.dumps(to_jsonable(obj), indent=2) + "\n")


def write_geojson(field: FieldModel, routes: Sequence[tuple[str, Route]], dest: Dest,
                  points: Optional[Mapping[str, tuple[float, float]]] = None,
                  stops: Optional[Sequence[str]] = None) -> None:
    """One LineString feature per (name, route), properties = the route's figures and
    ``working_crs``, the CRS the route was planned in (that of the CSV's x, y); the
    coordinates are RFC 7946 lon/lat whatever it is. ``points`` (a tour's targets,
    ``{name: (x, y)}``) are added as Point features with their ``name``, their
    ``visit_order`` (1-based positions in ``stops``, the visiting sequence: a closed
    tour's start has two) and ``role`` (``start``, ``end``, ``start and end`` or ``target``)."""
    from .crs import crs_label

    working = crs_label(field.crs)
    feats = []
    for name, r in routes:
        lon, lat = to_lonlat(field, r.xs, r.ys)
        coords = [[round(float(a), 8), round(float(b), 8), round(float(z), 2)]
                  for a, b, z in zip(lon, lat, _route_zs(field, r))]
        feats.append({"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords},
                      "properties": {"name": name, "working_crs": working, **to_jsonable(r.stats())}})
    if points:
        seq = list(stops or points)
        xy = np.array(list(points.values()), dtype=np.float64)
        lon, lat = to_lonlat(field, xy[:, 0], xy[:, 1])
        zs = field.elevation_at(xy[:, 0], xy[:, 1])
        for (n, _), a, b, z in zip(points.items(), lon, lat, zs):
            visits = [i + 1 for i, s in enumerate(seq) if s == n]
            role = ("start and end" if seq and n == seq[0] == seq[-1] else "start" if seq and n == seq[0]
                    else "end" if seq and n == seq[-1] else "target")
            feats.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": [
                round(float(a), 8), round(float(b), 8), round(float(z), 2)]},
                "properties": {"name": n, "visit_order": visits, "role": role, "working_crs": working}})
    write_json({"type": "FeatureCollection", "features": feats}, dest)


def write_gpx(field: FieldModel, routes: Sequence[tuple[str, Route]], dest: Dest,
              waypoints: Optional[Mapping[str, tuple[float, float]]] = None) -> None:
    """GPX 1.1 (WGS 84 lon/lat, elevations in metres): one track per (name, route), one
    segment each, and a waypoint per ``waypoints`` entry (``{name: (x, y)}`` in the
    field's working CRS: the start and goal, or a tour's targets), for handheld GPS units
    and vehicle navigation."""
    import xml.etree.ElementTree as ET

    ns = "http://www.topografix.com/GPX/1/1"
    ET.register_namespace("", ns)
    root = ET.Element(f"{{{ns}}}gpx", {"version": "1.1", "creator": "ompl-field"})
    meta = ET.SubElement(root, f"{{{ns}}}metadata")
    ET.SubElement(meta, f"{{{ns}}}name").text = field.name

    def put(parent: ET.Element, tag: str, lon: float, lat: float, z: float) -> ET.Element:
        el = ET.SubElement(parent, f"{{{ns}}}{tag}", {"lat": f"{lat:.8f}", "lon": f"{lon:.8f}"})
        if math.isfinite(z):
            ET.SubElement(el, f"{{{ns}}}ele").text = f"{z:.2f}"
        return el

    if waypoints:  # GPX 1.1 orders the children: metadata, wpt, rte, trk
        xy = np.array(list(waypoints.values()), dtype=np.float64)
        lon, lat = to_lonlat(field, xy[:, 0], xy[:, 1])
        for n, a, b, z in zip(waypoints, lon, lat, field.elevation_at(xy[:, 0], xy[:, 1])):
            ET.SubElement(put(root, "wpt", float(a), float(b), float(z)), f"{{{ns}}}name").text = str(n)
    for name, r in routes:
        trk = ET.SubElement(root, f"{{{ns}}}trk")
        ET.SubElement(trk, f"{{{ns}}}name").text = name
        ET.SubElement(trk, f"{{{ns}}}desc").text = (
            f"{r.energy_j / 1e6:.4g} MJ, {r.length_m / 1000:.3g} km" + (f", vehicle {r.vehicle}" if r.vehicle else ""))
        seg = ET.SubElement(trk, f"{{{ns}}}trkseg")
        lon, lat = to_lonlat(field, r.xs, r.ys)
        for a, b, z in zip(lon, lat, _route_zs(field, r)):
            put(seg, "trkpt", float(a), float(b), float(z))
    ET.indent(root)
    with atomic_write(dest) as tmp:
        ET.ElementTree(root).write(tmp, encoding="utf-8", xml_declaration=True)


def write_csv(field: FieldModel, routes: Sequence[tuple[str, Route]], dest: Dest) -> None:
    """Rows: route name, vertex index, x, y (the field's working CRS), lon, lat, z, landcover
    class, and from the route's first vertex to this one the horizontal distance and the
    elevation gained and lost (metres, between vertices)."""
    with atomic_write(dest) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["route", "i", "x", "y", "lon", "lat", "z", "landcover", "distance_m", "elevation_gain_m",
                    "elevation_loss_m"])
        for name, r in routes:
            lon, lat = to_lonlat(field, r.xs, r.ys) if field.crs is not None else (r.xs * np.nan, r.ys * np.nan)
            rows, cols, _ = field.cells_of(r.xs, r.ys)
            zs = _route_zs(field, r)
            dz = np.diff(zs, prepend=zs[:1])
            dist = np.cumsum(np.hypot(np.diff(r.xs, prepend=r.xs[:1]), np.diff(r.ys, prepend=r.ys[:1])))
            gain, loss = np.cumsum(np.clip(dz, 0, None)), np.cumsum(np.clip(-dz, 0, None))
            for i, (x, y, a, b, z, rr, cc) in enumerate(zip(r.xs, r.ys, lon, lat, zs, rows, cols)):
                w.writerow([name, i, f"{x:.3f}", f"{y:.3f}", f"{a:.8f}", f"{b:.8f}", f"{z:.2f}",
                            field.class_name_at(rr, cc), f"{dist[i]:.1f}", f"{gain[i]:.1f}", f"{loss[i]:.1f}"])


def route_set_paths(geojson: Dest) -> list[Path]:
    """The files :func:`write_route_set` writes: ``geojson`` and beside it the CSV, the
    GPX, the PNG map and the elevation profile ``<name>.profile.png``."""
    geojson = Path(geojson)
    return [geojson, geojson.with_suffix(".csv"), geojson.with_suffix(".gpx"), geojson.with_suffix(".png"),
            geojson.with_suffix(".profile.png")]


def write_route_set(field: FieldModel, routes: Sequence[tuple[str, Route]], geojson: Dest,
                    title: str = "", points: Optional[Mapping[str, tuple[float, float]]] = None,
                    total_energy: bool = False, ends: tuple[str, str] = ("start", "goal"),
                    stops: Optional[Sequence[str]] = None) -> list[str]:
    """GeoJSON, CSV, GPX, map and elevation profile of ``routes`` (``[(name, Route)]``),
    all replaced or none (inside an enclosing ``output_set``: with the rest of that set);
    returns the paths. ``ends`` names the start and goal (labels, waypoints); ``points``
    and ``stops`` are a tour's targets and visiting sequence (see :func:`write_png`)."""
    from .profile import write_profile

    gj, csv_path, gpx, png, prof = route_set_paths(geojson)
    if points:
        waypoints = dict(points)
    elif routes:
        r0 = routes[0][1]
        waypoints = {ends[0]: (float(r0.xs[0]), float(r0.ys[0])), ends[1]: (float(r0.xs[-1]), float(r0.ys[-1]))}
    else:
        waypoints = {}
    with output_set():
        write_geojson(field, routes, gj, points=points, stops=stops)
        write_csv(field, routes, csv_path)
        write_gpx(field, routes, gpx, waypoints=waypoints)
        write_png(field, routes, png, title=title, points=points, total_energy=total_energy, ends=ends, stops=stops)
        write_profile(field, routes, prof, title=title, stops=stops)
    return [str(gj), str(csv_path), str(gpx), str(png), str(prof)]
