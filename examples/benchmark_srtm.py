"""One query on an SRTM-tile-sized DEM (3601 x 3601 cells of 30 m): time and peak memory.

A seeded synthetic tile (multi-scale smooth relief, ~1500 m, landcover from the terrain
rules) is written as GeoTIFFs by a child process; a second child process then does what
a user's ``ompl-field plan --dem ... --landcover ...`` does, stage by stage: read the
rasters, build the lattice (the per-direction move energies with the vehicle's limits),
and solve one corner-to-corner query with EnergyAStar (turning rule on). Peak memory is
the measuring process's maximum resident set size. The peer, in the same run: scikit-image
MCP_Geometric on the tile's friction grid (isotropic costs, so only its time compares).

    python examples/benchmark_srtm.py [--size 3601] [--keep DIR] [--binding-turns]

``--binding-turns`` replaces the vehicle's turn table by one that allows only 0 and 45
degree turns; ``--no-relax`` skips the relaxation, so the full (cell, heading) search runs:
the worst case for time and memory.

Prints JSON lines.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def make(size: int, out: Path) -> None:
    import numpy as np
    from scipy.ndimage import gaussian_filter

    import ompl_field as of
    from ompl_field.datasets import landcover_from_terrain

    rng = np.random.default_rng(3601)
    z = np.zeros((size, size))
    for sigma, amp in ((240, 1000.0), (60, 350.0), (15, 120.0), (4, 25.0)):
        layer = gaussian_filter(rng.standard_normal((size, size)), sigma, mode="reflect")
        z += amp * layer / max(np.abs(layer).max(), 1e-12)
    z = z - z.min() + 200.0
    lc = landcover_from_terrain(z, 30.0)
    f = of.FieldModel.from_arrays(z.astype(np.float32), lc, 30.0, crs="EPSG:32616", name="srtm-like")
    f.to_geotiffs(out / "dem.tif", out / "lc.tif")


def measure(out: Path, binding: bool = False, relax: bool = True) -> None:
    import numpy as np

    import ompl_field as of

    rec = {"bench": "srtm-tile"}
    t = time.perf_counter()
    field = of.FieldModel.from_files(out / "dem.tif", out / "lc.tif")
    rec.update(cells=int(field.shape[0] * field.shape[1]), shape=list(field.shape), read_s=time.perf_counter() - t,
               peak_mb_after_read=peak_mb())
    rows, cols = field.shape
    cells = np.argwhere(field.passable)
    pick = lambda fr, fc: cells[np.argmin(np.abs(cells[:, 0] - fr * rows) + np.abs(cells[:, 1] - fc * cols))]
    a = tuple(float(v) for v in field.cell_to_world(*pick(0.1, 0.1)))
    b = tuple(float(v) for v in field.cell_to_world(*pick(0.9, 0.9)))
    veh = of.vehicle("medium")
    ss = of.make_setup(field, veh, a, b)
    prob = ss.field_problem
    if binding:
        h = np.arange(8)
        prob.turn_rule.table = np.abs((h[None, :] - h[:, None] + 4) % 8 - 4) <= 1
        rec["turn_table"] = "binding (0 and 45 degree turns only)"
    t = time.perf_counter()
    prob.physics.lattice("energy")
    rec.update(lattice_s=time.perf_counter() - t, peak_mb_after_lattice=peak_mb())
    planner = of.EnergyAStar(ss.getSpaceInformation(), relax=relax)
    rec["relax"] = relax
    ss.setPlanner(planner)
    t = time.perf_counter()
    ss.solve(600.0)
    rec.update(search_s=time.perf_counter() - t, solved=bool(ss.haveExactSolutionPath()),
               expansions=planner.last_result.expansions if planner.last_result else None,
               heading_search_needed=(planner.last_result.extra.get("heading_goals") if planner.last_result else None),
               peak_mb_after_search=peak_mb())
    if ss.haveExactSolutionPath():
        r = of.Route.from_setup(ss)
        rec.update(energy_j=r.energy_j, length_m=r.length_m, violations=r.slope_violations + r.turn_violations)
    rec["query_s"] = rec["lattice_s"] + rec["search_s"]
    rec["total_s"] = rec["read_s"] + rec["query_s"]
    rec.update(target_s=30.0, target_peak_mb=4096.0)
    print(json.dumps(rec), flush=True)
    try:
        from skimage.graph import MCP_Geometric
    except ImportError:
        print(json.dumps({"bench": "srtm-tile-peer", "mcp": "scikit-image not installed"}), flush=True)
        return
    w = np.where(field.passable, field.friction, np.inf)
    sa, sb = field.world_to_cell(*a), field.world_to_cell(*b)
    t = time.perf_counter()
    MCP_Geometric(w, fully_connected=True).find_costs([sa], [sb])
    mcp_s = time.perf_counter() - t
    print(json.dumps({"bench": "srtm-tile-peer", "mcp_s": mcp_s, "ours_search_s": rec["search_s"],
                      "ratio_ours_search_vs_mcp": rec["search_s"] / mcp_s}), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=3601)
    ap.add_argument("--keep", type=Path, default=None,
                    help="keep the GeoTIFFs in this folder (reused when already there)")
    ap.add_argument("--binding-turns", action="store_true", help="a turn table of 0 and 45 degree turns only")
    ap.add_argument("--no-relax", action="store_true", help="full (cell, heading) search (worst case)")
    ap.add_argument("--phase", choices=("make", "measure"), default=None, help=argparse.SUPPRESS)
    ap.add_argument("--dir", type=Path, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.phase == "make":
        return make(args.size, args.dir)
    if args.phase == "measure":
        return measure(args.dir, args.binding_turns, not args.no_relax)
    with tempfile.TemporaryDirectory() as tmp:
        d = args.keep or Path(tmp)
        d.mkdir(parents=True, exist_ok=True)
        me = [sys.executable, __file__, "--size", str(args.size), "--dir", str(d)]
        if not (args.keep and (d / "dem.tif").exists() and (d / "lc.tif").exists()):
            t = time.perf_counter()
            subprocess.run(me + ["--phase", "make"], check=True)
            print(json.dumps({"bench": "srtm-tile-make", "size": args.size, "seconds": time.perf_counter() - t}),
                  flush=True)
        flags = (["--binding-turns"] if args.binding_turns else []) + (["--no-relax"] if args.no_relax else [])
        subprocess.run(me + ["--phase", "measure"] + flags, check=True)


if __name__ == "__main__":
    main()
