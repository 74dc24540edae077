"""Energy route: the least-energy route of a vehicle from a start to a goal on a DEM and
a landcover layer, as ``ompl-field plan`` plans it (EnergyAStar, refined in continuous
space by default), written as one line feature carrying the route's figures."""

from __future__ import annotations

from typing import Any, Optional

from qgis.core import (QgsProcessing, QgsProcessingAlgorithm, QgsProcessingContext,
                       QgsProcessingException, QgsProcessingFeedback, QgsProcessingParameterBoolean,
                       QgsProcessingParameterEnum, QgsProcessingParameterFeatureSink,
                       QgsProcessingParameterFeatureSource, QgsProcessingParameterFile,
                       QgsProcessingParameterNumber, QgsProcessingParameterPoint,
                       QgsProcessingParameterRasterLayer, QgsWkbTypes)

from . import common, styles

MOVES = ("8", "16", "32")


def field_parameters(alg: QgsProcessingAlgorithm) -> None:
    """The DEM, landcover, friction, cell size, vehicle and barriers parameters (every algorithm's)."""
    add = common.parameter_adder(alg)

    add(QgsProcessingParameterRasterLayer("DEM", "DEM"),
        "Elevation raster (a GeoTIFF or another GDAL file, any CRS; a geographic DEM is planned on in its UTM "
        "zone, the outputs' CRS). Elevations in metres unless the CRS says otherwise.")
    add(QgsProcessingParameterRasterLayer("LANDCOVER", "Landcover"),
        "Raster of landcover class codes, resampled onto the DEM's grid (nearest neighbour). Codes are read "
        "through the friction table.")
    add(QgsProcessingParameterEnum("FRICTION", "Friction table", options=list(common.FRICTIONS), defaultValue=0),
        "What each landcover code means (rolling friction, passable or not): paper (the paper's classes), "
        "worldcover (ESA WorldCover) or nlcd (USGS NLCD). See the README's class tables.")
    add(QgsProcessingParameterFile("FRICTION_FILE", "Friction table file (.json/.toml, instead of the above)",
                                   optional=True, fileFilter="Friction tables (*.json *.toml)"),
        "A table of your own classes: code -> friction (see the README's 'Landcover classes and friction').")
    add(QgsProcessingParameterNumber("CELL_SIZE", "Cell size (m; 0: the DEM's)",
                                     type=QgsProcessingParameterNumber.Double, defaultValue=0.0, minValue=0.0),
        "Resample the DEM to square cells of this size in metres before planning; 0 keeps the DEM's resolution.")
    add(QgsProcessingParameterEnum("VEHICLE", "Vehicle", options=common.choices("vehicles"), defaultValue=0),
        "A vehicle preset ('ompl-field vehicles' lists their slope limits, turning rings and mass).")
    add(QgsProcessingParameterFile("VEHICLE_FILE", "Vehicle profile (.json/.toml, instead of the above)",
                                   optional=True, fileFilter="Vehicle profiles (*.json *.toml)"),
        "A vehicle profile file (see the README's 'Vehicle profiles').")
    add(QgsProcessingParameterFeatureSource("BARRIERS", "Barriers (lines and polygons)", optional=True,
                                            types=[QgsProcessing.TypeVectorLine, QgsProcessing.TypeVectorPolygon]),
        "A line or polygon layer, in any CRS: every cell a line or a polygon (its inside and outline) touches is "
        "impassable, as ompl-field's --barriers burns a GeoJSON file in (fences, walls, rivers, closed areas). "
        "A geometry outside the raster is refused.")


def refine_parameters(alg: QgsProcessingAlgorithm, what: str) -> None:
    """The refinement switch and budget (both algorithms')."""
    p = QgsProcessingParameterBoolean("REFINE", "Refine in continuous space", defaultValue=True)
    p.setHelp(f"After the lattice search, refine {what} in continuous space (shortcuts, vertex sliding; never "
              f"dearer, every rule kept), as ompl-field plan does by default.")
    alg.addParameter(p)
    p = QgsProcessingParameterNumber("REFINE_TIME", "Refinement budget (s)", type=QgsProcessingParameterNumber.Double,
                                     defaultValue=0.25, minValue=0.0)
    p.setHelp("Seconds the refinement of a route may spend at most (0.25 converges on the demo at 30 and 90 m).")
    alg.addParameter(p)


def read_field(alg: QgsProcessingAlgorithm, parameters: dict, context: QgsProcessingContext) -> tuple[Any, Any]:
    """The field of the DEM/landcover parameters, with the barriers layer's lines and
    polygons burnt in as ``--barriers`` burns them, and the vehicle (a Vehicle)."""
    of = common.library()
    veh_file = alg.parameterAsFile(parameters, "VEHICLE_FILE", context)
    names = common.choices("vehicles")
    veh = of.vehicle(veh_file.strip() or names[alg.parameterAsEnum(parameters, "VEHICLE", context)])
    field = common.load_field(alg.parameterAsRasterLayer(parameters, "DEM", context),
                              alg.parameterAsRasterLayer(parameters, "LANDCOVER", context),
                              common.FRICTIONS[alg.parameterAsEnum(parameters, "FRICTION", context)],
                              alg.parameterAsFile(parameters, "FRICTION_FILE", context),
                              alg.parameterAsDouble(parameters, "CELL_SIZE", context))
    barriers = alg.parameterAsSource(parameters, "BARRIERS", context)
    if barriers is not None:
        from ompl_field.barriers import GEOJSON_CRS, with_barriers

        field = with_barriers(field, common.barrier_geometries(barriers, context), GEOJSON_CRS,
                              f"barriers layer {barriers.sourceName()!r}")
    return field, veh


class EnergyRouteAlgorithm(QgsProcessingAlgorithm):
    """``omplfield:energyroute``."""

    def name(self) -> str:
        return "energyroute"

    def displayName(self) -> str:  # noqa: N802 (QGIS's names)
        return "Energy route"

    def group(self) -> str:
        return "Routes"

    def groupId(self) -> str:  # noqa: N802
        return "routes"

    def shortHelpString(self) -> str:  # noqa: N802
        return ("The least-energy route of a ground vehicle from a start to a goal on a DEM and a landcover raster, "
                "under the vehicle's slope limits and turning rule (EnergyAStar over a lattice of moves, optimal "
                "over its move set, then refined in continuous space), as 'ompl-field plan' plans it. Start and "
                "goal: two points (clicked or typed, in any CRS) or a points layer of two features (the first is "
                "the start). The output line is in the DEM's working CRS (a geographic DEM's UTM zone) with the "
                "route's energy, length, climb and violations as attributes.")

    def createInstance(self) -> "EnergyRouteAlgorithm":  # noqa: N802
        return EnergyRouteAlgorithm()

    def initAlgorithm(self, config: Optional[dict] = None) -> None:  # noqa: N802
        field_parameters(self)

        add = common.parameter_adder(self)

        add(QgsProcessingParameterPoint("START", "Start", optional=True),
            "The start point, in any CRS (without one: the DEM file's CRS). Snaps to its cell's centre.")
        add(QgsProcessingParameterPoint("GOAL", "Goal", optional=True),
            "The goal point, in any CRS (without one: the DEM file's CRS). Snaps to its cell's centre.")
        add(QgsProcessingParameterFeatureSource("ENDS", "Start and goal as a points layer (instead of the points)",
                                                types=[QgsProcessing.TypeVectorPoint], optional=True),
            "A layer of exactly two single points, in any CRS: the first feature is the start, the second the goal.")
        add(QgsProcessingParameterEnum("OBJECTIVE", "Objective", options=common.choices("objectives"),
                                       defaultValue=0),
            "What the route minimises: energy (the paper's model, joules) or one of the other cost kinds the "
            "README's objectives table lists.")
        add(QgsProcessingParameterEnum("MOVES", "Move set", options=[f"{m} directions" for m in MOVES],
                                       defaultValue=0),
            "8 (the paper's), 16 (with knight moves, as GRASS r.cost -k) or 32 (the 7x7 neighbourhood).")
        refine_parameters(self, "the route")
        add(QgsProcessingParameterNumber("TIME_LIMIT", "Time limit (s)", type=QgsProcessingParameterNumber.Double,
                                         defaultValue=60.0, minValue=0.001),
            "Seconds the search may take before the algorithm gives up (the run can also be cancelled).")
        add(QgsProcessingParameterFeatureSink("OUTPUT", "Route", type=QgsProcessing.TypeVectorLine),
            "The route as one line, with its figures: energy_j (J), energy_mj, length_m, surface_length_m, "
            "uphill/downhill/flat_distance_m, elevation_gain_m/loss_m, slope_violations, turn_violations, "
            "tightest_turn_m, n_vertices, lattice_energy_j (the lattice optimum before refining), length_by_class "
            "(JSON), vehicle, objective.")

    def processAlgorithm(self, parameters: dict, context: QgsProcessingContext,  # noqa: N802
                         feedback: QgsProcessingFeedback) -> dict:
        try:
            return self._run(parameters, context, feedback)
        except Exception as exc:  # every failure as one line in the Processing log
            raise common.one_line(exc) from None

    def _ends(self, parameters: dict, context: QgsProcessingContext, field: Any) -> tuple[Any, Any, Any, Any]:
        """(start, start CRS, goal, goal CRS) as the user gave them."""
        source = self.parameterAsSource(parameters, "ENDS", context)
        given = [parameters.get(n) not in (None, "") for n in ("START", "GOAL")]
        if source is not None:
            if any(given):
                raise QgsProcessingException("give either the Start and Goal points or the points layer, not both")
            pts = []
            for f in source.getFeatures():
                g = f.geometry()
                if g.isNull() or g.isMultipart() or QgsWkbTypes.geometryType(g.wkbType()) != QgsWkbTypes.PointGeometry:
                    raise QgsProcessingException(f"points layer: feature {f.id()} is not a single point")
                p = g.asPoint()
                pts.append((p.x(), p.y()))
            if len(pts) != 2:
                raise QgsProcessingException(f"points layer: a route needs exactly two points (start, goal), "
                                             f"the layer has {len(pts)}")
            crs = common.crs_text(source.sourceCrs()) or field.source_crs
            return pts[0], crs, pts[1], crs
        if not all(given):
            raise QgsProcessingException("give the Start and the Goal points, or a points layer of the two")
        out: list[Any] = []
        for name in ("START", "GOAL"):
            p = self.parameterAsPoint(parameters, name, context)
            crs = common.crs_text(self.parameterAsPointCrs(parameters, name, context)) or field.source_crs
            out += [(p.x(), p.y()), crs]
        return out[0], out[1], out[2], out[3]

    def _run(self, parameters: dict, context: QgsProcessingContext, feedback: QgsProcessingFeedback) -> dict:
        of = common.library()
        import ompl.util as ou

        ou.setLogLevel(ou.LogLevel.LOG_ERROR)  # OMPL's info lines go to stdout: qgis_process --json's
        objective = common.choices("objectives")[self.parameterAsEnum(parameters, "OBJECTIVE", context)]
        moves = int(MOVES[self.parameterAsEnum(parameters, "MOVES", context)])
        refine = self.parameterAsBoolean(parameters, "REFINE", context)
        refine_time = self.parameterAsDouble(parameters, "REFINE_TIME", context)
        seconds = self.parameterAsDouble(parameters, "TIME_LIMIT", context)
        with common.feedback_reporting(feedback, raise_on_cancel=False) as stopped:
            feedback.setProgressText("reading rasters")
            field, veh = read_field(self, parameters, context)
            start, start_crs, goal, goal_crs = self._ends(parameters, context, field)
            # the points as ompl-field plan places them: working-CRS coordinates on a passable cell
            from ompl_field.problem import place_point

            a = tuple(place_point(field, start, "start", start_crs)[:2])
            b = tuple(place_point(field, goal, "goal", goal_crs)[:2])
            if a == b:
                raise QgsProcessingException(f"the start {start} and the goal {goal} are the same point: there is "
                                             f"no route to plan")
            cfg = of.PAPER_BASELINES["energy-astar"].replace(objective=objective, moves=moves)
            if refine:
                cfg = cfg.replace(refine=True, refine_time=refine_time)
            ss = of.make_setup(field, veh, a, b, objective=objective)
            try:
                if stopped():
                    raise common.Cancelled()
                feedback.setProgressText("planning")
                from ompl_field.planner import solve_config

                try:
                    route = solve_config(ss, cfg, seconds, "energy-astar", stop=feedback.isCanceled)
                except TimeoutError:
                    if stopped():
                        raise common.Cancelled() from None
                    raise TimeoutError(f"no route within the time limit of {seconds:g} s") from None
                if stopped():
                    raise common.Cancelled()
                lattice = route.extra.get("lattice_energy_j")
            finally:  # this call's own setup: freed with the call (a QGIS session is long)
                of.release_setup(ss)
            feedback.setProgressText("writing")
            sink, dest = self.parameterAsSink(parameters, "OUTPUT", context, common.fields_of(common.ROUTE_COLUMNS),
                                              QgsWkbTypes.LineString, common.working_crs(field))
            if sink is None:
                raise QgsProcessingException("the Route output could not be created")
            common.add_line(sink, route, common.route_attributes(route, lattice), feedback)
            feedback.pushInfo(f"energy {route.energy_j:.6g} J, {route.length_m:.0f} m, elevation "
                              f"+{route.elevation_gain_m:.0f} m / -{route.elevation_loss_m:.0f} m, vehicle {veh.name}")
        styles.style_on_load(context, dest, styles.RouteStyle())
        feedback.setProgress(100.0)
        return {"OUTPUT": dest, "ENERGY_J": float(route.energy_j), "LENGTH_M": float(route.length_m)}
