"""Terrain model and raster IO: GeoTIFFs, reprojection, friction tables, bad input."""

import json

import numpy as np
import pytest
from affine import Affine

import ompl_field as of
from conftest import write_tif


def test_from_files_reads_and_aligns(tif_pair):
    dem, lc = tif_pair
    f = of.FieldModel.from_files(dem, lc)
    assert f.shape == (20, 20) and f.cell_size == 10.0
    assert f.bounds == (500000.0, 4000000.0, 500200.0, 4000200.0)
    assert not f.passable[9, 9] and f.passable[0, 0]  # water pond, soil corner
    assert f.friction[0, 0] == 0.4
    r, c = f.world_to_cell(500005.0, 4000195.0)
    assert (r, c) == (0, 0)
    x, y = f.cell_to_world(0, 0)
    assert (x, y) == (500005.0, 4000195.0)
    assert f.elevation_at(x, y) == pytest.approx(f.elevation[0, 0])


def test_geographic_dem_is_reprojected_to_utm(tmp_path):
    z = np.linspace(100, 200, 30 * 40).reshape(30, 40).astype("float32")
    tf = Affine(0.0003, 0, -84.3, 0, -0.0003, 36.6)
    dem = write_tif(tmp_path / "geo.tif", z, crs="EPSG:4326", transform=tf)
    lc = write_tif(tmp_path / "geo_lc.tif", np.full((30, 40), 3, dtype="int16"), crs="EPSG:4326", transform=tf)
    f = of.FieldModel.from_files(dem, lc)
    assert f.crs.to_epsg() == 32616
    assert 20 < f.cell_size < 35 and f.passable.mean() > 0.5
    assert np.nanmin(f.elevation) >= 99 and np.nanmax(f.elevation) <= 201


def test_dem_nodata_is_impassable(tmp_path):
    z = np.full((6, 6), 50.0, dtype="float32")
    z[2, 2] = -9999
    dem = write_tif(tmp_path / "d.tif", z, nodata=-9999)
    lc = write_tif(tmp_path / "l.tif", np.full((6, 6), 1, dtype="int16"))
    f = of.FieldModel.from_files(dem, lc)
    assert not f.passable[2, 2] and f.passable.sum() == 35


def test_missing_and_corrupt_rasters(tmp_path, tif_pair):
    dem, lc = tif_pair
    with pytest.raises(of.RasterError, match=r"nope.tif: DEM file does not exist"):
        of.FieldModel.from_files(tmp_path / "nope.tif", lc)
    bad = tmp_path / "corrupt.tif"
    bad.write_bytes(b"II*\x00garbage" * 10)
    with pytest.raises(of.RasterError, match=r"corrupt.tif: cannot read landcover raster"):
        of.FieldModel.from_files(dem, bad)


def test_raster_without_crs(tmp_path):
    dem = write_tif(tmp_path / "nocrs.tif", np.ones((5, 5), dtype="float32"), crs=None)
    lc = write_tif(tmp_path / "lc.tif", np.ones((5, 5), dtype="int16"))
    with pytest.raises(of.RasterError, match=r"nocrs.tif: DEM has no CRS"):
        of.FieldModel.from_files(dem, lc)


def test_no_overlap(tmp_path, tif_pair):
    dem, _ = tif_pair
    far = write_tif(tmp_path / "far.tif", np.ones((5, 5), dtype="int16"),
                    transform=Affine(10, 0, 900000.0, 0, -10, 100000.0))
    with pytest.raises(of.RasterError, match=r"far.tif: landcover does not overlap the DEM"):
        of.FieldModel.from_files(dem, far)


def test_class_missing_from_friction_table(tmp_path):
    dem = write_tif(tmp_path / "d.tif", np.ones((5, 5), dtype="float32"))
    lc_arr = np.full((5, 5), 2, dtype="int16")
    lc_arr[0, 0] = 42
    lc = write_tif(tmp_path / "l.tif", lc_arr)
    with pytest.raises(of.FrictionError, match=r"class code\(s\) 42 missing from the friction table"):
        of.FieldModel.from_files(dem, lc)


def test_friction_tables(tmp_path):
    j = tmp_path / "f.json"
    j.write_text(json.dumps({"1": 0.2, "2": None}))
    t = tmp_path / "f.toml"
    t.write_text('[friction]\n1 = 0.2\n2 = "impassable"\n')
    from ompl_field.friction import load_friction

    assert load_friction(j) == load_friction(t) == {1: 0.2, 2: None}
    assert load_friction("worldcover")[80] is None and load_friction("paper")[5] == 0.9
    bad = tmp_path / "b.json"
    bad.write_text('{"1": -3}')
    with pytest.raises(of.FrictionError, match=r"b.json: friction of class 1 must be in \[0, 10\], got -3"):
        load_friction(bad)
    with pytest.raises(of.FrictionError, match="friction must be one of"):
        load_friction("nonsense")


def test_from_arrays_default_transform():
    f = of.FieldModel.from_arrays(np.zeros((3, 4)), np.full((3, 4), 2), cell_size=30.0)
    assert f.bounds == (0.0, 0.0, 120.0, 90.0)
    x, y = f.cell_to_world(0, 0)
    assert (x, y) == (15.0, 75.0)  # x = (col + 0.5) s, y = (rows - row - 0.5) s
    with pytest.raises(of.OutOfBoundsError, match=r"start \(500, 5\) is outside the raster bounds"):
        f.world_to_cell(500.0, 5.0, "start")


def test_demo_field_has_all_six_classes_and_roundtrips(tmp_path):
    f = of.datasets.demo_field(300.0)
    assert f.crs.to_epsg() == 32616
    present = set(np.unique(f.landcover[f.landcover >= 0]).tolist())
    assert present == {1, 2, 3, 4, 5, 6}
    assert 200 < np.nanmin(f.elevation) and np.nanmax(f.elevation) < 1100
    f.to_geotiffs(tmp_path / "d.tif", tmp_path / "l.tif")
    g = of.FieldModel.from_files(tmp_path / "d.tif", tmp_path / "l.tif")
    assert g.shape == f.shape and np.array_equal(g.passable, f.passable)
    assert np.allclose(g.elevation[g.passable], f.elevation[f.passable], atol=1e-3)


def test_synthetic_field_is_seeded():
    a = of.datasets.synthetic_field(16, 16, seed=3)
    b = of.datasets.synthetic_field(16, 16, seed=3)
    c = of.datasets.synthetic_field(16, 16, seed=4)
    assert np.array_equal(a.elevation, b.elevation) and not np.array_equal(a.elevation, c.elevation)
