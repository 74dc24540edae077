"""EnergyAStar refined against OMPL's asymptotically optimal samplers on seeded queries.

On the demo terrain (default 30 m cells; ``--field luxembourg``: the SRTM-derived 30"
DEM of Luxembourg shipped with R's terra, landcover by the demo's terrain rules, as
``benchmark_any_angle.py`` reads it), ``--queries`` seeded start/goal pairs of
passable cells ``--min-km`` to ``--max-km`` apart; each is one ``run_benchmark`` of
``EnergyAStar``, ``EnergyAStar[refine=R]``, RRT*, Informed RRT* and BIT* (``--time`` s,
``--runs`` runs). Prints one JSON line per query (best energy per configuration, the
refined EnergyAStar's over the best sampler's) and a summary line.

    python examples/benchmark_configs.py [--cell-size 30] [--queries 3] [--time 5] [--runs 2]
    python examples/benchmark_configs.py --field luxembourg --min-km 25 --max-km 35
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--field", choices=("demo", "luxembourg"), default="demo")
    ap.add_argument("--cell-size", type=float, default=30.0, help="the demo's cell size, m (default 30)")
    ap.add_argument("--cache", type=Path, default=Path.home() / ".cache" / "ompl-field" / "dems",
                    help="where the Luxembourg DEM is unpacked (as benchmark_any_angle.py's --cache)")
    ap.add_argument("--queries", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--min-km", type=float, default=8.0)
    ap.add_argument("--max-km", type=float, default=20.0)
    ap.add_argument("--time", type=float, default=5.0)
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--refine", type=float, default=1.0, help="EnergyAStar[refine=R]'s seconds (default 1)")
    ap.add_argument("--also", nargs="*", default=[],
                    help="more EnergyAStar configurations to run beside them, e.g. 'EnergyAStar[moves=16,refine=1]' "
                         "(each gets its own ratio to the best sampler)")
    args = ap.parse_args()
    from ompl_field.benchmark import run_benchmark, seed_ompl

    seed_ompl(args.seed)
    import ompl.util as ou

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    import ompl_field as of

    tmp_dir = tempfile.TemporaryDirectory()
    if args.field == "luxembourg":
        import sys

        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from benchmark_any_angle import luxembourg

        lux = luxembourg(args.cache, Path(tmp_dir.name))
        if lux is None:
            raise SystemExit("benchmark_configs: terra's elev.tif is not installed and could not be unpacked")
        field = lux
    else:
        field = of.datasets.demo_field(args.cell_size)
    cells = np.argwhere(field.passable)
    rng = np.random.default_rng(args.seed)
    refined = f"EnergyAStar[refine={args.refine:g}]"
    samplers = ["RRTstar", "InformedRRTstar", "BITstar"]
    ratios = []
    also_ratios: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        for q in range(args.queries):
            while True:
                a, b = cells[rng.integers(len(cells), size=2)]
                d = math.hypot(*(a - b)) * field.cell_size / 1000.0
                if args.min_km <= d <= args.max_km:
                    break
            ss = of.make_setup(field, "medium", field.cell_to_world(*a), field.cell_to_world(*b))
            res = run_benchmark(ss, ["EnergyAStar", refined, *args.also, *samplers], time_limit=args.time,
                                runs=args.runs, log=Path(tmp) / f"q{q}.log")
            best = {r["planner"]: r["best_energy_j"] for r in res.summary()}
            sampled = [best[s] for s in samplers if math.isfinite(best[s])]
            ratio = best[refined] / min(sampled) if sampled else math.nan
            ratios.append(ratio)
            also = {c: best[c] / min(sampled) if sampled else math.nan for c in args.also}
            for c, v in also.items():
                also_ratios.setdefault(c, []).append(v)
            print(json.dumps({"query": q, "km": round(d, 2), "best_energy_j": best,
                              "refined_over_best_sampler": ratio, "also_over_best_sampler": also}), flush=True)
    tmp_dir.cleanup()
    print(json.dumps({"summary": True, "field": args.field, "cell_size_m": field.cell_size, "time_s": args.time, "runs": args.runs,
                      "refine_s": args.refine, "ratios": ratios,
                      "max_ratio": max(ratios) if ratios else None,
                      "also_max_ratio": {c: max(v) for c, v in also_ratios.items()}}), flush=True)


if __name__ == "__main__":
    main()
