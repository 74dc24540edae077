"""One corner-to-corner query on a 10 km square of 1 m LiDAR-like DEM, as a whole process.

Issue 11's row: a 10000 x 10000 DEM at 1 m, one corner-to-corner query with the turning
rule, in at most 120 s and 6 GB peak on this 2-core 24 GB machine. The script writes (once,
seeded; reused from ``--keep``) a LiDAR-like DEM GeoTIFF of ``--size`` cells a side
(float32, 1 m, UTM 16N: rolling hills of ~150 m relief, 25 m-scale mounds and hollows of
a few metres, micro-relief of decimetres at ~10 m, and 1-2 m-scale roughness of 8 cm
(standard deviation) as a bare-earth LiDAR model shows) and a landcover GeoTIFF (uint8, the paper's classes 1..6 by the rules of
``ompl_field.datasets.landcover_from_terrain``, computed in strips so that generation
stays lean), then runs

    ompl-field plan --dem dem.tif --landcover lc.tif --start X,Y --goal X,Y --vehicle medium --json

from the passable cell nearest 5 % of the rows and columns to the one nearest 95 % (both
in the largest connected region of passable cells) as one process under ``/usr/bin/time``
(GNU time; a small launcher where it is missing, see ``benchmark_grass.timed``): wall
seconds, peak resident set size, CPU seconds. One untimed warm-up run first (numba's
on-disk cache, the page cache) unless ``--no-warmup``.

    python examples/benchmark_large.py [--size 10000] [--keep DIR] [--vehicle medium]
                                       [--runs 1] [--no-warmup] [--seed 0] [--obstacle lake] [--breakdown]

``--obstacle lake`` makes the route turn: it adds ``lc-lake.tif`` beside ``lc.tif``, the same
landcover with an elongated lake (water, impassable) across the diagonal at the centre,
and plans on it (the end points are picked on that landcover).

The turning rule at 1 m is the turning model's bend primitives (``ompl_field.turning``:
every 45 degree bend followed by a straight run of 0.83 times the minimum turning radius;
README, "The turning model at every cell size"). ``turns_allowed_deg`` in the output is
the paper's single-bend table at 1 m (``Vehicle.allowed_turns(1.0)``, path width 6 m),
which allows no turn at all for the medium vehicle and is no longer what the search uses.

Prints one JSON line per run: ``size``, ``wall_s``, ``peak_rss_gb``, ``cpu_s``,
``energy_j``, ``status`` (``ok``, ``refused``: the command's memory estimate refused the
grid, its line in ``refusal``; ``no route``; ``error``), the target (120 s, 6 GB) and
whether the run met it. A refusal is a result, not a crash.

``--breakdown`` then runs the same query's search in this process (warm), over cells alone
and with the turning model, and prints one more line: both costs, expansions and seconds,
and the share of the grid's (cell, heading) states that the heading search expanded
(its heuristic is the search over cells' cost-to-go, so that share grows with the gap
between the two costs).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from benchmark_grass import pick_points, timed  # noqa: E402  (stdlib-only at import)

TARGET = {"wall_s": 120.0, "peak_rss_gb": 6.0}
CELL = 1.0
STRIP = 512  # rows per generation strip (the GeoTIFF's tile height)
CRS = "EPSG:32616"


def emit(obj) -> None:
    print(json.dumps(obj), flush=True)


# ---------------------------------------------------------------- inputs
def _coarse_layer(rng, size: int, spacing: float, sigma: float, amp: float):
    """Smooth noise on a coarse grid of ``spacing`` cells (spline coefficients, for
    :func:`_upsampled`), scaled to peak amplitude ``amp`` metres."""
    import numpy as np
    from scipy.ndimage import gaussian_filter, spline_filter

    n = int(math.ceil(size / spacing)) + 4
    g = gaussian_filter(rng.standard_normal((n, n)), sigma, mode="reflect")
    g *= amp / max(float(np.abs(g).max()), 1e-12)
    return spline_filter(g, order=3), spacing


def _upsampled(layer, r0: int, r1: int, cols: int):
    """Rows r0..r1 of a coarse layer, bicubic at every cell centre."""
    import numpy as np
    from scipy.ndimage import map_coordinates

    coef, spacing = layer
    rr = (np.arange(r0, r1) + 0.5) / spacing + 1.0
    cc = (np.arange(cols) + 0.5) / spacing + 1.0
    R, C = np.meshgrid(rr, cc, indexing="ij")
    return map_coordinates(coef, [R, C], order=3, prefilter=False, mode="nearest")


def dem_strip(layers, seed: int, r0: int, r1: int, cols: int):
    """Elevation of rows r0..r1 (float32): the coarse layers plus fine roughness whose noise
    is drawn per strip (seeded by the strip's index) with a margin, so strips join without
    seams and any strip can be made alone."""
    import numpy as np
    from scipy.ndimage import gaussian_filter

    z = 200.0 + sum(_upsampled(layer, r0, r1, cols) for layer in layers)
    m = 8
    rng = np.random.default_rng([seed, r0])
    fine = gaussian_filter(rng.standard_normal((r1 - r0 + 2 * m, cols)), 1.5, mode="reflect")[m:-m]
    z += 0.08 / 0.19 * fine  # gaussian_filter(sigma 1.5) of white noise has sd ~0.19: sd 8 cm
    return z.astype(np.float32)


def landcover_strip(z, row0: int, rows: int, lo: float, hi: float, top_pad: int = 0, n: int | None = None):
    """The rules of ``ompl_field.datasets.landcover_from_terrain`` on the ``n`` rows (default:
    all) of ``z`` after ``top_pad`` rows of margin (a margin row below too, where there is
    one, so that the strip's slopes are the whole raster's), global row ``row0`` first, with the
    whole raster's elevation percentiles ``lo`` (3 %) and ``hi`` (92 %) and its track
    geometry: water 6, stone 4, road 1, bush 5, grass 3, soil 2 (uint8)."""
    import numpy as np

    gy, gx = np.gradient(z.astype(np.float64), CELL)
    slope = np.degrees(np.arctan(np.hypot(gx, gy)))
    del gx, gy
    sl = slice(top_pad, z.shape[0] if n is None else top_pad + n)
    slope, zz = slope[sl], z[sl]
    cols = z.shape[1]
    r = (np.arange(slope.shape[0]) + row0)[:, None]
    c = np.arange(cols)[None, :]
    lc = np.full(slope.shape, 2, dtype=np.uint8)
    lc[slope >= 4] = 3
    lc[slope >= 10] = 5
    track1 = np.abs(r - (rows * (0.5 + 0.25 * np.sin(2 * math.pi * c / cols)))) <= 1.0
    track2 = np.abs(c - (cols * (0.35 + 0.15 * np.sin(3 * math.pi * r / rows)))) <= 1.0
    lc[(track1 | track2) & (slope < 15)] = 1
    lc[(slope >= 22) | (zz >= hi)] = 4
    lc[(zz <= lo) & (slope < 6)] = 6
    return lc


def make(size: int, d: Path, seed: int) -> None:
    """dem.tif and lc.tif of ``size`` x ``size`` cells of 1 m in ``d``, strip by strip
    (a few hundred MB at most besides the coarse layers)."""
    import numpy as np
    import rasterio
    from affine import Affine

    rng = np.random.default_rng(seed)
    layers = [_coarse_layer(rng, size, 250.0, 2.0, 150.0),   # hills, ~1 km across
              _coarse_layer(rng, size, 25.0, 1.5, 8.0),      # mounds and hollows, ~50-100 m
              _coarse_layer(rng, size, 5.0, 1.0, 0.5)]       # micro-relief, ~10 m
    tf = Affine(CELL, 0.0, 500000.0, 0.0, -CELL, 4000000.0 + CELL * size)
    prof = dict(driver="GTiff", width=size, height=size, count=1, crs=CRS, transform=tf, tiled=True,
                blockxsize=STRIP, blockysize=STRIP, compress="deflate", BIGTIFF="IF_SAFER")
    tmp_dem, tmp_lc = d / "dem.tif.part", d / "lc.tif.part"
    sample = []
    with rasterio.open(tmp_dem, "w", dtype="float32", predictor=3, **prof) as dst:
        for r0 in range(0, size, STRIP):
            r1 = min(size, r0 + STRIP)
            z = dem_strip(layers, seed, r0, r1, size)
            dst.write(z, 1, window=((r0, r1), (0, size)))
            sample.append(z[::10, ::10].ravel())
    lo, hi = (float(v) for v in np.percentile(np.concatenate(sample), [3, 92]))  # 1 cell in 100
    with rasterio.open(tmp_dem) as src, rasterio.open(tmp_lc, "w", dtype="uint8", **prof) as dst:
        for r0 in range(0, size, STRIP):
            r1 = min(size, r0 + STRIP)
            a, b = max(0, r0 - 1), min(size, r1 + 1)
            z = src.read(1, window=((a, b), (0, size)))
            dst.write(landcover_strip(z, r0, size, lo, hi, r0 - a, r1 - r0), 1, window=((r0, r1), (0, size)))
    tmp_dem.replace(d / "dem.tif")
    tmp_lc.replace(d / "lc.tif")


def lake_mask(r0: int, r1: int, size: int):
    """Rows r0..r1 of the lake of ``--obstacle lake``: an ellipse at the raster's centre whose
    long axis (semi-axis 30 % of the side) lies along the anti-diagonal and whose short one
    (2.5 % of the side) along the diagonal, so that it cuts the corner-to-corner line and
    the route must go round one of its ends."""
    import numpy as np

    h = size / 2.0
    r = (np.arange(r0, r1) + 0.5 - h)[:, None]
    c = (np.arange(size) + 0.5 - h)[None, :]
    along = (r + c) / math.sqrt(2.0)   # along the diagonal
    across = (c - r) / math.sqrt(2.0)  # along the anti-diagonal
    return (along / (0.025 * size)) ** 2 + (across / (0.30 * size)) ** 2 <= 1.0


def make_lake(d: Path, size: int) -> Path:
    """``lc-lake.tif`` in ``d``: ``lc.tif`` with the cells of :func:`lake_mask` water (6,
    impassable), strip by strip (reused when already there)."""
    import rasterio

    out = d / "lc-lake.tif"
    if out.exists():
        return out
    tmp = d / "lc-lake.tif.part"
    with rasterio.open(d / "lc.tif") as src:
        prof = src.profile
        with rasterio.open(tmp, "w", **prof) as dst:
            for r0 in range(0, size, STRIP):
                r1 = min(size, r0 + STRIP)
                lc = src.read(1, window=((r0, r1), (0, size)))
                lc[lake_mask(r0, r1, size)] = 6
                dst.write(lc, 1, window=((r0, r1), (0, size)))
    tmp.replace(out)
    return out


def tile_size(dem: Path) -> int:
    import rasterio

    with rasterio.open(dem) as src:
        return src.height if src.height == src.width else -1


# ---------------------------------------------------------------- the run
def ompl_field_exe() -> str | None:
    """``ompl-field`` on PATH, else the one beside this Python (its environment not activated)."""
    beside = Path(sys.executable).with_name("ompl-field")
    return shutil.which("ompl-field") or (str(beside) if beside.exists() else None)


def plan_cmd(dem: Path, lc: Path, a, b, vehicle: str, time_limit: str) -> list[str]:
    exe = ompl_field_exe() or "ompl-field"
    return [exe, "plan", "--dem", str(dem), "--landcover", str(lc), "--vehicle", vehicle,
            "--start", f"{a[0]!r},{a[1]!r}", "--goal", f"{b[0]!r},{b[1]!r}", "--time", time_limit, "--json"]


def outcome(rec: dict, out: Path, err: Path) -> dict:
    """status, energy and the command's last stderr line from one run."""
    lines = [ln for ln in err.read_text(errors="replace").splitlines() if ln.startswith("ompl-field:")]
    last = lines[-1] if lines else None
    res: dict = {"rc": rec["rc"], "energy_j": None, "planner_seconds": None, "refusal": None, "error": None}
    if rec["rc"] == 0:
        o = json.loads(out.read_text())
        res.update(status="ok", energy_j=o.get("energy_j"), planner_seconds=o.get("seconds"),
                   length_m=o.get("length_m"), turn_violations=o.get("turn_violations"),
                   tightest_turn_m=o.get("tightest_turn_m"),
                   slope_violations=o.get("slope_violations"))
    elif rec["rc"] == 2 and last and "of memory to plan on" in last:
        res.update(status="refused", refusal=last)
    elif rec["rc"] == 3:
        res.update(status="no route", error=last)
    else:
        res.update(status="error", error=last)
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=10000, help="cells a side, 1 m each (default 10000: 10 km)")
    ap.add_argument("--keep", type=Path, default=None,
                    help="keep the GeoTIFFs in this folder (reused when already there at this size and seed)")
    ap.add_argument("--seed", type=int, default=0, help="terrain seed (default 0)")
    ap.add_argument("--vehicle", default="medium", help="vehicle preset (default medium)")
    ap.add_argument("--runs", type=int, default=1, help="timed runs (default 1)")
    ap.add_argument("--no-warmup", action="store_true", help="skip the untimed warm-up run")
    ap.add_argument("--obstacle", choices=("none", "lake"), default="none",
                    help="lake: water (impassable) across the diagonal, an ellipse of 60 %% x 5 %% of the side "
                         "at the centre, so that the route must turn round one end of it (default none)")
    ap.add_argument("--time", default="inf", help="the plan's --time limit (default inf: the search's own time)")
    ap.add_argument("--breakdown", action="store_true",
                    help="also run the search in this process, with and without the turning model, and print where "
                         "its work goes (one JSON line: costs, expansions, the share of (cell, heading) states expanded)")
    args = ap.parse_args()
    if args.size < 16 or args.runs < 1:
        ap.error("--size must be >= 16 and --runs >= 1")
    if ompl_field_exe() is None:
        raise SystemExit("benchmark_large: ompl-field is not on PATH (pip install -e . in this environment)")
    from ompl_field.friction import load_friction

    with tempfile.TemporaryDirectory(prefix="bench-large-") as tmp:
        d = (args.keep or Path(tmp)) / f"lidar-{args.size}-seed{args.seed}"
        d.mkdir(parents=True, exist_ok=True)
        dem, lc = d / "dem.tif", d / "lc.tif"
        if not (dem.exists() and lc.exists() and tile_size(dem) == args.size):
            t = time.perf_counter()
            make(args.size, d, args.seed)
            emit({"bench": "large-lidar-make", "size": args.size, "seconds": round(time.perf_counter() - t, 2),
                  "dem_mb": round(dem.stat().st_size / 2**20, 1), "lc_mb": round(lc.stat().st_size / 2**20, 1)})
        if args.obstacle == "lake":
            lc = make_lake(d, args.size)
        a, b = pick_points(dem, lc, load_friction("paper"), near=0.05)
        import ompl_field as of

        # the turning rule at this cell size: the turns (degrees) a move may make after the one before
        table = of.vehicle(args.vehicle).allowed_turns(CELL, 6.0)
        turns = sorted({45 * min(k, 8 - k) for k in range(8) if table[0, k]})
        cmd = plan_cmd(dem, lc, a, b, args.vehicle, args.time)
        work = Path(tmp)
        out, err = work / "plan.out", work / "plan.err"
        if not args.no_warmup:
            timed(cmd, out, err)
        for i in range(args.runs):
            rec = timed(cmd, out, err)
            res = outcome(rec, out, err)
            peak_gb = rec["peak_rss_mb"] / 1024.0
            emit({"bench": "large-lidar", "size": args.size, "cells": args.size ** 2, "cell_size_m": CELL,
                  "run": i + 1, "obstacle": args.obstacle, "vehicle": args.vehicle,
                  "min_turning_radius_m": of.vehicle(args.vehicle).min_turning_radius_m, "start": list(a), "goal": list(b),
                  "turns_allowed_deg": turns,
                  "wall_s": round(rec["wall_s"], 3), "peak_rss_gb": round(peak_gb, 3),
                  "cpu_s": round(rec["user_s"] + rec["sys_s"], 2), **res, "target": TARGET,
                  "meets_target": res["status"] == "ok" and rec["wall_s"] <= TARGET["wall_s"]
                  and peak_gb <= TARGET["peak_rss_gb"],
                  "command": f"ompl-field plan --dem dem.tif --landcover {lc.name} --start X,Y --goal X,Y "
                             f"--vehicle {args.vehicle} --time {args.time} --json"})
        if args.breakdown:
            emit(breakdown(dem, lc, a, b, args.vehicle))
    return 0


def breakdown(dem: Path, lc: Path, a, b, vehicle: str) -> dict:
    """Where the lattice search's work goes on this query, in this process (warm): the
    search over cells alone (no turning model: a lower bound of the turning lattice's
    cost, and the heuristic it is guided by) against the search with the turning model
    (bend primitives at 1 m), their costs, expansions and seconds, and the share of the
    grid's (cell, heading) states the heading search expanded."""
    import ompl_field as of
    from ompl_field.search import field_search

    field = of.FieldModel.from_files(dem, lc)
    ph = of.Physics(field, of.vehicle(vehicle))
    s, g = field.world_to_cell(*a), field.world_to_cell(*b)
    out: dict = {"bench": "large-lidar-breakdown", "grid_cells": int(field.shape[0] * field.shape[1])}
    for name, turning in (("cells", False), ("turning", True)):
        field_search(ph, s, [g], turning=turning)  # warm: compiled, pages touched once
        t = time.perf_counter()
        r = field_search(ph, s, [g], turning=turning)
        out[name] = {"seconds": round(time.perf_counter() - t, 3), "status": r.status,
                     "energy_j": float(r.costs[0]), "expansions": int(r.expansions),
                     **{k: v for k, v in r.extra.items() if k.endswith("expansions") or k in ("relaxation", "primitives")}}
    turn = out["turning"]
    heading_exp = turn["expansions"] - turn.get("cost_to_go_expansions", 0)
    out["turning_over_cells_energy"] = turn["energy_j"] / out["cells"]["energy_j"]
    out["heading_expansions"] = heading_exp
    out["heading_states_expanded_share"] = heading_exp / (8 * out["grid_cells"])
    # the turning search's whole time (its relaxation over cells included) per heading expansion
    out["turning_seconds_per_heading_expansion_us"] = 1e6 * turn["seconds"] / max(heading_exp, 1)
    return out


if __name__ == "__main__":
    sys.exit(main())
