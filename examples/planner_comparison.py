"""Planner comparison on one demo query: EnergyAStar vs OMPL's RRT*, InformedRRT*, BIT*,
PRM* and FMT* (and any others named) at 1, 5 and 10 s, through ompl.tools.Benchmark.

Per time limit: the OMPL log, the SQLite database (ompl_benchmark_statistics), the
summary table and two plots. Every solution is scored by the same validators and energy
model. PRM* runs with OMPL's path-length objective (see ompl_field.benchmark). JSON lines
on stdout: one per planner and time limit, with the ratio of the planner's best energy
to EnergyAStar's.

    python examples/planner_comparison.py [--times 1 5 10] [--runs 3] [--pair A B] [--space lattice]
"""

from __future__ import annotations

from _common import demo, emit, parser
import ompl_field as of
from ompl_field.benchmark import run_benchmark, seed_ompl

PLANNERS = ["EnergyAStar", "RRTstar", "InformedRRTstar", "BITstar", "PRMstar", "FMT"]


def main():
    ap = parser(__doc__, "planners")
    ap.add_argument("--times", type=float, nargs="+", default=[1.0, 5.0, 10.0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--pair", nargs=2, default=["A", "B"])
    ap.add_argument("--space", default="lattice", choices=("lattice", "dubins"))
    ap.add_argument("--planners", default=",".join(PLANNERS))
    args = ap.parse_args()
    seed_ompl(args.seed)  # before make_setup starts OMPL's generator: the runs repeat
    field, pts = demo(args.cell_size)
    args.out.mkdir(parents=True, exist_ok=True)
    a, b = args.pair
    for t in args.times:
        ss = of.make_setup(field, args.vehicle, pts[a], pts[b], space=args.space)
        stem = args.out / f"bench_{a}{b}_{args.space}_{t:g}s"
        res = run_benchmark(ss, args.planners, time_limit=t, runs=args.runs, seed=args.seed,
                            log=stem.with_suffix(".log"), db=stem.with_suffix(".db"), progress=True)
        files = res.logs + [res.db] + res.plot(stem)
        print(f"\n{a} -> {b}, {args.space}, {t:g} s per run, {args.runs} runs, vehicle {args.vehicle}")
        print(res.table())
        rows = res.summary()
        ref = next(r for r in rows if r["planner"] == "EnergyAStar")
        for r in rows:
            emit({"bench": "planners", "pair": f"{a}{b}", "space": args.space, "time_limit_s": t, **r,
                  "energy_ratio_vs_energy_astar": r["best_energy_j"] / ref["best_energy_j"],
                  "valid_energy_ratio_vs_energy_astar": r["best_valid_energy_j"] / ref["best_energy_j"]})
        emit({"bench": "files", "time_limit_s": t, "files": files})


if __name__ == "__main__":
    main()
