"""A DEM's vertical units: read from its CRS (a compound CRS's vertical part) or its band's
``units`` metadata, converted to metres, refused when not a length.

Regression tests of issue 25, item 4: a DEM in EPSG:32616+6360 (NAVD88 height in US survey
feet) was read as metres (gain 197.6 "m" for 65.9 m, energy +18 %).
"""

from __future__ import annotations

import numpy as np
import pytest
import rasterio
from affine import Affine
from rasterio.crs import CRS

import ompl_field as of
from conftest import run_cli

#: metres in a US survey foot and an international foot (by definition)
US_FT = 1200.0 / 3937.0
FT = 0.3048


def _dem(path, z, crs, units=None):
    """A 10 m DEM of ``z`` at the same place as conftest's rasters, band units ``units``."""
    with rasterio.open(path, "w", driver="GTiff", width=z.shape[1], height=z.shape[0], count=1, dtype="float32",
                       crs=crs, transform=Affine(10.0, 0, 500000.0, 0, -10.0, 4000000.0 + 10.0 * z.shape[0])) as d:
        d.write(z.astype("float32"), 1)
        if units is not None:
            d.units = (units,)
    return path


def _hill(n=20):
    """Heights in the DEM's own unit: a ridge across the middle columns, 60 units high."""
    c = np.arange(n)
    return np.tile(200.0 + 60.0 * np.exp(-((c - n / 2) / 3.0) ** 2), (n, 1))


@pytest.fixture
def lc(tmp_path):
    with rasterio.open(tmp_path / "lc.tif", "w", driver="GTiff", width=20, height=20, count=1, dtype="uint8",
                       crs="EPSG:32616", transform=Affine(10.0, 0, 500000.0, 0, -10.0, 4000200.0)) as d:
        d.write(np.full((20, 20), 2, dtype="uint8"), 1)
    return tmp_path / "lc.tif"


@pytest.mark.parametrize("crs, units, metres_per", [
    (CRS.from_user_input("EPSG:32616+6360"), None, US_FT),  # compound: NAVD88 height (ftUS)
    ("EPSG:32616", "ft", FT),                                 # band units, international feet
    ("EPSG:32616", "US survey foot", US_FT),                  # band units as GDAL writes them
    ("EPSG:32616", "metre", 1.0),                             # metres said outright
    (CRS.from_user_input("EPSG:32616+5703"), None, 1.0),      # compound: NAVD88 height in metres
])
def test_elevations_are_converted_to_metres(tmp_path, lc, crs, units, metres_per):
    z = _hill()
    f = of.FieldModel.from_files(_dem(tmp_path / "dem.tif", z, crs, units), lc)
    np.testing.assert_allclose(f.elevation, (z * metres_per).astype(np.float32), rtol=1e-6)
    assert f.crs.to_epsg() == 32616  # the grid's CRS: the compound CRS's horizontal part


def test_unknown_vertical_unit_is_refused(tmp_path, lc):
    dem = _dem(tmp_path / "dem.tif", _hill(), "EPSG:32616", "furlongs")
    with pytest.raises(of.FieldError, match=r"dem.tif: DEM: the vertical unit 'furlongs' is not a known length"):
        of.FieldModel.from_files(dem, lc)
    r = run_cli("plan", "--dem", dem, "--landcover", lc, "--start", "500005,4000005", "--goal", "500195,4000195")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "the vertical unit 'furlongs' is not a known length unit" in r.stderr


def test_disagreeing_crs_and_band_units_are_refused(tmp_path, lc):
    dem = _dem(tmp_path / "dem.tif", _hill(), CRS.from_user_input("EPSG:32616+5703"), "ft")  # metres vs feet
    with pytest.raises(of.FieldError, match=r"the vertical CRS says the elevations are in metre, the band's "
                                            r"units say 'ft'"):
        of.FieldModel.from_files(dem, lc)


def test_plan_on_a_dem_in_us_survey_feet_matches_the_same_dem_in_metres(tmp_path, lc):
    """The route's gain and energy on the DEM in US survey feet are those on the same
    heights written in metres, and the summary line names the conversion."""
    z = _hill()
    ft = _dem(tmp_path / "ft.tif", z, CRS.from_user_input("EPSG:32616+6360"))
    m = _dem(tmp_path / "m.tif", z * US_FT, "EPSG:32616")
    args = ["--landcover", lc, "--start", "500005,4000105", "--goal", "500195,4000105", "--json"]
    runs = [run_cli("plan", "--dem", d, *args) for d in (ft, m)]
    import json

    for r in runs:
        assert r.returncode == 0, r.stderr
    a, b = (json.loads(r.stdout) for r in runs)
    assert a["elevation_gain_m"] == pytest.approx(b["elevation_gain_m"], rel=1e-5)
    # over the 60 ft (18.3 m) ridge, as the route samples it; read as metres it was 55.8 "m"
    assert 0.8 * 60.0 * US_FT < a["elevation_gain_m"] <= 60.0 * US_FT
    assert a["energy_j"] == pytest.approx(b["energy_j"], rel=1e-5)
    r = run_cli("plan", "--dem", ft, *args[:-1])
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0].endswith("; elevations in US survey feet, converted to metres"), r.stdout
