"""The plugin object: it registers the provider with QGIS's Processing registry (in the
desktop and in ``qgis_process``, which calls ``initProcessing`` only) and removes it when
the plugin is unloaded."""

from __future__ import annotations

from typing import Any, Optional

from qgis.core import QgsApplication

from .provider import OmplFieldProvider


class OmplFieldPlugin:
    """What ``classFactory`` returns."""

    def __init__(self, iface: Any) -> None:
        self.iface = iface
        self.provider: Optional[OmplFieldProvider] = None

    def initProcessing(self) -> None:  # noqa: N802 (QGIS's names)
        if self.provider is None:
            self.provider = OmplFieldProvider()
            QgsApplication.processingRegistry().addProvider(self.provider)

    def initGui(self) -> None:  # noqa: N802
        self.initProcessing()

    def unload(self) -> None:
        if self.provider is not None:
            QgsApplication.processingRegistry().removeProvider(self.provider)
            self.provider = None
