"""The demo field's disk cache (``datasets.CACHE_ENV``): a later process reads the field
its predecessor built instead of reprojecting matplotlib's sample again, and gets the
very same field."""

import os
import subprocess
import sys

import numpy as np

CHILD = r"""
import json, sys
import ompl_field.datasets as d
f = d.demo_field(90.0)
pts = d.demo_points(f)
f.z_filled  # what a plan reads (slopes, the search's elevations)
from ompl_field.crs import field_crs_label
out = {"matplotlib": "matplotlib" in sys.modules, "scipy.ndimage": "scipy.ndimage" in sys.modules,
       "fingerprint": f.fingerprint, "points": pts, "bounds": list(f.bounds),
       "labels": [field_crs_label(f), field_crs_label(f, "source_crs")]}
out["rasterio"] = any(m in sys.modules for m in ("rasterio", "affine"))  # what plan --demo reads needs neither
out["crs"], out["transform"] = f.crs.to_wkt(), list(f.transform)[:6]  # made on first use
print(json.dumps(out))
"""


def _child(cache):
    import json

    env = {**os.environ, "OMPL_FIELD_CACHE": str(cache)}
    p = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def test_a_later_process_reads_the_demo_field_from_disk(tmp_path):
    first = _child(tmp_path)
    assert first["matplotlib"]  # built: the sample file reprojected
    assert len(list(tmp_path.glob("jacksboro-90m-*.pickle"))) == 1
    second = _child(tmp_path)
    assert not second["matplotlib"] and not second["scipy.ndimage"]  # read back, points too
    assert not second["rasterio"] and second["labels"] == ["EPSG:32616", "EPSG:32616"]
    for key in ("fingerprint", "points", "bounds", "labels", "crs", "transform"):
        assert second[key] == first[key], key


def test_the_disk_copy_is_the_built_field(tmp_path, monkeypatch):
    import ompl_field.datasets as d

    monkeypatch.setenv("OMPL_FIELD_CACHE", str(tmp_path))
    built = d._demo_built(300.0)
    built.z_filled
    d._demo_to_disk(300.0, built)
    back = d._demo_from_disk(300.0)
    assert back is not None and back is not built
    for name in ("elevation", "landcover", "friction", "passable", "z_filled"):
        np.testing.assert_array_equal(getattr(back, name), getattr(built, name))
        assert not getattr(back, name).flags.writeable
    np.testing.assert_array_equal(back.gradient[0], built.gradient[0])
    assert (back.fingerprint, back.crs, back.transform, back.name) == (built.fingerprint, built.crs, built.transform,
                                                                      built.name)


def test_cache_off_writes_nothing(tmp_path, monkeypatch):
    import ompl_field.datasets as d

    monkeypatch.setenv("OMPL_FIELD_CACHE", "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert d._cache_dir() is None
    d._demo_to_disk(300.0, d._demo_built(300.0))
    assert list(tmp_path.iterdir()) == []


def test_an_unreadable_cache_file_is_made_again(tmp_path, monkeypatch):
    import ompl_field.datasets as d

    monkeypatch.setenv("OMPL_FIELD_CACHE", str(tmp_path))
    path, _ = d._demo_cache_path(tmp_path, 300.0)
    path.write_bytes(b"not a pickle")
    assert d._demo_from_disk(300.0) is None
