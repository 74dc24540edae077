"""The demo field's disk cache (``datasets.CACHE_ENV``): a later process reads the field
its predecessor built instead of reprojecting matplotlib's sample again, and gets the
very same field. The cache holds data, never code: a file planted under its name (a
pickle that would run code) is not executed, and its folder is the user's alone."""

import os
import subprocess
import sys

import numpy as np
import pytest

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
    assert len(list(tmp_path.glob("jacksboro-90m-*.npz"))) == 1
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


_MARKER_PICKLE = """
import os, pickle, sys
class Boom:
    def __reduce__(self):
        return (os.system, ("touch " + sys.argv[2],))
open(sys.argv[1], "wb").write(pickle.dumps(Boom()))
"""


@pytest.mark.parametrize("name", ["old", "new"])
def test_a_planted_pickle_is_never_executed(tmp_path, name):
    """Issue 25, 10: a pickle planted under the cache file's name (the earlier ``.pickle``
    one, or the ``.npz`` one) would create a marker file when unpickled; the demo loads
    (built again, with a warning for the bad ``.npz``) and the marker does not exist."""
    import ompl_field.datasets as d

    cache = tmp_path / "cache"
    cache.mkdir(mode=0o700)
    path, prefix = d._demo_cache_path(cache, 90.0)
    # the earlier layout's name: the same prefix, the key the earlier code made, .pickle
    target = path if name == "new" else path.with_suffix(".pickle")
    marker = tmp_path / "pwned"
    subprocess.run([sys.executable, "-c", _MARKER_PICKLE, str(target), str(marker)], check=True)
    env = {**os.environ, "OMPL_FIELD_CACHE": str(cache)}
    p = subprocess.run([sys.executable, "-m", "ompl_field.cli", "plan", "--demo", "--start", "A", "--goal", "B"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    assert not marker.exists()
    if name == "new":
        assert "not a valid cache file" in p.stderr and p.stderr.count("\n") == 1, p.stderr
    back = d._demo_cache_path(cache, 90.0)[0]
    with np.load(back, allow_pickle=False) as npz:  # rebuilt as data
        assert "meta" in npz.files


def test_the_cache_folder_is_the_users_alone(tmp_path, monkeypatch):
    """Issue 25, 10: the folder the cache makes is 0700; one that others can write to is
    not used (nothing read from it or written into it)."""
    import stat

    import ompl_field.datasets as d

    monkeypatch.setenv("OMPL_FIELD_CACHE", str(tmp_path / "made" / "here"))
    d._demo_to_disk(300.0, d._demo_built(300.0))
    made = tmp_path / "made" / "here"
    assert stat.S_IMODE(made.stat().st_mode) == 0o700
    (f,) = made.iterdir()
    assert stat.S_IMODE(f.stat().st_mode) == 0o666 & ~_umask()
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    monkeypatch.setenv("OMPL_FIELD_CACHE", str(shared))
    d._demo_to_disk(300.0, d._demo_built(300.0))
    assert list(shared.iterdir()) == []
    f.rename(d._demo_cache_path(shared, 300.0)[0])  # a valid file in it is not read either
    assert d._demo_from_disk(300.0) is None


def _umask():
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@pytest.mark.parametrize("damage", ["dtype", "shape", "content", "meta"])
def test_a_damaged_cache_file_is_rebuilt(tmp_path, monkeypatch, damage):
    """A cache file whose arrays have another dtype or shape, whose content does not match
    its fingerprint, or whose JSON is not of this format, is refused (and so built again)."""
    import json

    import ompl_field.datasets as d

    monkeypatch.setenv("OMPL_FIELD_CACHE", str(tmp_path))
    d._demo_to_disk(300.0, d._demo_built(300.0))
    path = d._demo_cache_path(tmp_path, 300.0)[0]
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    if damage == "dtype":
        arrays["_elevation"] = arrays["_elevation"].astype(np.float64)
    elif damage == "shape":
        arrays["_class_index"] = arrays["_class_index"][:-1]
    elif damage == "content":
        arrays["_elevation"] = arrays["_elevation"] + np.float32(1.0)
    else:
        meta = json.loads(arrays["meta"].tobytes())
        meta["format"] = 0
        arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    assert d._demo_from_disk(300.0) is None
