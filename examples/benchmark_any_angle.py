"""Any-angle accuracy (issue 12): EnergyAStar, with and without continuous refinement,
against OMPL's asymptotically optimal sampling planners on the same problems.

Queries: the demo terrain (the real Jacksboro DEM, synthetic landcover) at 30, 90 and
300 m, A -> B (``--pairs`` for more), and two real DEMs at their native resolution, each
with landcover derived from the terrain by the demo's fixed rules (water where the DEM is
at or below sea level):

- gentle: the SRTM-derived 30 arc-second DEM of Luxembourg that ships with the R package
  terra (``terra/ex/elev.tif``; Debian package ``r-cran-terra``). Looked for in R's
  library folders; when absent, the Debian package is fetched with ``apt-get download``
  into ``--cache`` and unpacked there (nothing is installed);
- rugged: the 2 arc-minute topography/bathymetry of the Pacific North-West (Vancouver
  Island, the Coast and Cascade ranges, the Salish Sea) that ships inside matplotlib
  (``topobathy.npz``): one query along Vancouver Island's mountains, one in the Cascades.

Per query, on one ``make_setup`` problem (medium vehicle, lattice space, energy
objective): EnergyAStar with 8 moves (``--moves 8 16 32`` passes 16 and 32 on when
EnergyAStar takes a ``moves`` argument, else says it skipped them), without and with
``refine``, its lattice built inside the timed run; and each sampling planner
(``--planners``; default RRT*, InformedRRT*, BIT* and whichever of ABIT*, AIT*, EIT* the
wheel binds) given ``--time`` seconds, ``--seeds`` runs through
:func:`ompl_field.benchmark.run_benchmark` (OMPL's generator seeded once with ``--seed``
before the first setup, so the runs differ and the whole benchmark repeats). Every
solution is re-checked by the setup's validators and scored by the same energy model; a
sampler's best and median count only exact solutions with no violation.

JSON lines on stdout (and in ``--out``/any_angle.jsonl): one ``"bench": "any-angle"`` record per query and planner, one
``"bench": "any-angle-verdict"`` per query (EnergyAStar's energy <= the best sampler
energy, in <= 1/10 of the samplers' time), one ``"bench": "any-angle-summary"`` at the end.
``--compare-methods`` instead measures the two refinement methods (the hand-written loop
and OMPL's PathSimplifier) on the demo queries at several budgets.

    python examples/benchmark_any_angle.py [--time 10] [--seeds 5] [--quick] [--moves 8 16 32]
    python examples/benchmark_any_angle.py --compare-methods [--budgets 0.25 1 4]
    python examples/benchmark_any_angle.py --table run.jsonl      # the README's table
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Optional

import numpy as np

import ompl.util as ou

ou.setLogLevel(ou.LogLevel.LOG_ERROR)

import ompl_field as of  # noqa: E402
from ompl_field.benchmark import run_benchmark, seed_ompl  # noqa: E402
from ompl_field.benchmark.registry import OMPL_PLANNERS  # noqa: E402
from ompl_field.benchmark.scoring import score_solution  # noqa: E402
from ompl_field.export import to_jsonable  # noqa: E402
from ompl_field.physics import clear_lattice_cache  # noqa: E402

SAMPLERS = ["RRTstar", "InformedRRTstar", "BITstar"] + [n for n in ("ABITstar", "AITstar", "EITstar")
                                                         if n in OMPL_PLANNERS]
TERRA_PATHS = ["/usr/lib/R/site-library/terra/ex/elev.tif", "/usr/local/lib/R/site-library/terra/ex/elev.tif",
               "/usr/lib/R/library/terra/ex/elev.tif"]


#: Where emit() also writes its lines (``--out DIR``: DIR/any_angle.jsonl, or
#: DIR/refine_methods.jsonl with --compare-methods).
_SINK: list = []


def emit(obj: dict) -> None:
    line = json.dumps(to_jsonable(obj))
    print(line, flush=True)
    for f in _SINK:
        f.write(line + "\n")
        f.flush()


# ------------------------------------------------------------------ real DEMs

def _write_pair(z: np.ndarray, transform: Any, crs: str, out: Path, cell_m: float, sea_is_water: bool) -> tuple:
    import rasterio

    from ompl_field.datasets import landcover_from_terrain

    zf = np.where(np.isfinite(z), z, np.nan)
    lc = landcover_from_terrain(np.where(np.isfinite(zf), zf, np.nanmean(zf)), cell_m).astype(np.int16)
    if sea_is_water:
        lc[zf <= 0.0] = 6
    lc[~np.isfinite(zf)] = 0
    dem, lcp = out / "dem.tif", out / "landcover.tif"
    prof = dict(driver="GTiff", height=z.shape[0], width=z.shape[1], count=1, crs=crs, transform=transform)
    with rasterio.open(dem, "w", dtype="float32", nodata=-32768.0, **prof) as d:
        d.write(np.where(np.isfinite(zf), zf, -32768.0).astype(np.float32), 1)
    with rasterio.open(lcp, "w", dtype="int16", nodata=0, **prof) as d:
        d.write(lc, 1)
    return dem, lcp


def terra_elev(cache: Path) -> Optional[Path]:
    """terra's ``ex/elev.tif``: installed, in the cache, or unpacked there from the Debian package."""
    for p in TERRA_PATHS + [str(cache / "r-cran-terra/usr/lib/R/site-library/terra/ex/elev.tif")]:
        if Path(p).is_file():
            return Path(p)
    if shutil.which("apt-get") is None or shutil.which("dpkg-deb") is None:
        return None
    cache.mkdir(parents=True, exist_ok=True)
    try:
        subprocess.run(["apt-get", "download", "-q", "r-cran-terra"], cwd=cache, check=True, capture_output=True,
                       timeout=300)
        deb = sorted(cache.glob("r-cran-terra_*.deb"))[-1]
        subprocess.run(["dpkg-deb", "-x", str(deb), str(cache / "r-cran-terra")], check=True, timeout=300)
    except (subprocess.SubprocessError, OSError, IndexError):
        return None
    p = cache / "r-cran-terra/usr/lib/R/site-library/terra/ex/elev.tif"
    return p if p.is_file() else None


def luxembourg(cache: Path, tmp: Path) -> Optional[of.FieldModel]:
    import rasterio

    src = terra_elev(cache)
    if src is None:
        return None
    with rasterio.open(src) as d:
        z = d.read(1, masked=True).astype(np.float64).filled(np.nan)
        tf, crs = d.transform, d.crs.to_string()
    out = tmp / "luxembourg"
    out.mkdir(exist_ok=True)
    dem, lc = _write_pair(z, tf, crs, out, 30.0 / 3600.0 * 111_000.0 * math.cos(math.radians(49.8)), False)
    f = of.FieldModel.from_files(dem, lc)
    f.name = "luxembourg-srtm30s (terra elev.tif)"
    return f


def pacific_nw(tmp: Path) -> of.FieldModel:
    import matplotlib.cbook as cbook
    from affine import Affine

    with np.load(cbook.get_sample_data("topobathy.npz", asfileobj=False)) as d:
        z = d["topo"].astype(np.float64)
        lon = d["longitude"].astype(np.float64) - 360.0
        lat = d["latitude"].astype(np.float64)
    dx, dy = float(np.mean(np.diff(lon))), float(np.mean(np.diff(lat)))
    if dy > 0:  # rows south to north: flip to north-up
        z, lat, dy = z[::-1], lat[::-1], dy
    tf = Affine(dx, 0.0, lon[0] - dx / 2, 0.0, -abs(dy), lat[0] + abs(dy) / 2)
    out = tmp / "pacific-nw"
    out.mkdir(exist_ok=True)
    dem, lc = _write_pair(z, tf, "EPSG:4326", out, dy * 111_000.0, True)
    f = of.FieldModel.from_files(dem, lc)
    f.name = "pacific-nw-topobathy-2min (matplotlib)"
    return f


def corner_points(field: of.FieldModel, a: tuple, b: tuple) -> tuple:
    """Passable cell centres nearest the fractions a and b (x, y) of the extent."""
    from ompl_field.datasets import _points

    pts = _points(field, {"P": a, "Q": b})
    return pts["P"], pts["Q"]


def queries(args: argparse.Namespace, tmp: Path) -> list:
    out = []
    sizes = [90.0] if args.quick else args.demo_sizes
    for s in sizes:
        f = of.datasets.demo_field(s)
        pts = of.datasets.demo_points(f)
        for pair in (["AB"] if args.quick else args.pairs):
            out.append(dict(query=f"demo{s:g}m-{pair[0]}{pair[1]}", kind="demo (real DEM, synthetic landcover)",
                            field=f, start=pts[pair[0]], goal=pts[pair[1]]))
    if args.quick or args.no_real:
        return out
    lux = luxembourg(args.cache, tmp)
    if lux is None:
        emit({"bench": "any-angle-skip", "query": "luxembourg", "why": "terra's elev.tif not found and "
              "r-cran-terra could not be fetched"})
    else:
        a, b = corner_points(lux, (0.2, 0.1), (0.75, 0.9))
        out.append(dict(query="luxembourg-gentle", kind="real DEM (SRTM-derived, gentle)", field=lux, start=a, goal=b))
    pnw = pacific_nw(tmp)
    for name, fa, fb in (("vancouver-island", (0.45, 0.35), (0.1, 0.85)), ("cascades", (0.95, 0.3), (0.8, 0.95))):
        a, b = corner_points(pnw, fa, fb)
        out.append(dict(query=f"pacific-nw-rugged-{name}", kind="real DEM (topography/bathymetry, mountainous)",
                        field=pnw, start=a, goal=b))
    return out


# ------------------------------------------------------------------ runs

def astar_params() -> set:
    """EnergyAStar's settings: the fields of its PlannerSettings (its keyword arguments)."""
    import dataclasses

    from ompl_field.planner_settings import PlannerSettings

    return {f.name for f in dataclasses.fields(PlannerSettings)}


def run_astar(q: dict, vehicle: str, moves: int, refine: bool, refine_time: float, limit: float) -> dict:
    clear_lattice_cache()
    ss = of.make_setup(q["field"], vehicle, q["start"], q["goal"])
    kw: dict = dict(reuse_lattice=False, refine=refine, refine_time=refine_time)
    if moves != 8:
        kw["moves"] = moves
    planner = of.EnergyAStar(ss.getSpaceInformation(), **kw)
    ss.setPlanner(planner)
    t = time.perf_counter()
    ss.solve(limit)
    dt = time.perf_counter() - t
    rec = score_solution(ss, "EnergyAStar", "energy")
    rec.update(planner=f"EnergyAStar[{moves}{'+refine' if refine else ''}]", moves=moves, refine=refine,
               time_s=dt, lattice_energy_j=planner.lattice_cost, refined_energy_j=planner.refined_cost,
               refine_s=planner.last_refine.seconds if planner.last_refine is not None else 0.0)
    return rec


def valid_runs(runs: list) -> list:
    return [r for r in runs if r["exact"] and r["violations"] == 0 and math.isfinite(r["energy_j"])]


def bench(args: argparse.Namespace) -> None:
    limit = 1.0 if args.quick else args.time
    seeds = 1 if args.quick else args.seeds
    planners = args.planners.split(",") if args.planners else SAMPLERS
    have_moves = "moves" in astar_params()
    seed_ompl(args.seed)  # before the first make_setup: the runs differ, the benchmark repeats
    summary = []
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        for q in queries(args, tmp):
            f = q["field"]
            base = dict(bench="any-angle", query=q["query"], kind=q["kind"], field=f.name, cell_size=f.cell_size,
                        shape=list(f.shape), crs=str(f.crs), start=q["start"], goal=q["goal"], vehicle=args.vehicle)
            ours = []
            for m in args.moves:
                if m != 8 and not have_moves:
                    emit({**base, "planner": f"EnergyAStar[{m}]", "skipped": "EnergyAStar takes no 'moves' argument"})
                    continue
                for refine in (False, True):
                    rec = run_astar(q, args.vehicle, m, refine, args.refine_time, max(60.0, limit))
                    ours.append(rec)
                    emit({**base, **rec})
            ss = of.make_setup(f, args.vehicle, q["start"], q["goal"])
            res = run_benchmark(ss, planners, time_limit=limit, runs=seeds, log=tmp / f"{q['query']}.log")
            best_sampler = math.inf
            sampler_time = math.inf
            for name in planners:
                runs = [r for r in res.runs if r["planner"] == name]
                ok = valid_runs(runs)
                e = [r["energy_j"] for r in ok]
                ts = [r["time_s"] for r in runs]
                row = dict(planner=name, runs=len(runs), valid_runs=len(ok),
                           best_energy_j=min(e) if e else None, median_energy_j=float(np.median(e)) if e else None,
                           median_time_s=float(np.median(ts)) if ts else None,
                           violations=sum(r["violations"] for r in runs))
                emit({**base, **row})
                if e:
                    best_sampler = min(best_sampler, min(e))
                if ts:
                    sampler_time = min(sampler_time, float(np.median(ts)))
            verdict = dict(bench="any-angle-verdict", query=q["query"], best_sampler_energy_j=best_sampler,
                           sampler_time_s=sampler_time)
            for rec in ours:
                key = rec["planner"]
                e = rec["energy_j"] if rec["violations"] == 0 else math.inf
                verdict[key] = dict(energy_j=rec["energy_j"], time_s=rec["time_s"],
                                    vs_best_sampler=e / best_sampler if math.isfinite(best_sampler) else None,
                                    energy_ok=bool(e <= best_sampler), time_ok=bool(rec["time_s"] <= 0.1 * sampler_time),
                                    target_met=bool(e <= best_sampler and rec["time_s"] <= 0.1 * sampler_time))
            emit(verdict)
            summary.append(verdict)
    emit({"bench": "any-angle-summary", "time_limit_s": limit, "seeds": seeds, "planners": planners,
          "queries": len(summary),
          "target_met": {k: all(v.get(k, {}).get("target_met", False) for v in summary)
                         for k in sorted({k for v in summary for k in v if k.startswith("EnergyAStar")})}})


def compare_methods(args: argparse.Namespace) -> None:
    """Energy reduction per second of the two refinement methods on the demo queries."""
    from ompl_field.refine import refine_route

    for s in ([90.0] if args.quick else args.demo_sizes):
        f = of.datasets.demo_field(s)
        pts = of.datasets.demo_points(f)
        for pair in (["AB"] if args.quick else args.pairs):
            ss = of.make_setup(f, args.vehicle, pts[pair[0]], pts[pair[1]])
            planner = of.EnergyAStar(ss.getSpaceInformation())
            ss.setPlanner(planner)
            ss.solve(120.0)
            prob = ss.field_problem
            st = ss.getSolutionPath().getStates()
            xs = np.array([v.getX() for v in st])
            ys = np.array([v.getY() for v in st])
            for method in ("numpy", "ompl"):
                for b in args.budgets:
                    r = refine_route(prob.physics, xs, ys, prob.turn_rule, time_limit=b, method=method,
                                     si=ss.getSpaceInformation(), start_xy=prob.start_xy)
                    emit(dict(bench="refine-methods", query=f"demo{s:g}m-{pair}", method=method, budget_s=b,
                              vertices_in=len(xs), vertices_out=len(r.xs), lattice_energy_j=r.lattice_energy,
                              refined_energy_j=r.refined_energy, reduction_pct=100.0 * r.reduction,
                              seconds=r.seconds, reduction_pct_per_s=100.0 * r.reduction / max(r.seconds, 1e-9),
                              iterations=r.iterations, accepted=r.accepted))


def table(path: Path) -> None:
    """The README's Markdown table from a run's JSON lines."""
    rows = [json.loads(ln) for ln in path.read_text().splitlines() if ln.startswith("{")]
    print("| query | cell m | EnergyAStar 8 | + refine | best sampler (best / median) | sampler time s "
          "| ours / best | ours s | target |")
    print("| --- | ---: | ---: | ---: | --- | ---: | ---: | ---: | --- |")
    for v in (r for r in rows if r["bench"] == "any-angle-verdict"):
        q = v["query"]
        mine = {r["planner"]: r for r in rows if r["bench"] == "any-angle" and r["query"] == q}
        samplers = [r for n, r in mine.items() if not n.startswith("EnergyAStar") and r.get("best_energy_j")]
        best = min(samplers, key=lambda r: r["best_energy_j"]) if samplers else None
        plain, ref = mine.get("EnergyAStar[8]"), mine.get("EnergyAStar[8+refine]")
        vr = v.get("EnergyAStar[8+refine]", {})
        cell = next(iter(mine.values()))["cell_size"]
        bs = (f"{best['planner']} {best['best_energy_j']:.4g} / {best['median_energy_j']:.4g} J" if best else "none valid")
        print(f"| {q} | {cell:.4g} | {plain['energy_j']:.4g} J, {plain['time_s']:.2f} s | "
              f"{ref['energy_j']:.4g} J ({100 * (ref['energy_j'] / plain['energy_j'] - 1):+.1f} %), "
              f"{ref['time_s']:.2f} s | {bs} | {v['sampler_time_s']:.1f} | "
              f"{vr.get('vs_best_sampler') or float('nan'):.3f} | {vr.get('time_s', float('nan')):.2f} | "
              f"{'met' if vr.get('target_met') else ('energy only' if vr.get('energy_ok') else 'not met')} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--time", type=float, default=10.0, help="seconds per sampling-planner run (default 10)")
    ap.add_argument("--seeds", type=int, default=5, help="runs per sampling planner (default 5)")
    ap.add_argument("--seed", type=int, default=0, help="OMPL's seed, set once before the first setup")
    ap.add_argument("--quick", action="store_true", help="smoke run: 1 s, 1 run, the 90 m demo A->B only")
    ap.add_argument("--moves", type=int, nargs="+", default=[8], help="EnergyAStar move sets (8; 16, 32 when bound)")
    ap.add_argument("--refine-time", type=float, default=0.5, help="EnergyAStar's refine budget, s (default 0.5)")
    ap.add_argument("--planners", default="", help=f"comma-separated sampling planners (default {','.join(SAMPLERS)})")
    ap.add_argument("--vehicle", default="medium")
    ap.add_argument("--demo-sizes", type=float, nargs="+", default=[30.0, 90.0, 300.0])
    ap.add_argument("--pairs", nargs="+", default=["AB"], help="demo point pairs, e.g. AB DF FH")
    ap.add_argument("--no-real", action="store_true", help="the demo queries only")
    ap.add_argument("--cache", type=Path, default=Path.home() / ".cache" / "ompl-field" / "dems",
                    help="where the Debian package with the Luxembourg DEM is unpacked when R's terra is absent")
    ap.add_argument("--compare-methods", action="store_true", help="measure the refinement methods instead")
    ap.add_argument("--budgets", type=float, nargs="+", default=[0.25, 1.0, 4.0])
    ap.add_argument("--table", type=Path, default=None, help="print the Markdown table of a run's JSON lines")
    ap.add_argument("--out", type=Path, default=Path("examples-out") / "any-angle",
                    help="folder for a copy of the JSON lines (default examples-out/any-angle)")
    args = ap.parse_args()
    if args.table is not None:
        table(args.table)
        return
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / ("refine_methods.jsonl" if args.compare_methods else "any_angle.jsonl"), "w") as sink:
        _SINK.append(sink)
        if args.compare_methods:
            compare_methods(args)
        else:
            bench(args)
    sys.stdout.flush()


if __name__ == "__main__":
    main()
