"""ompl-field vs GRASS GIS r.walk + r.drain, end to end, whole processes, on an SRTM-sized tile.

The peer a GIS user would pick for a least-cost route over a DEM with landcover is GRASS
GIS: ``r.walk`` (an anisotropic cost surface, Dijkstra) and ``r.drain`` (the path back
along its movement directions). Both sides start from the same two GeoTIFFs (the seeded
synthetic tile of ``benchmark_srtm.py``: 3601 x 3601 cells of 30 m by default, landcover
from the terrain rules) and end with the route as a GeoJSON file, corner to corner (the
passable cells nearest 10 % and 90 % of the rows and columns, as ``benchmark_srtm.py``, in
the largest connected region of passable cells):

- ompl-field: ``ompl-field plan --dem dem.tif --landcover lc.tif --start X,Y --goal X,Y
  --out route.geojson --json --no-refine`` (which also writes the CSV and PNG beside the
  GeoJSON; the lattice route, as GRASS's is a raster route: ``plan`` refines by default,
  which lowers the energy further for up to its 1 s budget);
- GRASS: one ``grass -c dem.tif LOCATION --exec sh job.sh`` process tree: create the
  location from the DEM, ``r.in.gdal`` the DEM and the landcover, ``r.mapcalc`` a
  friction raster from the class codes with the paper's mu (Table 1, water and unknown
  codes null = impassable), ``r.walk`` from the start with a stop at the goal, ``r.drain -d``
  along its directions to a vector line, ``v.out.ogr`` to GeoJSON.

Each run is one process tree, timed from outside: wall seconds from start to exit and the
peak resident set size as the kernel accounts it at ``wait4`` (the largest single process
of the tree), through ``/usr/bin/time`` (GNU time; a small launcher where it is missing).
One untimed warm-up of each first (numba's on-disk cache, the page cache), then ``--runs``
pairs in turn (ompl-field, GRASS, ompl-field, ...); ratios are ompl-field / GRASS pair by
pair, so they hold while the machine's speed drifts (``ratio_cpu``, user + system seconds,
is the steadier figure when other work shares the cores). GRASS runs with its module defaults
otherwise (r.walk's ``memory=300`` MB segment cache, 8 neighbours, no knight's move).

r.walk's cost of a move of horizontal length d and rise dz is
``a d + {b|c|d'} dz + lambda * mean(friction) * d``, with b for ascents, c for descents
gentler than ``slope_factor`` and d' for steeper ones. ``--grass-model closest`` (the
default) is the setting closest to our energy ``V_theta m g max(0, mu d + dz)``:
a=0, b=1, c=1, d'=0, slope_factor=-0.1, lambda=1, friction = mu. It equals our energy
divided by V_theta m g on every ascent and on descents down to 5.7 degrees (tan = 0.1, the
smallest mu, so no move is negative and Dijkstra stays exact); steeper descents cost mu d
where ours cost max(0, mu d + dz); there is no cross-slope factor V_theta, no slope limit
and no turning rule. ``--grass-model langmuir`` uses r.walk's defaults (walking time,
a,b,c,d = 0.72,6.0,1.9998,-1.9998, slope_factor -0.2125) with friction mu as seconds per
metre: what a user who does not tune r.walk gets. Either way GRASS's route is scored
afterwards with OUR energy model (``Route.from_points``), so the energies compare; its
slope and turn violations for the vehicle are reported beside it.

    python examples/benchmark_grass.py [--size 3601] [--runs 3] [--keep DIR]
                                       [--grass-model closest|langmuir] [--profile]

``--profile`` adds one more ompl-field run (not in the timings) under ``-v`` and cProfile
(``OMPL_FIELD_PROFILE``: the CLI profiles its command thread), sampling its resident
memory: each stage log line with its time and RSS, and the heaviest functions. Where ``grass`` is not on PATH it prints one line and ``{"skipped": ...}``.
Needs GRASS GIS (Debian: ``apt-get install grass-core``). Prints JSON lines.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

GRASS_MODELS = {
    "closest": {"walk_coeff": "0,1,1,0", "slope_factor": "-0.1", "lambda": "1"},
    "langmuir": {"walk_coeff": "0.72,6.0,1.9998,-1.9998", "slope_factor": "-0.2125", "lambda": "1"},
}


def emit(obj) -> None:
    print(json.dumps(obj), flush=True)


def spread(values) -> dict:
    return {"min": min(values), "median": statistics.median(values), "max": max(values)}


# ---------------------------------------------------------------- inputs
def make_tile(size: int, d: Path) -> None:
    """The seeded SRTM-like tile of benchmark_srtm.py (same generator, same files)."""
    sys.path.insert(0, str(HERE))
    from benchmark_srtm import make

    make(size, d)


def tile_shape(dem: Path) -> tuple[int, int]:
    import rasterio

    with rasterio.open(dem) as src:
        return src.height, src.width


def pick_points(dem: Path, lc: Path, friction: dict, near: float = 0.1) -> tuple[tuple[float, float],
                                                                               tuple[float, float]]:
    """Centres of the passable cells nearest ``near`` and ``1 - near`` of the rows and
    columns, both in the largest 8-connected region of passable cells (a point on a small
    island beside a lake would leave no route to find)."""
    import numpy as np
    import rasterio
    from scipy import ndimage

    with rasterio.open(dem) as s:
        z = s.read(1, masked=True)
        transform = s.transform
    with rasterio.open(lc) as s:
        c = s.read(1)
    ok = np.isin(c, [k for k, v in friction.items() if v is not None]) & ~np.ma.getmaskarray(z)
    del z, c
    labels, n = ndimage.label(ok, structure=np.ones((3, 3), bool))
    if n > 1:
        ok = labels == np.argmax(np.bincount(labels.ravel())[1:]) + 1
    del labels
    cells = np.argwhere(ok)
    rows, cols = ok.shape

    def pick(fr, fc):
        r, k = cells[np.argmin(np.abs(cells[:, 0] - fr * rows) + np.abs(cells[:, 1] - fc * cols))]
        x, y = transform * (k + 0.5, r + 0.5)
        return float(x), float(y)

    return pick(near, near), pick(1 - near, 1 - near)


# ---------------------------------------------------------------- commands
def ours_cmd(dem: Path, lc: Path, a, b, out: Path, vehicle: str, verbose: bool = False) -> list[str]:
    exe = shutil.which("ompl-field") or "ompl-field"
    return ([exe] + (["-v"] if verbose else []) +
            ["plan", "--dem", str(dem), "--landcover", str(lc), "--vehicle", vehicle, "--start", f"{a[0]!r},{a[1]!r}",
             "--goal", f"{b[0]!r},{b[1]!r}", "--out", str(out), "--json", "--no-refine"])


def mapcalc_friction(friction: dict) -> str:
    expr = "null()"
    for code, mu in sorted(friction.items(), reverse=True):
        if mu is not None:
            expr = f"if(lc == {int(code)}, {float(mu)!r}, {expr})"
    return f"friction = {expr}"


def grass_job(dem: Path, lc: Path, a, b, out: Path, model: str, friction: dict) -> str:
    """The batch script run by ``grass --exec``; each step is preceded by a stage marker on
    stderr (``@stage NAME EPOCH``, one ``date`` call) so the log shows where its time goes."""
    m = GRASS_MODELS[model]
    steps = [
        ("r.in.gdal dem", f"r.in.gdal input='{dem}' output=dem"),
        ("r.in.gdal landcover", f"r.in.gdal input='{lc}' output=lc"),
        ("r.mapcalc friction", f"g.region raster=dem && r.mapcalc expression='{mapcalc_friction(friction)}'"),
        ("r.walk", f"r.walk elevation=dem friction=friction output=cost outdir=dir "
                   f"start_coordinates={a[0]!r},{a[1]!r} stop_coordinates={b[0]!r},{b[1]!r} "
                   f"walk_coeff={m['walk_coeff']} slope_factor={m['slope_factor']} lambda={m['lambda']}"),
        ("r.drain", f"r.drain -d input=cost direction=dir output=route drain=route "
                    f"start_coordinates={b[0]!r},{b[1]!r}"),
        ("v.out.ogr", f"v.out.ogr input=route output='{out}' format=GeoJSON"),
        ("end", "true"),
    ]
    lines = ["set -e"]
    for name, cmd in steps:
        lines += [f'echo "@stage {name} $(date +%s.%N)" >&2', cmd]
    return "\n".join(lines) + "\n"


def grass_stages(log: Path) -> dict:
    """Seconds of each GRASS step from the stage markers (the rest of the wall time is
    GRASS's start-up, location creation and clean-up)."""
    marks = []
    for ln in log.read_text(errors="replace").splitlines():
        if ln.startswith("@stage "):
            name, t = ln[7:].rsplit(" ", 1)
            marks.append((name, float(t)))
    return {n: round(t1 - t0, 3) for (n, t0), (_, t1) in zip(marks, marks[1:])}


GNU_TIME = Path("/usr/bin/time")

# A tiny launcher for machines without GNU time: a child's peak RSS at wait4 includes the
# memory of the process it was forked from, so the measured command must be started from a
# small process, never from this one (numpy, rasterio and the scored field live here).
_LAUNCHER = (
    "import json,os,sys\n"
    "pid=os.fork()\n"
    "if pid==0:\n"
    "    os.execvp(sys.argv[2],sys.argv[2:])\n"
    "_,st,ru=os.wait4(pid,0)\n"
    "open(sys.argv[1],'w').write(json.dumps([ru.ru_maxrss,ru.ru_utime,ru.ru_stime,os.waitstatus_to_exitcode(st)]))\n"
    "sys.exit(0)\n")


def timed(cmd: list[str], stdout: Path, stderr: Path) -> dict:
    """Run one process tree: wall seconds, peak RSS (the largest single process, as the kernel
    accounts it at wait4), CPU seconds, exit code. Through ``/usr/bin/time`` (GNU time) where
    it is installed, else through a small Python launcher (a few MB of its own in the peak)."""
    acct = stdout.with_suffix(".rusage")
    gnu_time = GNU_TIME
    if gnu_time.exists():
        wrap = [str(gnu_time), "-o", str(acct), "-f", "%M %U %S %x"]
    else:
        wrap = [sys.executable, "-S", "-c", _LAUNCHER, str(acct)]
    with open(stdout, "wb") as fout, open(stderr, "wb") as ferr:
        t0 = time.perf_counter()
        rc = subprocess.run(wrap + cmd, stdout=fout, stderr=ferr).returncode
        wall = time.perf_counter() - t0
    text = acct.read_text().split() if acct.exists() else []
    if gnu_time.exists():
        fields = text[-4:]  # GNU time writes "Command exited with non-zero status N" first
        maxrss_kb, user, sys_s, code = float(fields[0]), float(fields[1]), float(fields[2]), int(fields[3])
    else:
        maxrss_kb, user, sys_s, code = json.loads(" ".join(text))
    return {"wall_s": wall, "peak_rss_mb": maxrss_kb / 1024.0, "user_s": user, "sys_s": sys_s,
            "rc": code if rc == 0 or code else rc}


def sampled(cmd: list[str], stdout: Path, stderr: Path, env: dict | None = None) -> dict:
    """Run ``cmd`` reading its stderr as it comes: each line with its time and the process's
    RSS then, and the RSS every 0.05 s (the profile run; not a timed measurement)."""
    lines, samples, done = [], [], threading.Event()
    with open(stdout, "wb") as fout:
        t0 = time.perf_counter()
        p = subprocess.Popen(cmd, stdout=fout, stderr=subprocess.PIPE, env=env)

        def rss_mb() -> float:
            try:
                with open(f"/proc/{p.pid}/status") as fh:
                    for ln in fh:
                        if ln.startswith("VmRSS:"):
                            return int(ln.split()[1]) / 1024.0
            except OSError:
                pass
            return float("nan")

        def sample():
            while not done.wait(0.05):
                samples.append((time.perf_counter() - t0, rss_mb()))

        th = threading.Thread(target=sample, daemon=True)
        th.start()
        with open(stderr, "wb") as ferr:
            for ln in p.stderr:
                ferr.write(ln)
                lines.append([round(time.perf_counter() - t0, 3), round(rss_mb(), 1),
                              ln.decode(errors="replace").rstrip()])
        p.wait()
        done.set()
        th.join()
    return {"wall_s": time.perf_counter() - t0, "rc": p.returncode, "stderr_lines": lines, "rss_samples": samples}


def check(rec: dict, what: str, stderr: Path) -> None:
    if rec["rc"] != 0:
        tail = stderr.read_text(errors="replace").strip().splitlines()[-5:]
        raise SystemExit(f"benchmark_grass: {what} exited {rec['rc']}: " + " | ".join(tail))


# ---------------------------------------------------------------- scoring
def read_geojson_line(path: Path, dst_crs):
    """(xs, ys) of the LineString(s) in ``path``, in ``dst_crs``; a GeoJSON without a
    ``crs`` member is RFC 7946 lon/lat."""
    import numpy as np
    from rasterio.crs import CRS
    from rasterio.warp import transform

    g = json.loads(path.read_text())
    pts = []
    for f in g["features"]:
        geom = f["geometry"]
        parts = [geom["coordinates"]] if geom["type"] == "LineString" else geom["coordinates"]
        for part in parts:
            pts.extend(p[:2] for p in part)
    xs, ys = np.array(pts, float).T
    name = (g.get("crs") or {}).get("properties", {}).get("name", "EPSG:4326")
    src = CRS.from_user_input(name.replace("urn:ogc:def:crs:", "").replace("::", ":"))
    if dst_crs is not None and src != dst_crs:
        xs, ys = (np.asarray(v) for v in transform(src, dst_crs, xs, ys))
    return xs, ys


def score(dem: Path, lc: Path, vehicle: str, grass_route: Path, ours_route: Path, a) -> dict:
    import numpy as np

    import ompl_field as of
    from ompl_field.physics import Physics

    field = of.FieldModel.from_files(dem, lc)
    phys = Physics(field, of.vehicle(vehicle))
    out = {}
    for key, path in (("grass", grass_route), ("ours_rescored", ours_route)):
        xs, ys = read_geojson_line(path, field.crs)
        # snap to cell centres (GeoJSON rounding); r.drain traces goal -> start: reverse it
        left, _, _, top = field.bounds
        cs = field.cell_size
        xs = left + (np.floor((xs - left) / cs) + 0.5) * cs
        ys = top - (np.floor((top - ys) / cs) + 0.5) * cs
        if np.hypot(xs[-1] - a[0], ys[-1] - a[1]) < np.hypot(xs[0] - a[0], ys[0] - a[1]):
            xs, ys = xs[::-1], ys[::-1]
        route = of.Route.from_points(phys, xs, ys)
        out[key] = {"energy_j": route.energy_j, "length_m": route.length_m, "n_vertices": int(len(xs)),
                    "slope_violations": int(route.slope_violations), "turn_violations": int(route.turn_violations),
                    "starts_at_start": bool(np.hypot(xs[0] - a[0], ys[0] - a[1]) < field.cell_size)}
    return out


# ---------------------------------------------------------------- profile
def profile_ours(cmd: list[str], work: Path) -> dict:
    """One extra ompl-field run: -v stage lines with time and RSS, cProfile's heaviest calls.

    The command runs in a worker thread and leaves with ``os._exit``, so ``python -m
    cProfile`` would see an idle main thread and write nothing; the CLI itself profiles
    the command's thread when ``OMPL_FIELD_PROFILE`` names a file (``ompl_field.cli._interrupt``)."""
    import pstats

    prof = work / "ours.prof"
    prof.unlink(missing_ok=True)
    env = {**os.environ, "OMPL_FIELD_PROFILE": str(prof)}
    rec = sampled(cmd, work / "prof.out", work / "prof.err", env=env)
    check(rec, f"profiled {cmd[0]}", work / "prof.err")
    if not prof.exists():
        raise SystemExit(f"benchmark_grass: the profiled run wrote no {prof} (an ompl-field without "
                         f"OMPL_FIELD_PROFILE?)")
    samples = rec.pop("rss_samples")
    lines = [ln for ln in rec.pop("stderr_lines") if ln[2].startswith("ompl-field:")]
    st = pstats.Stats(str(prof))

    def top(idx, only_ours):
        rows = [(k, v) for k, v in st.stats.items() if not only_ours or "ompl_field" in k[0]]
        rows = sorted(rows, key=lambda kv: -kv[1][idx])[:12]
        return [[f"{Path(k[0]).name}:{k[1]}:{k[2]}", round(v[idx], 3), int(v[1])] for k, v in rows]

    # RSS over the run, one sample per ~0.5 s (the sampled peak is reported on its own)
    coarse, last = [], -1.0
    for t, mb in samples:
        if t - last >= 0.5:
            coarse.append([round(t, 2), round(mb, 1)])
            last = t
    return {"bench": "grass-vs-ompl-field-profile", "note": "ompl-field under -v and cProfile (slower than the "
            "timed runs); stage lines as [seconds, RSS MB, line]; profile of the command's thread",
            "wall_s": rec["wall_s"], "profiled_s": round(st.total_tt, 3),
            "peak_rss_mb_sampled": max((mb for _, mb in samples if mb == mb), default=None),
            "stage_lines": lines, "rss_mb_over_time": coarse,
            "top_cumulative_s (ompl_field functions: [name, s, calls])": top(3, True),
            "top_own_s (any function)": top(2, False)}


# ---------------------------------------------------------------- main
def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=3601, help="tile rows = columns (default 3601, one SRTM tile)")
    ap.add_argument("--runs", type=int, default=3, help="timed runs of each (default 3)")
    ap.add_argument("--keep", type=Path, default=None,
                    help="keep the GeoTIFFs in this folder (reused when already there at this size)")
    ap.add_argument("--grass-model", choices=sorted(GRASS_MODELS), default="closest",
                    help="r.walk coefficients: closest to our energy (default) or r.walk's Langmuir defaults")
    ap.add_argument("--vehicle", default="medium", help="vehicle for ompl-field and for scoring (default medium)")
    ap.add_argument("--profile", action="store_true", help="one more ompl-field run under -v and cProfile")
    ap.add_argument("--phase", choices=("make",), default=None, help=argparse.SUPPRESS)
    ap.add_argument("--dir", type=Path, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.phase == "make":
        make_tile(args.size, args.dir)
        return 0
    if args.runs < 1 or args.size < 16:
        ap.error("--runs must be >= 1 and --size >= 16")
    grass = shutil.which("grass")
    if grass is None:
        msg = "grass not on PATH: install GRASS GIS (Debian: apt-get install grass-core) to run this benchmark"
        print(f"benchmark_grass: skipped: {msg}", file=sys.stderr)
        emit({"bench": "grass-vs-ompl-field", "skipped": msg})
        return 0
    if shutil.which("ompl-field") is None:
        raise SystemExit("benchmark_grass: ompl-field is not on PATH (pip install -e . in this environment)")
    from ompl_field.friction import load_friction

    friction = load_friction("paper")
    v = subprocess.run([grass, "--version"], capture_output=True, text=True)
    version = next((ln.strip() for ln in (v.stdout + v.stderr).splitlines() if ln.startswith("GRASS")), "GRASS GIS")

    with tempfile.TemporaryDirectory(prefix="bench-grass-") as tmp:
        tmp = Path(tmp)
        d = args.keep or tmp / "tile"
        d.mkdir(parents=True, exist_ok=True)
        dem, lc = d / "dem.tif", d / "lc.tif"
        if dem.exists() and lc.exists():
            if tile_shape(dem) != (args.size, args.size):
                raise SystemExit(f"benchmark_grass: {dem} is {tile_shape(dem)}, not {args.size}x{args.size}: "
                                 f"give --keep another folder")
        else:
            t = time.perf_counter()
            subprocess.run([sys.executable, __file__, "--phase", "make", "--size", str(args.size), "--dir", str(d)],
                           check=True)
            emit({"bench": "grass-tile-make", "size": args.size, "seconds": time.perf_counter() - t})
        a, b = pick_points(dem, lc, friction)
        work = tmp / "work"
        work.mkdir()
        ours_out, grass_out = work / "ours" / "route.geojson", work / "grass-route.geojson"
        ours_out.parent.mkdir()
        job = work / "job.sh"
        job.write_text(grass_job(dem, lc, a, b, grass_out, args.grass_model, friction))
        ours = ours_cmd(dem, lc, a, b, ours_out, args.vehicle)

        def run_ours():
            rec = timed(ours, work / "ours.out", work / "ours.err")
            check(rec, "ompl-field plan", work / "ours.err")
            return rec

        def run_grass():
            loc = work / "grassdata" / "loc"
            shutil.rmtree(loc.parent, ignore_errors=True)
            loc.parent.mkdir()
            grass_out.unlink(missing_ok=True)
            rec = timed([grass, "-c", str(dem), str(loc), "--exec", "sh", str(job)], work / "grass.out",
                        work / "grass.err")
            check(rec, "grass --exec", work / "grass.err")
            if not grass_out.exists():
                raise SystemExit(f"benchmark_grass: GRASS wrote no {grass_out.name}; see its log")
            shutil.rmtree(loc.parent, ignore_errors=True)
            rec["stages"] = grass_stages(work / "grass.err")
            return rec

        run_ours()  # warm-up: numba's on-disk cache, the page cache
        run_grass()
        pairs = [(run_ours(), run_grass()) for _ in range(args.runs)]
        ours_json = json.loads((work / "ours.out").read_text())
        scored = score(dem, lc, args.vehicle, grass_out, ours_out, a)

        o_wall = [p[0]["wall_s"] for p in pairs]
        g_wall = [p[1]["wall_s"] for p in pairs]
        o_mem = [p[0]["peak_rss_mb"] for p in pairs]
        g_mem = [p[1]["peak_rss_mb"] for p in pairs]
        e_ours, e_grass = ours_json["energy_j"], scored["grass"]["energy_j"]
        rows, cols = tile_shape(dem)
        emit({
            "bench": "grass-vs-ompl-field", "size": args.size, "cells": rows * cols, "cell_size_m": 30.0,
            "start": list(a), "goal": list(b), "runs": args.runs, "vehicle": args.vehicle,
            "ompl_field": {"wall_s": spread(o_wall), "peak_rss_mb": spread(o_mem),
                           "cpu_s": spread([p[0]["user_s"] + p[0]["sys_s"] for p in pairs]),
                           "planner_seconds_last_run": ours_json.get("seconds"),
                           "command": "ompl-field plan --dem dem.tif --landcover lc.tif --start X,Y --goal X,Y "
                                      "--out route.geojson --json --no-refine"},
            "grass": {"version": version, "wall_s": spread(g_wall), "peak_rss_mb": spread(g_mem),
                      "cpu_s": spread([p[1]["user_s"] + p[1]["sys_s"] for p in pairs]),
                      "stages_s_median": {k: statistics.median(p[1]["stages"].get(k, float("nan")) for p in pairs)
                                          for k in pairs[0][1]["stages"]},
                      "model": args.grass_model, "r.walk": GRASS_MODELS[args.grass_model],
                      "pipeline": "grass -c dem.tif LOC --exec: r.in.gdal x2, r.mapcalc friction, r.walk, "
                                  "r.drain -d, v.out.ogr GeoJSON"},
            "ratio_time": spread([o / g for o, g in zip(o_wall, g_wall)]),
            "ratio_memory": spread([o / g for o, g in zip(o_mem, g_mem)]),
            "ratio_cpu": spread([(o["user_s"] + o["sys_s"]) / (g["user_s"] + g["sys_s"]) for o, g in pairs]),
            "energy": {"ompl_field_j": e_ours, "grass_scored_j": e_grass,
                       "grass_vs_ours": e_grass / e_ours - 1.0,
                       "ours_rescored_from_geojson_j": scored["ours_rescored"]["energy_j"],
                       "grass_route": scored["grass"],
                       "ours_route": {k: ours_json.get(k) for k in ("length_m", "n_vertices", "slope_violations",
                                                                    "turn_violations")}},
            "target": {"ratio_time": 0.5, "ratio_memory": 1.0},
        })
        if args.profile:
            emit(profile_ours(ours_cmd(dem, lc, a, b, ours_out, args.vehicle, verbose=True), work))
    return 0


if __name__ == "__main__":
    sys.exit(main())
