"""The benchmark scripts of issue 11 run and report what they measure (their figures are
never asserted: benchmarks are not timed tests).

- ``examples/benchmark_large.py``: its LiDAR-like generator (strips that join without
  seams, landcover by the rules of ``datasets.landcover_from_terrain``), one small run end
  to end, and a memory refusal reported as a result;
- ``examples/benchmark_grass.py --profile``: the CLI's ``OMPL_FIELD_PROFILE`` hook it
  relies on writes a profile of the command's thread;
- ``examples/benchmark_kernel.py``: one round on a small grid and the demo, each search
  once, every row with the costs that must agree.
"""

import json
import os
import pstats
import subprocess
import sys
from pathlib import Path

import numpy as np

from conftest import run_cli

EX = Path(__file__).resolve().parents[1] / "examples"
sys.path.insert(0, str(EX))

import benchmark_large as BL  # noqa: E402


def test_landcover_strip_is_the_datasets_rule():
    """One strip holding the whole raster, with the exact percentiles: the very classes
    landcover_from_terrain gives (the oracle)."""
    from ompl_field.datasets import landcover_from_terrain

    rng = np.random.default_rng(5)
    layers = [BL._coarse_layer(rng, 120, 25.0, 1.5, 30.0)]
    z = BL.dem_strip(layers, 0, 0, 120, 120)
    lo, hi = np.percentile(z.astype(float), [3, 92])
    got = BL.landcover_strip(z, 0, 120, lo, hi, 0)
    assert got.dtype == np.uint8
    np.testing.assert_array_equal(got, landcover_from_terrain(z.astype(float), BL.CELL))


def test_generated_tiles_join_without_seams(tmp_path, monkeypatch):
    """Made in strips of 16 rows or of 512: the same DEM's landcover (the margins make a
    strip's slopes those of the whole raster) and a DEM whose strips are each what
    ``dem_strip`` makes alone (seeded by the strip)."""
    import rasterio

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    BL.make(40, tmp_path / "a", seed=2)
    with rasterio.open(tmp_path / "a" / "dem.tif") as s:
        z = s.read(1)
    with rasterio.open(tmp_path / "a" / "lc.tif") as s:
        lc_whole = s.read(1)
    assert z.dtype == np.float32 and z.shape == (40, 40) and set(np.unique(lc_whole)) <= set(range(1, 7))
    monkeypatch.setattr(BL, "STRIP", 16)
    BL.make(40, tmp_path / "b", seed=2)
    with rasterio.open(tmp_path / "b" / "lc.tif") as s:
        lc_strips = s.read(1)
    with rasterio.open(tmp_path / "b" / "dem.tif") as s:
        z_strips = s.read(1)
    rng = np.random.default_rng(2)
    layers = [BL._coarse_layer(rng, 40, 250.0, 2.0, 150.0), BL._coarse_layer(rng, 40, 25.0, 1.5, 8.0),
              BL._coarse_layer(rng, 40, 5.0, 1.0, 0.5)]
    np.testing.assert_array_equal(z_strips[16:32], BL.dem_strip(layers, 2, 16, 32, 40))
    # the same percentiles and slopes: only the DEM's noise differs between the two makes,
    # so compare strip-made landcover with the whole-strip rule on the strip-made DEM
    lo, hi = np.percentile(np.concatenate([z_strips[r:r + 16][::10, ::10].ravel() for r in (0, 16, 32)]), [3, 92])
    np.testing.assert_array_equal(lc_strips, BL.landcover_strip(z_strips, 0, 40, lo, hi, 0))


def test_benchmark_large_runs_end_to_end(tmp_path):
    p = subprocess.run([sys.executable, str(EX / "benchmark_large.py"), "--size", "64", "--keep", str(tmp_path),
                        "--no-warmup", "--breakdown"], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    recs = [json.loads(ln) for ln in p.stdout.splitlines()]
    assert [r["bench"] for r in recs] == ["large-lidar-make", "large-lidar", "large-lidar-breakdown"]
    br = recs[-1]
    # the search over cells is a relaxation of the turning lattice: never dearer
    assert br["cells"]["energy_j"] <= br["turning"]["energy_j"] * (1 + 1e-12)
    assert br["turning_over_cells_energy"] >= 1.0 - 1e-12 and 0.0 < br["heading_states_expanded_share"] <= 1.0
    assert br["heading_expansions"] == br["turning"]["expansions"] - br["turning"].get("cost_to_go_expansions", 0)
    r = recs[-2]
    assert r["status"] == "ok" and r["energy_j"] > 0 and r["size"] == 64, r
    assert r["target"] == {"wall_s": 120.0, "peak_rss_gb": 6.0}
    assert {"wall_s", "peak_rss_gb", "cpu_s", "meets_target", "refusal"} <= set(r)
    assert r["turn_violations"] == 0 and r["slope_violations"] == 0


def test_benchmark_kernel_runs_in_turn_and_its_searches_agree():
    p = subprocess.run([sys.executable, str(EX / "benchmark_kernel.py"), "--sizes", "48", "--rounds", "1"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    iso, demo, tight = (json.loads(ln) for ln in p.stdout.splitlines())
    assert (iso["bench"], iso["n"], iso["rounds"], demo["bench"], tight["bench"]) == (
        "isotropic", 48, 1, "demo-30m", "demo-30m-binding-turns")
    assert iso["cube_same_cost"] and iso.get("same_cost_as_mcp", True)
    # with or without the relaxation, the heading search finds the same least energy;
    # without headings it can only be cheaper, and the binding table only dearer
    assert abs(demo["full_heading_cost_j"] - demo["heading_cost_j"]) <= 1e-9 * demo["heading_cost_j"]
    assert abs(tight["cost_without_relaxation_j"] - tight["cost_j"]) <= 1e-9 * tight["cost_j"]
    assert demo["no_heading_cost_j"] <= demo["heading_cost_j"] * (1 + 1e-12) <= tight["cost_j"] * (1 + 1e-12)
    assert tight["full_heading_expansions"] > tight["no_heading_expansions"] > 0
    assert {"ratio_full_heading_vs_none", "ratio_full_vs_relaxation_on", "heading_s"} <= set(tight)


def test_benchmark_large_reports_a_memory_refusal(tmp_path):
    """The command's one-line refusal (exit 2) is the run's result, status "refused"."""
    d, a, b = _tiny_pair(tmp_path)
    out, err = tmp_path / "o", tmp_path / "e"
    res = run_cli("plan", "--dem", d / "dem.tif", "--landcover", d / "lc.tif", "--start", a, "--goal", b,
                  "--cell-size", "0.001")
    assert res.returncode == 2
    out.write_text(res.stdout)
    err.write_text(res.stderr)
    got = BL.outcome({"rc": res.returncode}, out, err)
    assert got["status"] == "refused" and got["energy_j"] is None
    assert got["refusal"].startswith("ompl-field: error: --cell-size 0.001: ") and "of memory" in got["refusal"]


def _tiny_pair(tmp_path):
    from conftest import corner_pair

    return corner_pair(tmp_path, 12, seed=1, relief_m=20.0)


def test_cli_writes_a_profile_of_the_command_thread(tmp_path):
    """OMPL_FIELD_PROFILE: the command runs in a worker thread and the process leaves with
    os._exit, so the CLI itself writes the profile (what benchmark_grass --profile reads)."""
    prof = tmp_path / "plan.prof"
    res = run_cli("plan", "--demo", "--start", "A", "--goal", "B", env={**os.environ, "OMPL_FIELD_PROFILE": str(prof)})
    assert res.returncode == 0, res.stderr
    names = {f"{Path(k[0]).name}:{k[2]}" for k in pstats.Stats(str(prof)).stats}
    assert "plan.py:run" in names and "planner.py:plan_configs" in names


def test_verbose_stage_lines(tmp_path):
    """-v logs each stage's start and its seconds (benchmark_grass --profile shows them with
    the RSS at each)."""
    res = run_cli("-v", "plan", "--demo", "--start", "A", "--goal", "B", "--out", tmp_path / "r.geojson")
    assert res.returncode == 0, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("ompl-field: ")]
    stages = [ln.split(": ", 1)[1] for ln in lines]
    assert [s.split(":")[0].removesuffix(" ...") for s in stages] == [
        "reading rasters", "reading rasters", "planning", "planning", "writing", "writing"], stages
    assert all(s.endswith(" ...") or s.endswith(" s") for s in stages)


def test_benchmark_points_avoid_small_islands(tmp_path):
    """The start nearest 10 % of the rows and columns lies in an 8x8-cell pocket walled off by
    water: benchmark_grass.pick_points takes the nearest cell of the largest region instead
    (before: the pocket's cell, and the benchmark ended on "no route")."""
    from benchmark_grass import pick_points
    from conftest import write_tif
    from ompl_field.friction import load_friction

    lc = np.full((40, 40), 2, np.uint8)
    lc[:9, 8] = 6
    lc[8, :9] = 6
    write_tif(tmp_path / "dem.tif", np.full((40, 40), 100.0, np.float32))
    write_tif(tmp_path / "lc.tif", lc)
    (ax, ay), _ = pick_points(tmp_path / "dem.tif", tmp_path / "lc.tif", load_friction("paper"))
    col, row = int((ax - 500000.0) // 10), int((4000400.0 - ay) // 10)
    assert lc[row, col] == 2 and not (row < 8 and col < 8), (row, col)


def test_benchmark_overhead_reports_every_phase_of_its_runs():
    """``examples/benchmark_overhead.py``: every run's logged time and every phase, none
    negative (the figures themselves are not asserted)."""
    p = subprocess.run([sys.executable, str(EX / "benchmark_overhead.py"), "--problems", "A-B", "--runs", "1",
                        "--time", "0.1", "--planners", "RRTstar"], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    out = json.loads([ln for ln in p.stdout.splitlines() if ln.startswith("{")][-1])
    assert out["runs"] == 1 and len(out["logged_times_s"]) == 1 and len(out["cpp_reference_times_s"]) == 4
    phases = ("imports", "first_kernel_load", "setup_properties", "run_checks", "scoring", "log_and_db")
    assert all(out[k] >= 0 for k in phases)
    assert min(out["logged_times_s"] + out["cpp_reference_times_s"]) > 0


def test_benchmark_sampler_callbacks_runs_both_paths_alike():
    # the compiled and the numpy path of a straight motion: both solve, the same cost per motion
    p = subprocess.run([sys.executable, str(EX / "benchmark_sampler_callbacks.py"), "--time", "0.2", "--cells", "900",
                        "--planners", "RRTstar"], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    recs = [json.loads(ln) for ln in p.stdout.splitlines() if ln.startswith("{")]
    one, slow, fast, summary = recs
    assert one["measurement"] == "one_motion" and one["compiled_us"] > 0 and one["numpy_us"] > 0
    assert (slow["path"], fast["path"]) == ("numpy", "compiled")
    assert slow["motion_cost_calls"] > 0 and fast["motion_cost_calls"] > 0 and summary["planner"] == "RRTstar"
