"""Maps: drawn from the raster sampled down to the figure's pixels (bounded memory)."""

import numpy as np

import ompl_field as of
from ompl_field.export import MAP_SAMPLES, display_grid, write_png


def test_display_grid_samples_a_large_raster_down_without_copying_it():
    z = np.zeros((3001, 2500))
    z[:10] = np.nan  # a nodata strip
    f = of.FieldModel.from_arrays(z, np.full(z.shape, 2), cell_size=1.0)
    zs, lc, k, (left, right, bottom, top) = display_grid(f)
    assert k == 5 and max(zs.shape) <= MAP_SAMPLES  # ceil(3001 / 640) = 5: block centres 2, 7, ... 2997
    assert zs.shape == (600, 500) and lc.shape == zs.shape
    assert np.shares_memory(zs, f.elevation)  # a view, no copy
    # the samples' codes, looked up: the whole-grid landcover is never made
    assert "landcover" not in f._lazy and lc.size == zs.size and np.array_equal(lc, f.landcover[2::5, 2::5])
    assert np.isnan(zs[:2]).all() and np.isfinite(zs[2:]).all()
    fl, fb, fr, ft = f.bounds
    assert (left, top) == (fl, ft) and right == fl + 500 * 5 and bottom == ft - 600 * 5  # the last, partial block is not drawn


def test_a_small_raster_is_drawn_cell_for_cell(tmp_path):
    f = of.datasets.synthetic_field(20, 30, cell_size=30.0, seed=2)
    zs, lc, k, extent = display_grid(f)
    assert k == 1 and zs.shape == (20, 30) and extent == (f.bounds[0], f.bounds[2], f.bounds[1], f.bounds[3])
    write_png(f, [], tmp_path / "m.png", title="t")
    assert (tmp_path / "m.png").read_bytes()[:4] == b"\x89PNG"
