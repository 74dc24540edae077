"""Cost surface: the least energy of a vehicle from one or several sources to every cell of a
DEM and a landcover layer (or, towards the sources, from every cell to them), as
``ompl-field reach`` computes it, written as the cost GeoTIFF and its direction raster,
with isochrones at given budgets as a GeoJSON file."""

from __future__ import annotations

from typing import Any, Optional

from qgis.core import (QgsProcessing, QgsProcessingAlgorithm, QgsProcessingContext, QgsProcessingException,
                       QgsProcessingFeedback, QgsProcessingParameterBoolean, QgsProcessingParameterEnum,
                       QgsProcessingParameterFeatureSource, QgsProcessingParameterFileDestination,
                       QgsProcessingParameterNumber, QgsProcessingParameterPoint,
                       QgsProcessingParameterRasterDestination, QgsProcessingParameterString, QgsWkbTypes)

from . import common
from .route import MOVES, field_parameters, read_field


class CostSurfaceAlgorithm(QgsProcessingAlgorithm):
    """``omplfield:costsurface``."""

    def name(self) -> str:
        return "costsurface"

    def displayName(self) -> str:  # noqa: N802 (QGIS's names)
        return "Cost surface"

    def group(self) -> str:
        return "Cost surfaces"

    def groupId(self) -> str:  # noqa: N802
        return "surfaces"

    def shortHelpString(self) -> str:  # noqa: N802
        return ("The least energy of a ground vehicle from one or several sources to every cell of a DEM and a "
                "landcover raster (or, towards the sources, from every cell to the nearest), under the vehicle's "
                "slope limits and turning rule, on EnergyAStar's lattice, as 'ompl-field reach' computes it: the "
                "accumulated cost raster (float32 joules, nodata -1 where unreachable) and the direction raster "
                "(azimuth in degrees of the last move into each cell on its least-energy route; towards the "
                "sources, of the first move out of it), in the DEM's working CRS; with a budget the sweep stops "
                "there, and isochrones at the given levels are written as GeoJSON polygons (lon/lat).")

    def createInstance(self) -> "CostSurfaceAlgorithm":  # noqa: N802
        return CostSurfaceAlgorithm()

    def initAlgorithm(self, config: Optional[dict] = None) -> None:  # noqa: N802
        field_parameters(self)

        add = common.parameter_adder(self)

        add(QgsProcessingParameterPoint("SOURCE", "Source", optional=True),
            "The source point, in any CRS (without one: the DEM file's CRS). Snaps to its cell's centre.")
        add(QgsProcessingParameterFeatureSource("SOURCES", "Sources as a points layer (instead of the point)",
                                                types=[QgsProcessing.TypeVectorPoint], optional=True),
            "A layer of single points, in any CRS: every cell's cost is that of its nearest source.")
        add(QgsProcessingParameterBoolean("TO", "Towards the sources", defaultValue=False),
            "The least energy from every cell to the nearest source (uphill and downhill differ), instead of "
            "from the sources to every cell.")
        add(QgsProcessingParameterNumber("BUDGET", "Budget (J; 0: none)", type=QgsProcessingParameterNumber.Double,
                                         defaultValue=0.0, minValue=0.0),
            "Stop the sweep at this energy (fuel or battery): cells beyond it have no cost. 0 sweeps every "
            "reachable cell.")
        add(QgsProcessingParameterString("LEVELS", "Isochrone levels (J, comma-separated)", optional=True),
            "Energies in joules at which isochrones are drawn (default with a budget: a quarter, half, three "
            "quarters and all of it).")
        add(QgsProcessingParameterEnum("OBJECTIVE", "Objective", options=common.choices("objectives"),
                                       defaultValue=0),
            "What is accumulated: energy (the paper's model, joules) or one of the other cost kinds.")
        add(QgsProcessingParameterEnum("MOVES", "Move set", options=[f"{m} directions" for m in MOVES],
                                       defaultValue=0),
            "8 (the paper's), 16 (with knight moves, as GRASS r.cost -k) or 32 (the 7x7 neighbourhood).")
        add(QgsProcessingParameterBoolean("TURNING", "Turning rules", defaultValue=True),
            "The vehicle's turning rule (off: a search over cells, as GRASS r.walk).")
        add(QgsProcessingParameterRasterDestination("OUTPUT", "Cost surface"),
            "The accumulated cost (float32, nodata -1), on the working grid and CRS.")
        add(QgsProcessingParameterRasterDestination("DIRECTION", "Direction raster", optional=True),
            "The azimuth (degrees clockwise from north) of each cell's last move on its least-energy route "
            "(towards the sources: its first move); -1 at the sources and where unreachable.")
        add(QgsProcessingParameterFileDestination("ISOCHRONES", "Isochrones", fileFilter="GeoJSON (*.geojson)",
                                                  optional=True),
            "One MultiPolygon per level (RFC 7946 lon/lat): the cells whose cost is at most it.")

    def processAlgorithm(self, parameters: dict, context: QgsProcessingContext,  # noqa: N802
                         feedback: QgsProcessingFeedback) -> dict:
        try:
            return self._run(parameters, context, feedback)
        except Exception as exc:  # every failure as one line in the Processing log
            raise common.one_line(exc) from None

    def _sources(self, parameters: dict, context: QgsProcessingContext, field: Any) -> list[tuple[Any, Any]]:
        """[(point, its CRS)] as the user gave them."""
        layer = self.parameterAsSource(parameters, "SOURCES", context)
        given = parameters.get("SOURCE") not in (None, "")
        if layer is not None:
            if given:
                raise QgsProcessingException("give either the Source point or the sources layer, not both")
            crs = common.crs_text(layer.sourceCrs()) or field.source_crs
            out = []
            for f in layer.getFeatures():
                g = f.geometry()
                if g.isNull() or g.isMultipart() or QgsWkbTypes.geometryType(g.wkbType()) != QgsWkbTypes.PointGeometry:
                    raise QgsProcessingException(f"sources layer: feature {f.id()} is not a single point")
                p = g.asPoint()
                out.append(((p.x(), p.y()), crs))
            if not out:
                raise QgsProcessingException("sources layer: it has no points")
            return out
        if not given:
            raise QgsProcessingException("give the Source point, or a points layer of sources")
        p = self.parameterAsPoint(parameters, "SOURCE", context)
        crs = common.crs_text(self.parameterAsPointCrs(parameters, "SOURCE", context)) or field.source_crs
        return [((p.x(), p.y()), crs)]

    def _levels(self, parameters: dict, context: QgsProcessingContext, budget: Optional[float]) -> list[float]:
        text = self.parameterAsString(parameters, "LEVELS", context).strip()
        if not text:
            return [budget * f for f in (0.25, 0.5, 0.75, 1.0)] if budget is not None else []
        try:
            levels = [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise QgsProcessingException(f"isochrone levels must be numbers J[,J...], got {text!r}") from None
        if not levels or any(not (v > 0) for v in levels):
            raise QgsProcessingException(f"isochrone levels must be positive numbers of joules, got {text!r}")
        return sorted(levels)

    def _run(self, parameters: dict, context: QgsProcessingContext, feedback: QgsProcessingFeedback) -> dict:
        of = common.library()
        objective = common.choices("objectives")[self.parameterAsEnum(parameters, "OBJECTIVE", context)]
        moves = int(MOVES[self.parameterAsEnum(parameters, "MOVES", context)])
        budget_v = self.parameterAsDouble(parameters, "BUDGET", context)
        budget = budget_v if budget_v > 0 else None
        levels = self._levels(parameters, context, budget)
        out = self.parameterAsOutputLayer(parameters, "OUTPUT", context)
        direction = self.parameterAsOutputLayer(parameters, "DIRECTION", context) or None
        iso = self.parameterAsFileOutput(parameters, "ISOCHRONES", context) or None
        if not out.lower().endswith((".tif", ".tiff")):
            raise QgsProcessingException(f"Cost surface: {out} must be a GeoTIFF (.tif)")
        if iso is not None and not levels:
            raise QgsProcessingException("Isochrones: give the isochrone levels or a budget")
        with common.feedback_reporting(feedback, raise_on_cancel=False) as stopped:
            feedback.setProgressText("reading rasters")
            field, veh = read_field(self, parameters, context)
            from ompl_field.problem import place_point

            pts = [tuple(place_point(field, xy, f"source {i}", crs)[:2])
                   for i, (xy, crs) in enumerate(self._sources(parameters, context, field))]
            if stopped():
                raise common.Cancelled()
            feedback.setProgressText("sweeping")
            surf = of.cost_surface(field, veh, pts, to=self.parameterAsBoolean(parameters, "TO", context),
                                   objective=objective, moves=moves,
                                   turning=self.parameterAsBoolean(parameters, "TURNING", context), budget=budget,
                                   keep_routes=False, should_stop=stopped)
            if surf.status == "stopped" or stopped():
                raise common.Cancelled()
            feedback.setProgressText("writing")
            surf.write(out, direction, iso, levels)
            feedback.pushInfo(f"{surf.reached} cells reached from {len(pts)} source{'s' if len(pts) != 1 else ''} "
                              f"({surf.status}), vehicle {veh.name}")
        feedback.setProgress(100.0)
        result: dict[str, Any] = {"OUTPUT": out, "REACHED_CELLS": int(surf.reached)}
        if direction is not None:
            result["DIRECTION"] = direction
        if iso is not None:
            result["ISOCHRONES"] = iso
        return result
