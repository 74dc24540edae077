"""How the outputs look when QGIS loads them: the route a thick line labelled with its
energy, a tour's legs one colour each labelled "from → to: energy", its targets labelled
with their visit order. Applied by Processing's layer post-processors, which run when
the desktop (or ``processing.runAndLoadResults``) loads an output; ``qgis_process``
writes the files only."""

from __future__ import annotations

from typing import Any

from qgis.core import (QgsCategorizedSymbolRenderer, QgsPalLayerSettings, QgsProcessingContext,
                       QgsProcessingLayerPostProcessorInterface, QgsRendererCategory, QgsSymbol,
                       QgsTextFormat, QgsVectorLayer, QgsVectorLayerSimpleLabeling, QgsWkbTypes)
from qgis.PyQt.QtGui import QColor

#: Leg colours, in visit order (repeated past the tenth leg): matplotlib's tab10.
LEG_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
               "#bcbd22", "#17becf")

#: The post-processors handed to QGIS: Processing keeps only a pointer to each, so they
#: live here until the process ends (a few bytes each).
_KEPT: list[Any] = []


def _labels(layer: QgsVectorLayer, expression: str, line: bool) -> None:
    settings = QgsPalLayerSettings()
    settings.fieldName = expression
    settings.isExpression = True
    if line:
        settings.placement = QgsPalLayerSettings.Line
    fmt = QgsTextFormat()
    fmt.setSize(9)
    buffer = fmt.buffer()
    buffer.setEnabled(True)
    buffer.setSize(0.8)
    fmt.setBuffer(buffer)
    settings.setFormat(fmt)
    layer.setLabeling(QgsVectorLayerSimpleLabeling(settings))
    layer.setLabelsEnabled(True)


def _line_symbol(colour: str, width_mm: float) -> QgsSymbol:
    symbol = QgsSymbol.defaultSymbol(QgsWkbTypes.LineGeometry)
    symbol.setColor(QColor(colour))
    symbol.setWidth(width_mm)
    return symbol


class RouteStyle(QgsProcessingLayerPostProcessorInterface):
    """The route: a 0.8 mm red line, labelled "<energy> MJ"."""

    def postProcessLayer(self, layer: Any, context: Any, feedback: Any) -> None:  # noqa: N802 (QGIS's name)
        if not isinstance(layer, QgsVectorLayer):
            return
        layer.renderer().setSymbol(_line_symbol("#d62728", 0.8))
        _labels(layer, "format_number(\"energy_mj\", 2) || ' MJ'", line=True)
        layer.triggerRepaint()


class LegStyle(QgsProcessingLayerPostProcessorInterface):
    """A tour's legs: one colour per leg (by the ``leg`` attribute), labelled
    "from → to: <energy> MJ"."""

    def postProcessLayer(self, layer: Any, context: Any, feedback: Any) -> None:  # noqa: N802
        if not isinstance(layer, QgsVectorLayer):
            return
        legs = sorted({f["leg"] for f in layer.getFeatures()})
        cats = [QgsRendererCategory(leg, _line_symbol(LEG_COLOURS[i % len(LEG_COLOURS)], 0.8), f"leg {leg}")
                for i, leg in enumerate(legs)]
        layer.setRenderer(QgsCategorizedSymbolRenderer("leg", cats))
        _labels(layer, "\"from\" || ' → ' || \"to\" || ': ' || format_number(\"energy_mj\", 2) || ' MJ'", line=True)
        layer.triggerRepaint()


class StopStyle(QgsProcessingLayerPostProcessorInterface):
    """A tour's targets, labelled "<visit>. <name>"."""

    def postProcessLayer(self, layer: Any, context: Any, feedback: Any) -> None:  # noqa: N802
        if not isinstance(layer, QgsVectorLayer):
            return
        _labels(layer, "\"visit\" || '. ' || \"name\"", line=False)
        layer.triggerRepaint()


def style_on_load(context: QgsProcessingContext, dest: str, post: QgsProcessingLayerPostProcessorInterface) -> None:
    """Style the output ``dest`` with ``post`` when QGIS loads it."""
    if context.willLoadLayerOnCompletion(dest):
        _KEPT.append(post)
        context.layerToLoadOnCompletionDetails(dest).setPostProcessor(post)
