"""Shared fixtures: tiny synthetic rasters and GeoTIFF pairs written to tmp paths."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio
from affine import Affine

import ompl.util as ou

ou.setLogLevel(ou.LogLevel.LOG_ERROR)

#: The time limit of a solve or a benchmark run whose solution a test requires: only a
#: broken planner reaches it. Such runs must end on a solution (EnergyAStar, RRTConnect,
#: or an objective whose cost threshold any solution meets), never on the clock, so that
#: no outcome depends on the machine's speed or load.
PATIENCE_S = 120.0


def write_tif(path, arr, crs="EPSG:32616", transform=None, nodata=None, dtype=None):
    """Write a single-band GeoTIFF (crs=None writes one without a CRS)."""
    arr = np.asarray(arr)
    transform = transform or Affine(10.0, 0, 500000.0, 0, -10.0, 4000000.0 + 10.0 * arr.shape[0])
    with rasterio.open(path, "w", driver="GTiff", width=arr.shape[1], height=arr.shape[0], count=1,
                       dtype=dtype or arr.dtype, crs=crs, transform=transform, nodata=nodata) as dst:
        dst.write(arr, 1)
    return path


@pytest.fixture
def tif_pair(tmp_path):
    """A 20x20, 10 m DEM (gentle bowl) and all-soil landcover with a water pond."""
    r, c = np.mgrid[0:20, 0:20]
    z = (100.0 + 0.02 * ((r - 10.0) ** 2 + (c - 10.0) ** 2)).astype("float32")
    lc = np.full((20, 20), 2, dtype="int16")
    lc[8:12, 8:12] = 6
    return write_tif(tmp_path / "dem.tif", z), write_tif(tmp_path / "lc.tif", lc)
