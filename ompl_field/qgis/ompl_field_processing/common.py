"""What the algorithms share: the library imported on use, rasters from layers, points
with their CRS, the working CRS as QGIS's, progress and cancellation through the
Processing feedback, and every error as one line.

Points reach the library as the coordinates the user gave and the CRS they were given
in (the library converts them as the command line does, with pyproj), so that a route
from QGIS and one from ``ompl-field plan`` start and end on the same cells. Outputs are
written in the field's working CRS (a geographic DEM's UTM zone), in which the route's
vertices are computed; QGIS reprojects them on the fly.
"""

from __future__ import annotations

import logging
import math
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator, Optional

from qgis.core import (QgsCoordinateReferenceSystem, QgsCoordinateTransform, QgsFeature, QgsFeatureSink, QgsField,
                       QgsFields, QgsGeometry, QgsPointXY, QgsProcessingContext, QgsProcessingException,
                       QgsProcessingFeedback, QgsRasterLayer, QgsWkbTypes)
from qgis.PyQt.QtCore import QVariant

#: The friction tables the library names (a .json/.toml file is the other choice).
FRICTIONS = ("paper", "worldcover", "nlcd")


def library() -> Any:
    """The ``ompl_field`` package, or one line saying how to make QGIS's Python find it."""
    try:
        import ompl_field
        import ompl_field.vehicles  # noqa: F401 (numpy and the presets: what every algorithm needs)
    except ImportError as exc:
        raise QgsProcessingException(
            f"ompl-field is not importable from QGIS's Python ({exc}): start QGIS with PYTHONPATH set to the "
            f"site-packages folder of an ompl-field installation made with QGIS's own Python "
            f"(`ompl-field qgis-plugin-path --pythonpath` prints it; see the README, \"In QGIS\")") from None
    return ompl_field


def choices(kind: str) -> list[str]:
    """The vehicle presets (``kind="vehicles"``) or objectives (``"objectives"``) for the
    parameters' lists; without the library, the defaults only (a run then says why)."""
    try:
        of = library()
        return list(of.VEHICLES) if kind == "vehicles" else list(of.OBJECTIVES)
    except QgsProcessingException:
        return ["medium", "large"] if kind == "vehicles" else ["energy"]


def parameter_adder(alg: Any) -> Callable[[Any, str], None]:
    """``add(parameter, help_text)``: adds the parameter to algorithm ``alg`` with its help
    text (every parameter of the provider has one)."""

    def add(p: Any, help_text: str) -> None:
        p.setHelp(help_text)
        alg.addParameter(p)

    return add


def raster_file(layer: Optional[QgsRasterLayer], what: str) -> Path:
    """The file behind a raster layer; one line when the layer is not a raster file GDAL reads."""
    if layer is None:
        raise QgsProcessingException(f"{what}: no raster layer given")
    if layer.providerType() != "gdal":
        raise QgsProcessingException(
            f"{what} layer {layer.name()!r} comes from the {layer.providerType()} provider: ompl-field reads "
            f"raster files (a GeoTIFF or another GDAL format)")
    src = layer.source().split("|")[0]
    path = Path(src)
    if not path.is_file():
        raise QgsProcessingException(f"{what} layer {layer.name()!r}: {src} is not a raster file")
    return path


def load_field(dem: Optional[QgsRasterLayer], landcover: Optional[QgsRasterLayer], friction: str,
               friction_file: str, cell_size: float) -> Any:
    """``FieldModel.from_files`` of the two layers' files; ``cell_size`` 0: the DEM's own."""
    of = library()
    table: str = friction_file.strip() or friction
    return of.FieldModel.from_files(raster_file(dem, "DEM"), raster_file(landcover, "Landcover"), friction=table,
                                    cell_size=cell_size if cell_size > 0 else None)


def barrier_geometries(source: Any, context: QgsProcessingContext) -> list[dict]:
    """The features of a line or polygon layer as GeoJSON geometry dicts in lon/lat
    (EPSG:4326, transformed by QGIS from the layer's CRS), as ``ompl_field.barriers``
    takes them (``where`` names the feature); one line for a feature that is not a line or
    a polygon, for an empty layer and for a layer without a CRS."""
    name = source.sourceName()
    crs = source.sourceCrs()
    if not crs.isValid():
        raise QgsProcessingException(f"barriers layer {name!r} has no CRS: give it one (barriers may be in any CRS)")

    def xy(points: Any) -> list[list[float]]:
        return [[p.x(), p.y()] for p in points]

    to_lonlat = QgsCoordinateTransform(crs, QgsCoordinateReferenceSystem("EPSG:4326"), context.transformContext())
    out: list[dict] = []
    for f in source.getFeatures():
        g = QgsGeometry(f.geometry())
        if g.isNull() or g.isEmpty():
            raise QgsProcessingException(f"barriers layer {name!r}: feature {f.id()} has no geometry")
        kind = QgsWkbTypes.geometryType(g.wkbType())
        if kind not in (QgsWkbTypes.LineGeometry, QgsWkbTypes.PolygonGeometry):
            raise QgsProcessingException(
                f"barriers layer {name!r}: feature {f.id()} is a {QgsWkbTypes.displayString(g.wkbType())}; a "
                f"barrier must be a line or a polygon")
        if not to_lonlat.isShortCircuited():
            g.transform(to_lonlat)
        geom: dict[str, Any]
        if kind == QgsWkbTypes.LineGeometry:
            geom = ({"type": "MultiLineString", "coordinates": [xy(line) for line in g.asMultiPolyline()]}
                    if g.isMultipart() else {"type": "LineString", "coordinates": xy(g.asPolyline())})
        else:
            geom = ({"type": "MultiPolygon", "coordinates": [[xy(r) for r in poly] for poly in g.asMultiPolygon()]}
                    if g.isMultipart() else {"type": "Polygon", "coordinates": [xy(r) for r in g.asPolygon()]})
        geom["where"] = f"feature {f.id()}"
        out.append(geom)
    if not out:
        raise QgsProcessingException(f"barriers layer {name!r} has no features")
    return out


def crs_text(crs: QgsCoordinateReferenceSystem) -> Optional[str]:
    """A QGIS CRS as text pyproj reads (``EPSG:n`` where it has a code, else WKT); None
    for an invalid (unknown) CRS."""
    if not crs.isValid():
        return None
    auth = crs.authid()
    return auth if auth.upper().startswith("EPSG:") else crs.toWkt()


def working_crs(field: Any) -> QgsCoordinateReferenceSystem:
    """The field's working CRS (the outputs' CRS) as QGIS's."""
    epsg = field.crs.to_epsg()
    if epsg:
        return QgsCoordinateReferenceSystem(f"EPSG:{epsg}")
    return QgsCoordinateReferenceSystem.fromWkt(field.crs.to_wkt())


def fields_of(columns: list[tuple[str, Any]]) -> QgsFields:
    """QgsFields of ``(name, QVariant type)`` pairs."""
    out = QgsFields()
    for name, kind in columns:
        out.append(QgsField(name, kind))
    return out


#: The route figures written as attributes, with their QGIS types.
ROUTE_COLUMNS: list[tuple[str, Any]] = [
    ("energy_j", QVariant.Double), ("energy_mj", QVariant.Double), ("length_m", QVariant.Double),
    ("surface_length_m", QVariant.Double), ("uphill_distance_m", QVariant.Double),
    ("downhill_distance_m", QVariant.Double), ("flat_distance_m", QVariant.Double),
    ("elevation_gain_m", QVariant.Double), ("elevation_loss_m", QVariant.Double),
    ("slope_violations", QVariant.Int), ("turn_violations", QVariant.Int), ("tightest_turn_m", QVariant.Double),
    ("n_vertices", QVariant.Int), ("lattice_energy_j", QVariant.Double), ("length_by_class", QVariant.String),
    ("vehicle", QVariant.String), ("objective", QVariant.String),
]


def route_attributes(route: Any, lattice_energy_j: Optional[float]) -> list[Any]:
    """The :data:`ROUTE_COLUMNS` values of a :class:`ompl_field.Route`."""
    import json

    tight = route.tightest_turn_m if math.isfinite(route.tightest_turn_m) else None
    return [float(route.energy_j), float(route.energy_j) / 1e6, float(route.length_m), float(route.surface_length_m),
            float(route.uphill_distance_m), float(route.downhill_distance_m), float(route.flat_distance_m),
            float(route.elevation_gain_m), float(route.elevation_loss_m), int(route.slope_violations),
            int(route.turn_violations), tight, int(len(route.xs)),
            None if lattice_energy_j is None else float(lattice_energy_j),
            json.dumps({k: round(float(v), 3) for k, v in route.length_by_class_m.items()}),
            str(route.vehicle), str(route.objective)]


def add_line(sink: QgsFeatureSink, route: Any, attributes: list[Any], feedback: QgsProcessingFeedback) -> None:
    """One line feature of the route's vertices (working CRS) into ``sink``."""
    f = QgsFeature()
    f.setGeometry(QgsGeometry.fromPolylineXY([QgsPointXY(float(x), float(y)) for x, y in zip(route.xs, route.ys)]))
    f.setAttributes(attributes)
    if not sink.addFeature(f, QgsFeatureSink.FastInsert):
        raise QgsProcessingException(f"the output layer refused a feature: {feedback.textLog()[-200:]}")


class Cancelled(Exception):
    """The user cancelled (raised by the progress reporter in the library's Python code)."""


@contextmanager
def feedback_reporting(feedback: QgsProcessingFeedback, raise_on_cancel: bool) -> Iterator[Callable[[], bool]]:
    """Within the block the library's progress (``ompl_field.progress``) goes to
    ``feedback`` (the open stages as its progress text, the outermost counted stage's
    count as its percentage: a tour's legs, a route's search) and its log (logger
    ``ompl_field``, INFO and up) to the Processing log. Yields ``stopped()``, true once
    the user cancelled. With ``raise_on_cancel`` the reporter raises :class:`Cancelled` at
    the library's next report after a cancel (the tour: its leg searches report between
    chunks); a planner is stopped through its termination condition instead."""
    of = library()
    stages: list[list[Any]] = []  # the open stages, outermost first: [name, done, total]
    lock = threading.Lock()       # a tour's leg searches report from a pool's threads

    def reporter(stage: str, done: int, total: int) -> None:
        with lock:
            names = [s[0] for s in stages]
            if stage in names:
                del stages[names.index(stage) + 1:]
                stages[-1][1:] = [done, total]
            else:
                stages.append([stage, done, total])
            text = " · ".join(s[0] for s in stages)
            # the outermost stage with a count
            counted = next(((s[1], s[2]) for s in stages if s[2] > 1), None)
            if total > 0 and done >= total:
                stages.pop()
        feedback.setProgressText(text)
        if counted is not None:
            feedback.setProgress(100.0 * min(counted[0], counted[1]) / counted[1])
        if raise_on_cancel and feedback.isCanceled():
            raise Cancelled()

    class ToFeedback(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            feedback.pushInfo(record.getMessage())

    log = logging.getLogger("ompl_field")
    handler = ToFeedback(logging.INFO)
    old_level = log.level
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    try:
        with of.progress.reporting(reporter):
            yield feedback.isCanceled
    finally:
        log.removeHandler(handler)
        log.setLevel(old_level)


def one_line(exc: BaseException) -> QgsProcessingException:
    """The exception for the Processing log: the library's message as it is (its errors
    name the layer, parameter or point and what is wrong), anything else with its type;
    always one line, never a traceback."""
    if isinstance(exc, QgsProcessingException):
        return exc
    if isinstance(exc, Cancelled):
        return QgsProcessingException("cancelled")
    text = " ".join(str(exc).split()) or type(exc).__name__
    try:
        from ompl_field import FieldError, NoRouteError
    except ImportError:  # pragma: no cover - library() has said so before anything runs
        return QgsProcessingException(f"{type(exc).__name__}: {text}")
    if isinstance(exc, NoRouteError):
        return QgsProcessingException(f"no route: {text}")
    if isinstance(exc, FieldError):
        return QgsProcessingException(text)
    if isinstance(exc, TimeoutError):
        return QgsProcessingException(f"out of time: {text}")
    if isinstance(exc, MemoryError):
        return QgsProcessingException(f"out of memory ({text}): use a coarser cell size, fewer targets or a smaller "
                                      f"raster")
    return QgsProcessingException(f"internal error: {type(exc).__name__}: {text}")
