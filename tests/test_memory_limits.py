"""The memory estimate under an address-space limit (``ulimit -v``, RLIMIT_AS), and the
landcover read into the DEM's grid without its full resolution in memory.

Regression tests of issue 25, item 6: ``ulimit -v 800000`` was ignored (ENOMEM in
``lazy_zeros``, exit 1), ``ulimit -v 300000`` gave a 48-line llvmlite traceback, and a
100x100 DEM beside a 20000² landcover peaked at 1.73 GB.
"""

from __future__ import annotations

import resource
import subprocess
import sys

import numpy as np
import pytest
import rasterio
from affine import Affine

import ompl_field as of
from conftest import run_cli


def _limited(kib):
    """A ``preexec_fn`` setting the child's soft address-space limit to ``kib`` KiB."""

    def set_limit():
        hard = resource.getrlimit(resource.RLIMIT_AS)[1]
        resource.setrlimit(resource.RLIMIT_AS, (kib * 1024, hard))

    return set_limit


def _write(path, n, dtype, fill, cell, rows_per_block=1024):
    """An n x n tiled, deflate-compressed GeoTIFF (small on disk) of ``fill(r0, r1)`` rows,
    written block by block (never whole in memory)."""
    with rasterio.open(path, "w", driver="GTiff", width=n, height=n, count=1, dtype=dtype, crs="EPSG:32616",
                       transform=Affine(cell, 0, 500000.0, 0, -cell, 4000000.0 + cell * n), compress="deflate",
                       tiled=True, blockxsize=256, blockysize=256) as dst:
        for r0 in range(0, n, rows_per_block):
            r1 = min(n, r0 + rows_per_block)
            dst.write(fill(r0, r1).astype(dtype), 1, window=((r0, r1), (0, n)))
    return path


@pytest.fixture(scope="module")
def big_pair(tmp_path_factory):
    """A 4000² DEM of 10 m cells (a gentle ramp) and its all-soil landcover: a query on it
    needs about 430 MB, far more than 800000 KiB of address space leaves beside the
    modules (about 475 MiB)."""
    d = tmp_path_factory.mktemp("big")
    n = 4000
    dem = _write(d / "dem.tif", n, "float32", lambda r0, r1: 100.0 + 0.001 * np.mgrid[r0:r1, 0:n][0], 10.0)
    lc = _write(d / "lc.tif", n, "uint8", lambda r0, r1: np.full((r1 - r0, n), 2), 10.0)
    return dem, lc


@pytest.fixture(scope="module")
def bigger_pair(tmp_path_factory):
    """As ``big_pair``, 6000² (a query needs about 1 GB: more than the address space left
    beside the modules, whatever they map)."""
    d = tmp_path_factory.mktemp("bigger")
    n = 6000
    dem = _write(d / "dem.tif", n, "float32", lambda r0, r1: 100.0 + 0.001 * np.mgrid[r0:r1, 0:n][0], 10.0)
    lc = _write(d / "lc.tif", n, "uint8", lambda r0, r1: np.full((r1 - r0, n), 2), 10.0)
    return dem, lc


def _plan(dem, lc, *extra, kib=None, code=None):
    """``ompl-field plan`` on the pair from near one corner to near the other, under a
    limit of ``kib`` KiB; ``code``: Python run instead of the console script first."""
    import subprocess

    args = ["plan", "--dem", dem, "--landcover", lc, "--start", "500100,4000100", "--goal", "519000,4019000",
            *extra]
    if code is None:
        return run_cli(*args, preexec_fn=_limited(kib) if kib else None)
    return subprocess.run([sys.executable, "-c", code + "\nfrom ompl_field.cli import entry\nentry()", *map(str, args)],
                          capture_output=True, text=True, timeout=300, preexec_fn=_limited(kib) if kib else None)


def test_address_space_limit_refuses_up_front_naming_what_would_fit(big_pair):
    # before: exit 1 with "internal error: MemoryError" or ENOMEM from lazy_zeros
    r = _plan(*big_pair, kib=800000)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "a 4000x4000 grid of 10 m cells needs about" in lines[0], lines[0]
    assert "under the address-space limit (ulimit -v) of 781 MiB" in lines[0], lines[0]
    assert "would fit" in lines[0] and "ulimit -v " in lines[0], lines[0]


@pytest.mark.parametrize("kib", [100000, 300000])  # below what the modules map; numba's LLVM failing to load
def test_address_space_too_small_to_start_is_one_line(tif_pair, kib):
    # before (300000): a 48-line llvmlite traceback, exit 1
    r = _plan(*tif_pair, kib=kib)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith("ompl-field: error: the address-space limit (ulimit -v) of "), lines[0]
    assert "is too small to start" in lines[0], lines[0]


def test_memory_error_while_allocating_is_one_line(bigger_pair):
    """An allocation refused after the estimate let the grid through (the estimate told
    to see all the memory in the world) is one line naming the limit, exit 2."""
    # before: exit 1, "internal error: OSError: [Errno 12] Cannot allocate memory" / MemoryError
    r = _plan(*bigger_pair, kib=800000, code="import ompl_field.memory as M\nM.available_memory_bytes = lambda: 2**62")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith("ompl-field: error: out of memory ("), lines[0]
    assert "the address-space limit (ulimit -v) of 781 MiB" in lines[0], lines[0]


@pytest.fixture(scope="module")
def huge_landcover(tmp_path_factory):
    """A 100x100 DEM of 200 m cells and a 16000² uint8 landcover of 1.25 m cells over the
    same 20 km square (256 MB in memory, under 1 MB on disk): class 2 (soil), with the
    column blocks of 1000 source cells from the eighth on class 3 (sand)."""
    d = tmp_path_factory.mktemp("lc")
    dem = _write(d / "dem.tif", 100, "float32", lambda r0, r1: 100.0 + 0.01 * np.mgrid[r0:r1, 0:100][1], 200.0)

    def classes(r0, r1):
        out = np.full((r1 - r0, 16000), 2)
        out[:, 8000:] = 3
        return out

    lc = _write(d / "lc.tif", 16000, "uint8", classes, 1.25)
    return dem, lc


def test_large_landcover_plans_under_a_limit_the_full_read_exceeds(huge_landcover):
    # before: the landcover read whole (256 MB) and copied to int16 (512 MB) beside the
    # modules' ~600 MiB: MemoryError under 1000000 KiB; now it is read into the DEM's grid
    r = _plan(*huge_landcover, kib=1000000)
    assert r.returncode == 0, r.stderr
    assert "field " in r.stdout and "energy-astar" in r.stdout


def test_large_landcover_is_read_into_the_dem_grid(huge_landcover):
    """The landcover on the DEM's grid (nearest: each cell the class at its centre), and
    no array of the source's size made while reading it."""
    import tracemalloc

    dem, lc = huge_landcover
    of.FieldModel.from_files(dem, lc)  # imports and kernels out of the way
    tracemalloc.start()
    try:
        f = of.FieldModel.from_files(dem, lc)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 4_000_000, peak  # the source whole would be 256 MB; the grid's arrays are 10,000 cells
    # cell column c covers source columns 160c .. 160c + 159: class 3 from source column 8000 on
    expected = np.where(np.arange(100) >= 50, 3, 2)
    assert (f.landcover == expected[None, :]).all()


@pytest.fixture(scope="module")
def tour_pair(tmp_path_factory):
    """A 2000² DEM of 10 m cells (a gentle ramp), its all-soil landcover and four targets
    near its corners: plan's estimate (about 103 MiB) fits under 1000000 KiB beside the
    modules; a tour's stored move costs and leg searches (about 320 MiB more) do not."""
    d = tmp_path_factory.mktemp("tour")
    n = 2000
    dem = _write(d / "dem.tif", n, "float32", lambda r0, r1: 100.0 + 0.001 * np.mgrid[r0:r1, 0:n][0], 10.0)
    lc = _write(d / "lc.tif", n, "uint8", lambda r0, r1: np.full((r1 - r0, n), 2), 10.0)
    targets = d / "t.csv"
    targets.write_text("name,x,y\nA,500100,4000100\nB,519000,4019000\nC,500100,4019000\nD,519000,4000100\n")
    return dem, lc, targets


def test_tour_is_refused_with_its_estimate_when_it_cannot_fit(tour_pair):
    # before: the tour's searches ran into the limit (exit 1, MemoryError / ENOMEM)
    dem, lc, targets = tour_pair
    r = run_cli("tour", "--dem", dem, "--landcover", lc, "--targets", targets, preexec_fn=_limited(1000000))
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "a tour on the 2000x2000 grid of 10 m cells needs about" in lines[0], lines[0]
    assert "under the address-space limit (ulimit -v) of 977 MiB" in lines[0], lines[0]
    assert "--cell-size" in lines[0] and "would fit" in lines[0], lines[0]


@pytest.mark.parametrize("costs", ["lattice", "field"])
def test_tour_memory_estimate_covers_the_leg_searches(monkeypatch, costs):
    """The estimate of a tour's leg searches (two at once, as on two processors) covers
    what they allocate (tracemalloc, the stores as np.zeros), and is not far above it."""
    import tracemalloc

    import ompl_field.search_store as S
    import ompl_field.tours as T
    from ompl_field.memory import tour_memory_bytes

    monkeypatch.setattr(S, "LAZY_ZEROS_MIN_BYTES", 1 << 62)
    monkeypatch.setattr(T, "leg_costs", lambda field: costs)
    monkeypatch.setattr(T.os, "cpu_count", lambda: 2)
    n = 300
    f = of.datasets.synthetic_field(n, n, cell_size=30.0, seed=5, relief_m=200.0, smooth=10)
    cells = np.argwhere(f.passable)
    targets = {f"t{i}": tuple(f.cell_to_world(*cells[j])) for i, j in
               enumerate(np.linspace(0, len(cells) - 1, 4).astype(int))}
    # the kernels compiled (or read from numba's cache, which allocates too) on a twin of the
    # field, so that the same variants run: a first run's compilation is not the searches' memory
    twin = of.datasets.synthetic_field(n, n, cell_size=30.0, seed=6, relief_m=200.0, smooth=10)
    tc = np.argwhere(twin.passable)
    T.leg_matrix(twin, "medium", {f"t{i}": tuple(twin.cell_to_world(*tc[j])) for i, j in
                                  enumerate(np.linspace(0, len(tc) - 1, 4).astype(int))})
    f.z_filled, f.passable  # the field's own arrays, counted with the field
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        T.leg_matrix(f, "medium", targets)  # a new field: its lattice is built here
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    est = tour_memory_bytes(n, n, 2, costs == "lattice")
    assert peak <= est <= 2.0 * peak, (peak, est)


def test_campaign_workers_are_refused_when_their_queries_cannot_fit(tmp_path, monkeypatch):
    """Each of a local campaign's workers at once holds a field and a query beside its
    processes: refused at the start, naming how many would fit, when they cannot."""
    import ompl_field.memory as mem
    from ompl_field.benchmark.campaign import run_campaign

    f = of.datasets.synthetic_field(40, 40, cell_size=30.0, seed=3)
    f.to_geotiffs(tmp_path / "dem.tif", tmp_path / "lc.tif")
    cells = np.argwhere(f.passable)
    (s, g) = (f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1]))
    cfg = tmp_path / "campaign.toml"
    cfg.write_text(f'seed = 1\nruns = 1\ntime_limits = [0.5]\nplanners = ["EnergyAStar"]\n'
                   f'[fields.syn]\ndem = "dem.tif"\nlandcover = "lc.tif"\n'
                   f'[problems.diag]\nfield = "syn"\nstart = [{s[0]}, {s[1]}]\ngoal = [{g[0]}, {g[1]}]\n')
    per = mem.query_memory_bytes(40, 40) + mem.CAMPAIGN_SLOT_BYTES
    monkeypatch.setattr(mem, "_available_physical", lambda: int(1.5 * per))  # room for one worker, not three
    with pytest.raises(of.FieldError, match=r"3 campaign workers at once, each planning on its 40x40 grid, need about "
                                            r".* but only .* is available; 1 worker at once would fit \(--workers 1\)"):
        run_campaign(cfg, workers=3)


STORE_GUARD = ("import sys, ompl_field.memory as M, ompl_field.search_store as S; S.STORE_CHECK_MIN_BYTES = 0; "
               "M.available_memory_bytes = lambda: 200 << 10; from ompl_field.cli import entry; "
               "sys.argv[0] = 'ompl-field'; entry(sys.argv[1:])")


def test_a_heading_search_that_outgrows_the_memory_is_one_line(tmp_path):
    """The search over (cell, heading) maps its stores lazily and doubles its sparse table as
    it goes: with the turning model's 16 primitives a cell at 1 m, a 10000² query that must
    turn grew to 22.6 GB and was ended by the kernel's OOM killer (examples/benchmark_large.py
    --obstacle lake). Each growth is now checked against the memory available first; here
    the memory available is made 200 KiB (the grid itself fits in it), and a 2 m hairpin
    that needs the heading search is one line, exit 2 (before: planned, exit 0)."""
    n = 60
    z, lc = np.zeros((n, n)), np.full((n, n), 2)
    lc[n // 3, : n - n // 4] = 6
    lc[2 * n // 3, n // 4:] = 6
    f = of.FieldModel.from_arrays(z, lc, 2.0, crs="EPSG:32616")
    f.to_geotiffs(tmp_path / "d.tif", tmp_path / "l.tif")
    a, b = f.cell_to_world(5, 5), f.cell_to_world(n - 5, n - 5)
    p = subprocess.run([sys.executable, "-c", STORE_GUARD, "plan", "--dem", str(tmp_path / "d.tif"), "--landcover",
                        str(tmp_path / "l.tif"), "--start", f"{a[0]},{a[1]}", "--goal", f"{b[0]},{b[1]}"],
                       capture_output=True, text=True, timeout=300)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    assert lines[0].startswith("ompl-field: error: out of memory") and "(cell, heading) states" in lines[0]
