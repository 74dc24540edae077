"""Tour: the least-energy visiting order of a points layer's targets, as ``ompl-field
tour`` plans it, written as its legs (one line each, in visit order) and its targets
(points with their visit order)."""

from __future__ import annotations

from typing import Any, Optional

from qgis.core import (QgsFeature, QgsFeatureSink, QgsGeometry, QgsPointXY, QgsProcessing, QgsProcessingAlgorithm,
                       QgsProcessingContext, QgsProcessingException, QgsProcessingFeedback,
                       QgsProcessingParameterBoolean, QgsProcessingParameterEnum, QgsProcessingParameterFeatureSink,
                       QgsProcessingParameterFeatureSource, QgsProcessingParameterField,
                       QgsProcessingParameterNumber, QgsProcessingParameterString, QgsWkbTypes)
from qgis.PyQt.QtCore import QVariant

from . import common, styles
from .route import field_parameters, read_field, refine_parameters

SOLVERS = ("auto", "exact", "pso")

LEG_COLUMNS: list[tuple[str, Any]] = [("leg", QVariant.Int), ("from", QVariant.String), ("to", QVariant.String),
                                      *common.ROUTE_COLUMNS]
STOP_COLUMNS: list[tuple[str, Any]] = [("name", QVariant.String), ("visit", QVariant.Int), ("x", QVariant.Double),
                                       ("y", QVariant.Double)]


def target_names(source: Any, name_field: str) -> dict[str, tuple[float, float]]:
    """``{name: (x, y)}`` of a points source, in its CRS: names from ``name_field``, else
    from a field called ``name``, else the feature ids."""
    names = source.fields().names()
    if not name_field and "name" in names:
        name_field = "name"
    out: dict[str, tuple[float, float]] = {}
    for f in source.getFeatures():
        g = f.geometry()
        if g.isNull() or g.isMultipart() or QgsWkbTypes.geometryType(g.wkbType()) != QgsWkbTypes.PointGeometry:
            raise QgsProcessingException(f"targets layer: feature {f.id()} is not a single point")
        value = f[name_field] if name_field else f.id()
        name = "" if value is None else str(value).strip()
        if not name or name == "NULL":
            raise QgsProcessingException(f"targets layer: feature {f.id()} has no {name_field or 'id'}")
        if name in out:
            raise QgsProcessingException(f"targets layer: two targets are named {name!r} ({name_field or 'id'})")
        p = g.asPoint()
        out[name] = (p.x(), p.y())
    return out


class TourAlgorithm(QgsProcessingAlgorithm):
    """``omplfield:tour``."""

    def name(self) -> str:
        return "tour"

    def displayName(self) -> str:  # noqa: N802 (QGIS's names)
        return "Tour"

    def group(self) -> str:
        return "Routes"

    def groupId(self) -> str:  # noqa: N802
        return "routes"

    def shortHelpString(self) -> str:  # noqa: N802
        return ("The least-energy order in which a ground vehicle visits a layer's points, and its legs, on a DEM and "
                "a landcover raster, as 'ompl-field tour' plans it: every leg's lattice optimum between every two "
                "targets, the order over them (exact up to 12 targets, else the paper's particle swarm), then each "
                "leg of the order planned as Energy route plans it. Outputs: the legs as lines in visit order (one "
                "colour each when loaded) and the targets with their visit order, in the DEM's working CRS.")

    def createInstance(self) -> "TourAlgorithm":  # noqa: N802
        return TourAlgorithm()

    def initAlgorithm(self, config: Optional[dict] = None) -> None:  # noqa: N802
        field_parameters(self)

        add = common.parameter_adder(self)

        add(QgsProcessingParameterFeatureSource("TARGETS", "Targets", types=[QgsProcessing.TypeVectorPoint]),
            "A layer of single points, in any CRS: the targets to visit (at least two).")
        add(QgsProcessingParameterField("NAME_FIELD", "Target name field", parentLayerParameterName="TARGETS",
                                        optional=True),
            "The field naming each target (names must differ); default: a field called 'name', else the "
            "feature ids.")
        add(QgsProcessingParameterString("START", "First target (name)", optional=True),
            "The name of the target the tour starts at (default: free).")
        add(QgsProcessingParameterString("END", "Last target (name)", optional=True),
            "The name of the target the tour ends at (default: free).")
        add(QgsProcessingParameterBoolean("CLOSED", "Return to the start", defaultValue=False),
            "A closed tour: the last leg returns to the first target.")
        add(QgsProcessingParameterEnum("SOLVER", "Order solver", options=list(SOLVERS), defaultValue=0),
            "auto (exact up to 12 targets, else pso), exact (Held-Karp) or pso (the paper's particle swarm plus "
            "a polish, seeded).")
        add(QgsProcessingParameterNumber("SEED", "Seed of the swarm", type=QgsProcessingParameterNumber.Integer,
                                         defaultValue=0, minValue=0),
            "The particle swarm's seed: the same seed gives the same order.")
        refine_parameters(self, "each leg of the order")
        add(QgsProcessingParameterFeatureSink("LEGS", "Tour legs", type=QgsProcessing.TypeVectorLine),
            "One line per leg in visit order: leg (1, 2, ...), from, to and the leg's route figures (energy_j, "
            "energy_mj, length_m, ... as Energy route's output).")
        add(QgsProcessingParameterFeatureSink("STOPS", "Tour targets", type=QgsProcessing.TypeVectorPoint),
            "The targets at their cells' centres (where the legs join), with name and visit (1 for the first "
            "target).")

    def processAlgorithm(self, parameters: dict, context: QgsProcessingContext,  # noqa: N802
                         feedback: QgsProcessingFeedback) -> dict:
        try:
            return self._run(parameters, context, feedback)
        except Exception as exc:  # every failure as one line in the Processing log
            raise common.one_line(exc) from None

    def _run(self, parameters: dict, context: QgsProcessingContext, feedback: QgsProcessingFeedback) -> dict:
        of = common.library()
        import ompl.util as ou

        ou.setLogLevel(ou.LogLevel.LOG_ERROR)  # OMPL's info lines go to stdout: qgis_process --json's
        source = self.parameterAsSource(parameters, "TARGETS", context)
        if source is None:
            raise QgsProcessingException("Targets: no points layer given")
        targets = target_names(source, self.parameterAsString(parameters, "NAME_FIELD", context))
        if len(targets) < 2:
            raise QgsProcessingException(f"targets layer: a tour needs at least two targets, got {len(targets)}")
        ends = {}
        for key in ("START", "END"):
            name = self.parameterAsString(parameters, key, context).strip()
            if name and name not in targets:
                raise QgsProcessingException(f"{key.lower()} {name!r} is not a target (targets: {', '.join(targets)})")
            ends[key.lower()] = name or None
        with common.feedback_reporting(feedback, raise_on_cancel=True) as stopped:
            feedback.setProgressText("reading rasters")
            field, veh = read_field(self, parameters, context)
            if stopped():
                raise common.Cancelled()
            feedback.setProgressText("planning")
            tour = of.plan_tour(field, veh, targets, start=ends["start"], end=ends["end"],
                                closed=self.parameterAsBoolean(parameters, "CLOSED", context),
                                solver=SOLVERS[self.parameterAsEnum(parameters, "SOLVER", context)],
                                seed=self.parameterAsInt(parameters, "SEED", context),
                                crs=common.crs_text(source.sourceCrs()) or field.source_crs,
                                refine=self.parameterAsBoolean(parameters, "REFINE", context),
                                refine_time=self.parameterAsDouble(parameters, "REFINE_TIME", context))
            if stopped():
                raise common.Cancelled()
            feedback.setProgressText("writing")
            crs = common.working_crs(field)
            legs, legs_dest = self.parameterAsSink(parameters, "LEGS", context, common.fields_of(LEG_COLUMNS),
                                                   QgsWkbTypes.LineString, crs)
            stops, stops_dest = self.parameterAsSink(parameters, "STOPS", context, common.fields_of(STOP_COLUMNS),
                                                     QgsWkbTypes.Point, crs)
            if legs is None or stops is None:
                raise QgsProcessingException("the tour's outputs could not be created")
            visited: dict[str, tuple[int, float, float]] = {}
            for i, leg in enumerate(tour.legs, 1):
                r = leg["route"]
                common.add_line(legs, r, [i, leg["from"], leg["to"],
                                          *common.route_attributes(r, leg.get("lattice_energy_j"))], feedback)
                visited.setdefault(leg["from"], (len(visited) + 1, float(r.xs[0]), float(r.ys[0])))
                visited.setdefault(leg["to"], (len(visited) + 1, float(r.xs[-1]), float(r.ys[-1])))
            for name, (visit, x, y) in visited.items():
                f = QgsFeature()
                f.setGeometry(QgsGeometry.fromPointXY(QgsPointXY(x, y)))
                f.setAttributes([name, visit, x, y])
                stops.addFeature(f, QgsFeatureSink.FastInsert)
            feedback.pushInfo(f"order {' -> '.join(tour.stops)}: {tour.energy_j:.6g} J ({tour.solver}, gap to the "
                              f"lattice optimum {tour.gap_text}), vehicle {veh.name}")
        styles.style_on_load(context, legs_dest, styles.LegStyle())
        styles.style_on_load(context, stops_dest, styles.StopStyle())
        feedback.setProgress(100.0)
        return {"LEGS": legs_dest, "STOPS": stops_dest, "ENERGY_J": float(tour.energy_j),
                "ORDER": ",".join(tour.stops)}
