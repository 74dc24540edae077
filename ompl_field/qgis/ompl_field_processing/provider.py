"""The Processing provider "ompl-field" (id ``omplfield``) and its algorithms."""

from __future__ import annotations

from qgis.core import QgsProcessingProvider

from .route import EnergyRouteAlgorithm
from .surface import CostSurfaceAlgorithm
from .tour import TourAlgorithm

#: The provider's id: algorithms are ``omplfield:energyroute``, ``omplfield:tour`` and
#: ``omplfield:costsurface``.
PROVIDER_ID = "omplfield"


class OmplFieldProvider(QgsProcessingProvider):
    """Energy route, Tour and Cost surface."""

    def loadAlgorithms(self) -> None:  # noqa: N802 (QGIS's names)
        self.addAlgorithm(EnergyRouteAlgorithm())
        self.addAlgorithm(TourAlgorithm())
        self.addAlgorithm(CostSurfaceAlgorithm())

    def id(self) -> str:
        return PROVIDER_ID

    def name(self) -> str:
        return "ompl-field"

    def longName(self) -> str:  # noqa: N802
        try:
            from ompl_field import __version__
        except ImportError:  # the algorithms say so when run
            return "ompl-field"
        return f"ompl-field {__version__}"
