"""Cost surfaces against their peers, in one run (JSON lines; ratios are ours / theirs).

1. ``isotropic``: the whole surface from one source (the centre) on an isotropic friction
   grid U(1, 10) of ``--grid`` cells a side (default 2048), 8-connected, a move costing
   ``(w_p + w_q) / 2 * length``: ``ompl_field.search_sweep.grid_sweep`` against scikit-image's
   ``MCP_Geometric(...).find_costs`` and xarray-spatial's ``cost_distance``, in this
   process (the kernels warmed up first), best of ``--runs``; the largest relative
   difference of their costs from ours.
2. ``tile``: the whole cumulative surface from one source on the seeded 3601² tile of
   ``benchmark_grass.py`` (30 m), whole processes: ``ompl-field reach --dem --landcover
   --source X,Y --out surface.tif --no-turning`` (r.walk has no turning rule; also one run
   with the turning rules, the default) against GRASS ``r.walk`` (no stop point; the
   coefficients of ``benchmark_grass.py --grass-model closest``) + ``r.out.gdal`` to a
   GeoTIFF in one ``grass -c dem.tif LOC --exec`` process tree: wall seconds and peak RSS.
3. ``budget``: ``reach --budget`` at a quarter of the tile's largest cost (from 2.): its
   time against the whole surface's, beside the share of the cells it reaches.

    python examples/benchmark_reach.py [--grid 2048] [--size 3601] [--runs 1] [--keep DIR]
                                       [--skip isotropic,tile]

Needs scikit-image and xarray-spatial (``pip install scikit-image xarray-spatial``) for 1.
and GRASS GIS (``apt-get install grass-core``) for 2.; a missing peer is reported as
``skipped``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from benchmark_grass import (GRASS_MODELS, check, emit, make_tile, mapcalc_friction, pick_points,  # noqa: E402
                             tile_shape, timed)


def best_of(fn, runs: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def isotropic(n: int, runs: int) -> dict:
    from ompl_field.search_sweep import grid_sweep

    rng = np.random.default_rng(30)
    w = rng.uniform(1.0, 10.0, (n, n)).astype(np.float32)
    src = (n // 2, n // 2)
    grid_sweep(w[:64, :64].copy(), (32, 32))  # numba's compile or cache load, not timed
    t_ours, (ours, _) = best_of(lambda: grid_sweep(w, src), runs)
    out: dict = {"bench": "reach-isotropic", "grid": n, "cells": n * n, "ours_s": t_ours, "runs": runs}
    w64 = w.astype(np.float64)
    try:
        from skimage.graph import MCP_Geometric

        def mcp():
            m = MCP_Geometric(w64, fully_connected=True)
            return m.find_costs([src])[0]

        t_mcp, c_mcp = best_of(mcp, runs)
        import skimage

        out["mcp"] = {"version": skimage.__version__, "seconds": t_mcp, "speedup": t_mcp / t_ours,
                      "max_rel_diff": float(np.max(np.abs(c_mcp - ours) / np.maximum(ours, 1e-12))),
                      "target_speedup": 4.0}
    except ImportError as exc:
        out["mcp"] = {"skipped": str(exc)}
    try:
        import xarray as xr
        import xrspatial
        from xrspatial import cost_distance

        ys, xs = np.arange(n)[::-1].astype(np.float64), np.arange(n).astype(np.float64)
        target = np.zeros((n, n), dtype=np.float32)
        target[src] = 1.0
        raster = xr.DataArray(target, coords={"y": ys, "x": xs}, dims=("y", "x"))
        friction = xr.DataArray(w, coords={"y": ys, "x": xs}, dims=("y", "x"))
        small = raster[:64, :64].copy()
        small[:] = 0
        small[32, 32] = 1
        cost_distance(small, friction[:64, :64])  # its numba compile, not timed
        t_xs, c_xs = best_of(lambda: cost_distance(raster, friction).values, runs)
        out["xarray_spatial"] = {"version": xrspatial.__version__, "seconds": t_xs, "speedup": t_xs / t_ours,
                                 "max_rel_diff": float(np.nanmax(np.abs(c_xs - ours) / np.maximum(ours, 1e-12))),
                                 "target_speedup": 2.0}
    except ImportError as exc:
        out["xarray_spatial"] = {"skipped": str(exc)}
    return out


def grass_surface_job(dem: Path, lc: Path, a, out: Path, friction: dict) -> str:
    m = GRASS_MODELS["closest"]
    return "\n".join([
        "set -e",
        f"r.in.gdal input='{dem}' output=dem",
        f"r.in.gdal input='{lc}' output=lc",
        f"g.region raster=dem && r.mapcalc expression='{mapcalc_friction(friction)}'",
        f"r.walk elevation=dem friction=friction output=cost outdir=dir start_coordinates={a[0]!r},{a[1]!r} "
        f"walk_coeff={m['walk_coeff']} slope_factor={m['slope_factor']} lambda={m['lambda']}",
        f"r.out.gdal -f input=cost output='{out}' format=GTiff type=Float32 createopt=COMPRESS=DEFLATE",
    ]) + "\n"


def tile(size: int, keep: Path | None, skip_grass: bool) -> None:
    """Part 2 and 3, each record emitted as soon as it is measured."""
    from ompl_field.friction import load_friction

    friction = load_friction("paper")
    with tempfile.TemporaryDirectory(prefix="bench-reach-") as tmp:
        tmp = Path(tmp)
        d = keep or tmp / "tile"
        d.mkdir(parents=True, exist_ok=True)
        dem, lc = d / "dem.tif", d / "lc.tif"
        if not (dem.exists() and lc.exists() and tile_shape(dem) == (size, size)):
            make_tile(size, d)
        a, _ = pick_points(dem, lc, friction)
        exe = shutil.which("ompl-field") or "ompl-field"
        base = [exe, "reach", "--dem", str(dem), "--landcover", str(lc), f"--source={a[0]!r},{a[1]!r}", "--json"]

        def ours(extra: list, name: str) -> dict:
            rec = timed(base + ["--out", str(tmp / f"{name}.tif")] + extra, tmp / f"{name}.out", tmp / f"{name}.err")
            check(rec, f"ompl-field reach {' '.join(extra)}", tmp / f"{name}.err")
            rec["result"] = {k: v for k, v in json.loads((tmp / f"{name}.out").read_text()).items()
                             if k in ("cells_reached", "cells", "max_cost", "seconds", "expansions", "status")}
            return rec

        ours(["--no-turning"], "warm")  # numba's cache, the page cache
        cells = ours(["--no-turning"], "cells")
        emit({"bench": "reach-tile-ours", "no_turning": cells})
        heading = ours([], "heading")
        emit({"bench": "reach-tile-ours", "turning": heading})
        rec: dict = {"bench": "reach-tile", "size": size, "cells": size * size, "source": list(a),
                     "ours_no_turning": cells, "ours_turning": heading}
        grass = shutil.which("grass")
        if grass is None or skip_grass:
            rec["grass"] = {"skipped": "grass not on PATH (apt-get install grass-core)" if grass is None else "--skip"}
        else:
            job = tmp / "job.sh"
            job.write_text(grass_surface_job(dem, lc, a, tmp / "grass.tif", friction))
            loc = tmp / "grassdata" / "loc"
            loc.parent.mkdir()
            g = timed([grass, "-c", str(dem), str(loc), "--exec", "sh", str(job)], tmp / "grass.out", tmp / "grass.err")
            check(g, "grass --exec", tmp / "grass.err")
            v = subprocess.run([grass, "--version"], capture_output=True, text=True)
            g["version"] = next((ln.strip() for ln in (v.stdout + v.stderr).splitlines() if ln.startswith("GRASS")), "")
            rec["grass"] = g
            rec["ratio_time_no_turning"] = cells["wall_s"] / g["wall_s"]
            rec["ratio_memory_no_turning"] = cells["peak_rss_mb"] / g["peak_rss_mb"]
            rec["ratio_time_turning"] = heading["wall_s"] / g["wall_s"]
            rec["ratio_memory_turning"] = heading["peak_rss_mb"] / g["peak_rss_mb"]
            rec["target"] = {"ratio_time": 0.5, "ratio_memory": 1.0}
        emit(rec)
        quarter = cells["result"]["max_cost"] / 4
        part = ours(["--no-turning", "--budget", repr(quarter)], "budget")
        emit({"bench": "reach-budget", "budget_j": quarter, "whole": cells, "budget": part,
                        "time_share": part["result"]["seconds"] / cells["result"]["seconds"],
                        "wall_share": part["wall_s"] / cells["wall_s"],
                        "cells_share": part["result"]["cells_reached"] / cells["result"]["cells_reached"]})


def main() -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--grid", type=int, default=2048, help="isotropic grid side (default 2048)")
    ap.add_argument("--size", type=int, default=3601, help="tile side (default 3601)")
    ap.add_argument("--runs", type=int, default=1, help="runs of the in-process sweeps, best kept (default 1)")
    ap.add_argument("--keep", type=Path, default=None, help="keep (and reuse) the tile's GeoTIFFs in this folder")
    ap.add_argument("--skip", default="", help="comma list of parts to skip: isotropic, tile, grass")
    args = ap.parse_args()
    skip = {s.strip() for s in args.skip.split(",") if s.strip()}
    if "isotropic" not in skip:
        emit(isotropic(args.grid, args.runs))
    if "tile" not in skip:
        tile(args.size, args.keep, "grass" in skip)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
