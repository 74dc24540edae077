"""Paper section 3.2 (Fig. 10, Tables 4 and 5): the effect of landcover on the A* algorithm.

Table 4 on A -> B: (a) traditional A* in the 3-D model (surface distance), (b) the
improved A* without landcover (one friction coefficient everywhere), (c) the improved A*
with landcover; and ours, EnergyAStar. Table 5 on A -> B, D -> F and F -> H: the energy
saved against traditional A* by the paper's improved A* and by EnergyAStar, per pair and
on average. All numbers come from these runs (full energy model), none from the paper.

    python examples/paper_table4_5_landcover.py [--out DIR] [--cell-size 90] [--vehicle medium]
"""

from __future__ import annotations

import numpy as np

from _common import demo, emit, parser, save_json
from ompl_field.export import write_png
from ompl_field.planner import PAPER_BASELINES, plan_configs
from ompl_field.route import route_table

TABLE4 = [("(a) traditional-astar-3d", "traditional-astar-3d"), ("(b) paper-astar-no-landcover", "paper-astar-no-landcover"),
          ("(c) paper-astar", "paper-astar"), ("energy-astar (ours)", "energy-astar")]
PAIRS = [("A", "B"), ("D", "F"), ("F", "H")]
TABLE5 = ["traditional-astar-3d", "paper-astar", "energy-astar"]
#: The paper's own figures (abstract and section 3.2; Table 5: savings of A->B, D->F, F->H,
#: and F->H's energies in 1e7 J), quoted for comparison, never used in a computation above.
PAPER_AVERAGE_PCT = 14.7
PAPER_ROWS_PCT = (25.9, 10.6, 4.7)
PAPER_FH_J = (1.68, 1.61)


def main():
    args = parser(__doc__, "table4_5").parse_args()
    field, pts = demo(args.cell_size)
    args.out.mkdir(parents=True, exist_ok=True)
    files = []
    t4 = plan_configs(field, args.vehicle, pts["A"], pts["B"], [(n, PAPER_BASELINES[c]) for n, c in TABLE4])
    print(f"Table 4 - A -> B on {field.name}, vehicle {args.vehicle}; saved against (a)")
    print(route_table(t4, "(a) traditional-astar-3d", by_class=True))
    png = args.out / "fig10_routes_A_B.png"
    write_png(field, [(n, r) for n, r, _ in t4], png, title=f"Fig. 10 - landcover effect, A -> B, {args.vehicle}")
    files.append(str(png))

    rows, savings = [], {"paper-astar": [], "energy-astar": []}
    for a, b in PAIRS:
        rs = plan_configs(field, args.vehicle, pts[a], pts[b], TABLE5)
        ref = rs[0][1]
        for n, r, dt in rs:
            s = None if n == "traditional-astar-3d" else r.saving_vs(ref)
            if s is not None:
                savings[n].append(s)
            rows.append({"path": f"{a}->{b}", "method": n, "length_m": r.length_m, "energy_j": r.energy_j,
                         "saved_pct": s, "violations": r.slope_violations + r.turn_violations, "time_s": dt})
    print()
    print("Table 5 - energy saved against traditional A* (3-D)")
    print(f"{'path':<6}{'method':<24}{'length m':>10}{'energy J':>12}{'saved':>8}")
    for r in rows:
        s = f"{r['saved_pct']:.1f}%" if r["saved_pct"] is not None else "/"
        print(f"{r['path']:<6}{r['method']:<24}{r['length_m']:>10.1f}{r['energy_j']:>12.4g}{s:>8}")
    avg = {n: float(np.mean(v)) for n, v in savings.items()}
    print(f"average saving: paper-astar {avg['paper-astar']:.1f}%, energy-astar {avg['energy-astar']:.1f}%")
    print(f"(the paper reports an average of {PAPER_AVERAGE_PCT}% for its improved A* on its own terrain, but its "
          f"Table 5 rows, {' / '.join(f'{v:g}' for v in PAPER_ROWS_PCT)}%, average {np.mean(PAPER_ROWS_PCT):.1f}%; "
          f"its third row, {PAPER_FH_J[0]:g} -> {PAPER_FH_J[1]:g} x 1e7 J, is "
          f"{100 * (1 - PAPER_FH_J[1] / PAPER_FH_J[0]):.1f}%, not {PAPER_ROWS_PCT[2]:g}%)")
    ref = t4[0][1]
    result = {"experiment": "paper 3.2, Tables 4-5", "field": field.name, "vehicle": args.vehicle,
              "table4": {n: {**r.stats(), "saved_vs_a_pct": r.saving_vs(ref)} for n, r, _ in t4},
              "table5": rows, "average_saving_pct": avg}
    files.append(save_json(result, args.out / "table4_5.json"))
    emit({"experiment": "table4_5", "table5": [{k: r[k] for k in ("path", "method", "energy_j", "saved_pct")}
                                               for r in rows], "average_saving_pct": avg, "files": files})


if __name__ == "__main__":
    main()
