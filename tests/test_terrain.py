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
    with pytest.raises(of.OutOfBoundsError, match=r"start \(500\.0, 5\.0\) is outside the raster bounds"):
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


# ---------------------------------------------------------------- read-only fields, fingerprint
ARRAYS = ("elevation", "landcover", "friction", "passable", "z_filled", "gradient[0]", "gradient[1]", "class_index")


def _array(field, name):
    return field.gradient[int(name[-2])] if name.startswith("gradient") else getattr(field, name)


def _fields(tif_pair):
    z = np.linspace(100.0, 140.0, 36).reshape(6, 6)
    z[0, 0] = np.nan  # nodata: z_filled is a computed array, not the elevation itself
    lc = np.full((6, 6), 2)
    lc[3, 3] = 6
    arrays = of.FieldModel.from_arrays(z, lc, 10.0)
    return {"from_arrays": arrays, "from_files": of.FieldModel.from_files(*tif_pair),
            "resampled": arrays.resampled(5.0), "demo": of.datasets.demo_field(300.0),
            "synthetic": of.datasets.synthetic_field(8, 8, seed=1)}


@pytest.mark.parametrize("name", ARRAYS)
def test_every_field_array_is_read_only(tif_pair, name):
    for how, f in _fields(tif_pair).items():
        a = _array(f, name)
        assert not a.flags.writeable, (how, name)
        before = a.copy()
        with pytest.raises(ValueError, match="read-only"):
            a[...] = 0
        with pytest.raises(ValueError, match="read-only"):
            a[0, 0] = 1
        with pytest.raises(ValueError):
            np.copyto(a, np.zeros_like(a))
        with pytest.raises(ValueError):  # a view of it is no way in either
            a.reshape(-1)[:] = 0
        assert np.array_equal(_array(f, name), before, equal_nan=True), (how, name)
        with pytest.raises(AttributeError):  # nor can the arrays be swapped for writeable ones
            setattr(f, name.split("[")[0], np.zeros(f.shape))


def test_fields_keep_their_own_copies_of_the_callers_arrays():
    z = np.full((5, 5), 100.0)
    lc = np.full((5, 5), 2, dtype=np.int64)  # already the dtypes the field stores
    for f in (of.FieldModel.from_arrays(z, lc, 10.0),
              of.FieldModel(z, lc, of.friction.load_friction("paper"), 10.0)):
        fp = f.fingerprint
        z[2, 2], lc[2, 2] = 500.0, 6  # the caller edits their arrays afterwards
        assert f.elevation[2, 2] == 100.0 and f.landcover[2, 2] == 2 and f.passable[2, 2]
        assert f.friction[2, 2] == 0.4 and f.fingerprint == fp
        assert not np.shares_memory(f.elevation, z) and not np.shares_memory(f.landcover, lc)
        z[2, 2], lc[2, 2] = 100.0, 2
    w = np.full((4, 4), -9999.0)
    w[0, 0] = 1.0
    of.FieldModel.from_arrays(w, np.full((4, 4), 2), 10.0, nodata=-9999.0)
    assert (w == -9999.0).sum() == 15  # ``nodata`` is replaced in the field's copy, not in w


def test_demo_field_is_unchanged_by_what_a_caller_does_to_a_result():
    first = of.datasets.demo_field(300.0)
    want = {n: _array(first, n).copy() for n in ARRAYS}
    want_fp, want_table = first.fingerprint, dict(first.friction_table)
    with pytest.raises(ValueError):
        first.friction[:] = 0.9
    with pytest.raises(ValueError):
        first.elevation[first.passable] += 10.0
    first.friction_table[2] = 0.0  # plain attributes are the caller's own object's
    first.name, first.cell_size = "mine", 1.0
    again = of.datasets.demo_field(300.0)
    assert again is not first and again.name == "jacksboro-demo@300m" and again.cell_size == 300.0
    assert again.friction_table == want_table and again.fingerprint == want_fp
    for n in ARRAYS:
        assert np.array_equal(_array(again, n), want[n], equal_nan=True), n


def _variants():
    """Fields of equal and of differing content, each with the content that defines it."""
    rng = np.random.default_rng(0)
    z = rng.uniform(100.0, 130.0, (7, 9))
    lc = rng.choice([1, 2, 3, 5], size=(7, 9))
    z2 = z.copy()
    # the smallest change the field's float32 elevation holds (a change of 1e-9 m is rounded away)
    z2[3, 4] = np.nextafter(np.float32(z[3, 4]), np.float32(np.inf))
    z3 = z.copy()
    z3[3, 4] += 1e-9
    lc2 = lc.copy()
    lc2[1, 1] = 6 if lc[1, 1] != 6 else 2
    out = []
    for tag, (zz, ll, s, table) in {
            "base": (z, lc, 10.0, "paper"), "base-again": (z.copy(), lc.copy(), 10.0, "paper"),
            "elevation": (z2, lc, 10.0, "paper"), "elevation-below-float32": (z3, lc, 10.0, "paper"),
            "landcover": (z, lc2, 10.0, "paper"),
            "cell-size": (z, lc, 12.0, "paper"),
            "friction": (z, lc, 10.0, {1: 0.1, 2: 0.45, 3: 0.5, 4: 0.8, 5: 0.9, 6: None})}.items():
        f = of.FieldModel.from_arrays(zz, ll, s, table)
        # the content is the elevation as the field keeps it, in float32
        out.append((tag, f, (zz.astype(np.float32).tobytes(), ll.tobytes(), s, sorted(f.friction_table.items()))))
    return out


def test_fingerprint_is_equal_exactly_for_equal_content():
    from ompl_field.physics import field_fingerprint

    fields = _variants()
    for ta, fa, ca in fields:
        assert field_fingerprint(fa) == fa.fingerprint  # the old name is the same digest
        for tb, fb, cb in fields:
            assert (fa.fingerprint == fb.fingerprint) == (ca == cb), (ta, tb)
    base = fields[0][1]
    import pickle

    back = pickle.loads(pickle.dumps(base))  # what a process pool or a Dask worker receives
    assert back.fingerprint == base.fingerprint and not back.elevation.flags.writeable
    assert not back.gradient[0].flags.writeable and not back.friction.flags.writeable


def test_lattices_follow_the_content_not_a_stale_cache():
    # today's failure: friction[:] = 0.9 on a field whose lattice is cached went unnoticed
    from ompl_field.physics import Physics

    veh = of.vehicle("medium")
    z = np.tile(np.linspace(100.0, 110.0, 8), (8, 1))
    f = of.FieldModel.from_arrays(z, np.full((8, 8), 2), 10.0)
    lat = Physics(f, veh).lattice("energy").cost.copy()
    with pytest.raises(ValueError):
        f.friction[:] = 0.9
    bush = of.FieldModel.from_arrays(z, np.full((8, 8), 5), 10.0)  # friction 0.9 everywhere
    same = of.FieldModel.from_arrays(z.copy(), np.full((8, 8), 2), 10.0)
    assert np.array_equal(Physics(same, veh).lattice("energy").cost, lat)
    moved = Physics(bush, veh).lattice("energy").cost
    finite = np.isfinite(lat) & np.isfinite(moved)
    assert finite.any() and np.all(moved[finite] > lat[finite])  # higher friction, dearer moves
    assert np.array_equal(Physics(f, veh).lattice("energy").cost, lat)


def test_demo_field_refuses_a_grid_that_cannot_fit_before_allocating_it():
    from ompl_field.errors import GridTooLargeError, RasterError

    with pytest.raises(GridTooLargeError, match=r"demo terrain: .* would fit"):
        of.datasets.demo_field(0.001)  # 7 PiB of cells: refused by the estimate, not by a MemoryError
    with pytest.raises(RasterError, match="cell_size must be a positive"):
        of.datasets.demo_field(-5.0)


# ---------------------------------------------------------------- the lean layout
def _nodata_field():
    rng = np.random.default_rng(5)
    z = rng.uniform(100.0, 140.0, (9, 11))
    z[0, :3] = np.nan
    z[6, 7] = np.nan
    lc = rng.choice([1, 2, 3, 6], size=z.shape)
    lc[0, 0] = 6  # water on a DEM-nodata cell: its code stays recoverable
    return z, lc, of.FieldModel.from_arrays(z, lc, 10.0)


def test_field_layout_is_float32_elevation_and_a_small_class_index():
    z, lc, f = _nodata_field()
    assert f.elevation.dtype == np.float32 and f.elevation.flags.c_contiguous
    assert np.array_equal(f.elevation, z.astype(np.float32), equal_nan=True)  # rounded once
    assert f.z_filled.dtype == np.float32 and f.z_filled.flags.c_contiguous and f.z_filled is not f.elevation
    assert f.class_index.dtype == np.uint8 and f.class_index.flags.c_contiguous
    assert f.class_codes.dtype == np.int64 and f.mu_lut.dtype == np.float64 and f.pass_lut.dtype == bool
    for a in (f.elevation, f.z_filled, f.class_index, f.class_codes, f.mu_lut, f.pass_lut):
        assert not a.flags.writeable
    # each index is a pair (code, DEM has data)
    assert np.array_equal(f.class_codes[f.class_index], lc)
    assert np.array_equal(f.landcover, lc) and f.landcover.dtype == np.int64
    assert np.array_equal(f.passable, f.pass_lut[f.class_index])
    assert np.array_equal(f.friction, f.mu_lut[f.class_index], equal_nan=True)
    table = of.friction.load_friction("paper")
    want_mu = np.array([np.nan if (table[c] is None or not np.isfinite(v)) else table[c]
                        for c, v in zip(lc.ravel(), z.ravel())]).reshape(z.shape)
    assert np.array_equal(f.friction, want_mu, equal_nan=True)  # NaN: impassable class or DEM nodata
    assert np.array_equal(f.passable, np.isfinite(want_mu))
    assert f.mu_min == 0.1 and f.describe_cell(0, 0) == "a nodata DEM cell"
    assert f.class_name_at(0, 0) == "water"
    gx, gy = f.gradient
    rr, cc = np.mgrid[0:9, 0:11]
    assert np.array_equal(f.passable_at(rr, cc), f.passable) and f.passable_at(1, 1) == f.passable[1, 1]
    assert np.array_equal(f.friction_at(rr, cc), f.friction, equal_nan=True)
    px, py = f.gradient_at(rr, cc)
    assert np.array_equal(px, gx) and np.array_equal(py, gy)


def test_z_filled_is_the_elevation_itself_without_nodata():
    f = of.datasets.synthetic_field(8, 8, seed=1)
    assert f.z_filled is f.elevation


def test_nearest_fill_equals_the_whole_grid_feature_transform():
    from scipy.ndimage import distance_transform_edt

    from ompl_field.terrain import _nearest_fill

    rng = np.random.default_rng(2)
    for t in range(60):
        z = rng.uniform(0.0, 100.0, tuple(rng.integers(3, 30, 2))).astype(np.float32)
        bad = rng.random(z.shape) < (0.05, 0.5, 0.9)[t % 3]
        if t % 4 == 0:  # a block of nodata
            bad[:] = False
            bad[1:rng.integers(2, z.shape[0]), :rng.integers(1, z.shape[1])] = True
        if bad.all() or not bad.any():
            continue
        z[bad] = np.nan
        idx = distance_transform_edt(bad, return_distances=False, return_indices=True)
        assert np.array_equal(_nearest_fill(z), z[tuple(idx)]), t


def test_many_classes_take_a_uint16_index():
    lc = np.arange(300).reshape(15, 20)
    f = of.FieldModel.from_arrays(np.full(lc.shape, 10.0), lc, 10.0, friction={int(c): 0.3 for c in range(300)})
    assert f.class_index.dtype == np.uint16 and np.array_equal(f.landcover, lc)
    wide = lc * 10**9  # a code range too wide for a table over it
    g = of.FieldModel.from_arrays(np.full(lc.shape, 10.0), wide, 10.0,
                                  friction={int(c): 0.3 for c in wide.ravel()})
    assert np.array_equal(g.landcover, wide) and g.mu_min == 0.3


def test_physics_looks_cells_up_without_the_whole_grid_views():
    from ompl_field.physics import Physics

    f = of.datasets.synthetic_field(30, 30, seed=2)
    phys = Physics(f, of.vehicle("medium"))
    xs, ys = f.cell_to_world(np.array([3, 4, 6, 9]), np.array([2, 3, 5, 5]))
    phys.pieces(xs, ys)
    phys.cost(xs, ys)
    phys.states_ok(xs, ys, np.zeros(4))
    phys.start_headings((5, 5))
    phys.heuristic_params("energy")
    assert not {"friction", "passable", "gradient", "landcover"} & set(f._lazy)
    # and the lookups give what the whole-grid views give
    gx, gy = f.gradient
    r, c, _ = f.cells_of(xs, ys)
    assert np.array_equal(f.gradient_at(r, c)[0], gx[r, c]) and np.array_equal(f.gradient_at(r, c)[1], gy[r, c])


def test_rasters_are_read_in_their_own_types(tmp_path):
    rng = np.random.default_rng(3)
    z = rng.uniform(200.0, 210.0, (12, 14))  # a float64 DEM: read in float32
    lc = rng.choice(np.array([10, 20, 30, 80], dtype=np.uint8), size=z.shape)
    lc[0, 0] = 0  # WorldCover-style uint8 with nodata 0
    dem = write_tif(tmp_path / "d.tif", z, dtype="float64")
    lcp = write_tif(tmp_path / "l.tif", lc, nodata=0)
    f = of.FieldModel.from_files(dem, lcp, friction="worldcover")
    assert f.elevation.dtype == np.float32 and np.array_equal(f.elevation, z.astype(np.float32))
    assert f.landcover[0, 0] == f.landcover_nodata and f.describe_cell(0, 0) == "a nodata landcover cell"
    assert np.array_equal(f.landcover[lc != 0], lc[lc != 0].astype(np.int64))
    g = f.resampled(5.0)
    assert g.shape == (24, 28) and g.landcover_nodata == f.landcover_nodata
    assert np.array_equal(g.landcover[::2, ::2], f.landcover) and not g.passable[0, 0]
