"""``ompl-field reach`` and ``ompl-field matrix`` (issue 30), by subprocess."""

import json
import math

import numpy as np
import pytest
import rasterio

import ompl_field as of
from ompl_field.tours import leg_matrix

from conftest import corner_pair, run_cli


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    d = tmp_path_factory.mktemp("reach")
    d, a, b = corner_pair(d, 24, seed=11, relief_m=60.0)
    return d, a, b, of.FieldModel.from_files(d / "dem.tif", d / "lc.tif")


def _xy(text):
    return tuple(float(v) for v in text.split(","))


def _ring_area(r):
    a = np.asarray(r)
    return 0.5 * np.sum(a[:-1, 0] * a[1:, 1] - a[1:, 0] * a[:-1, 1])


def test_reach_writes_the_surface_its_directions_isochrones_and_map(pair, tmp_path):
    d, a, b, f = pair
    out = tmp_path / "s.tif"
    r = run_cli("reach", "--dem", d / "dem.tif", "--landcover", d / "lc.tif", f"--source={a}", f"--source={b}",
                "--budget", "4e7", "--out", out, "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.png", "s.tif", "s_direction.tif", "s_isochrones.geojson"]
    ref = of.cost_surface(f, "medium", [_xy(a), _xy(b)], budget=4e7)
    with rasterio.open(out) as src:
        assert src.dtypes[0] == "float32" and src.nodata == -1.0
        assert src.crs == f.crs and src.transform == f.transform and src.shape == f.shape
        got = src.read(1)
    fin = np.isfinite(ref.energy)
    assert np.array_equal(got != -1.0, fin) and info["cells_reached"] == int(fin.sum())
    np.testing.assert_array_equal(got[fin], ref.energy[fin].astype(np.float32))
    with rasterio.open(tmp_path / "s_direction.tif") as src:
        dirs = src.read(1)
    is_src = np.zeros(f.shape, dtype=bool)
    for x, y in ref.sources:
        is_src[f.world_to_cell(x, y)] = True
    assert np.array_equal(dirs >= 0, fin & ~is_src)  # every reached cell but the sources has its last move
    assert set(np.unique(dirs[dirs >= 0]) % 45) == {0.0}  # the 8 moves' azimuths
    gj = json.loads((tmp_path / "s_isochrones.geojson").read_text())
    assert [ft["properties"]["level"] for ft in gj["features"]] == [1e7, 2e7, 3e7, 4e7]
    for ft in gj["features"]:
        lev = ft["properties"]["level"]
        assert ft["properties"]["cells"] == int((fin & (ref.energy <= lev)).sum())
        for poly in ft["geometry"]["coordinates"]:
            assert _ring_area(poly[0]) > 0  # RFC 7946: outer rings counterclockwise
            lon, lat = np.asarray(poly[0]).T
            assert (-180 <= lon).all() and (lon <= 180).all() and (-90 <= lat).all() and (lat <= 90).all()


def test_reach_to_differs_from_from(pair, tmp_path):
    d, a, _, f = pair
    base = ["reach", "--dem", d / "dem.tif", "--landcover", d / "lc.tif", f"--source={a}"]
    assert run_cli(*base, "--out", tmp_path / "f.tif").returncode == 0
    assert run_cli(*base, "--to", "--out", tmp_path / "t.tif").returncode == 0
    with rasterio.open(tmp_path / "f.tif") as x, rasterio.open(tmp_path / "t.tif") as y:
        assert not np.array_equal(x.read(1), y.read(1))


@pytest.mark.parametrize("case,text", [
    ("budget0", "--budget must be a positive"),
    ("budget-", "--budget must be a positive"),
    ("impassable", "--source"),
    ("barrier", "not GeoJSON"),
    ("notif", "GeoTIFF"),
])
def test_reach_bad_input_is_one_line_exit_2_nothing_written(pair, tmp_path, case, text):
    d, a, _, f = pair
    args = ["reach", "--dem", d / "dem.tif", "--landcover", d / "lc.tif", "--out", tmp_path / "s.tif"]
    if case == "budget0":
        args += [f"--source={a}", "--budget", "0"]
    elif case == "budget-":
        args += [f"--source={a}", "--budget=-5"]
    elif case == "impassable":
        r, c = np.argwhere(~f.passable)[0]
        x, y = f.cell_to_world(r, c)
        args += [f"--source={x:.3f},{y:.3f}"]
    elif case == "barrier":
        p = tmp_path / "b.json"
        p.write_text("{oops")
        args += [f"--source={a}", "--barriers", p]
    else:
        args = args[:-1] + [tmp_path / "s.png", f"--source={a}"]
    before = sorted(p.name for p in tmp_path.iterdir())
    r = run_cli(*args)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith(("nanobind", " - ", "See"))]
    assert r.returncode == 2 and len(lines) == 1 and text in lines[0], r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_matrix_writes_energies_and_lengths_of_the_leg_matrix(pair, tmp_path):
    d, a, b, f = pair
    cells = np.argwhere(f.passable)
    mid = f.cell_to_world(*cells[len(cells) // 2])
    pts = {"a": _xy(a), "b": _xy(b), "m": (float(mid[0]), float(mid[1]))}
    p = tmp_path / "pts.csv"
    p.write_text("name,x,y\n" + "".join(f"{n},{x},{y}\n" for n, (x, y) in pts.items()))
    r = run_cli("matrix", "--dem", d / "dem.tif", "--landcover", d / "lc.tif", "--points", p,
                "--out", tmp_path / "m.csv", "--json")
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)
    ref = leg_matrix(f, "medium", pts)
    assert obj["names"] == ["a", "b", "m"]
    for i in range(3):
        for j in range(3):
            assert math.isclose(obj["energy_j"][i][j], ref.costs[i, j], rel_tol=1e-12, abs_tol=1e-9)
    assert obj["length_m"][0][1] > 0 and obj["length_m"][0][0] == 0
    rows = (tmp_path / "m.csv").read_text().splitlines()
    assert rows[0] == "from,to,energy_j,length_m" and len(rows) == 7
    assert json.loads((tmp_path / "m.json").read_text())["energy_j"] == obj["energy_j"]
    # the surface from a agrees with the matrix's row a
    s = of.cost_surface(f, "medium", [pts["a"]])
    for j, n in enumerate(["a", "b", "m"]):
        rr, cc = f.world_to_cell(*pts[n])
        assert math.isclose(s.energy[rr, cc], ref.costs[0, j], rel_tol=1e-9, abs_tol=1e-9)
