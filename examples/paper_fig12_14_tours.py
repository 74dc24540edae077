"""Paper section 3.3 (Fig. 12-14): medium vs large vehicle on the 9-target tour C -> ... -> E.

For each vehicle: the visiting order and its energy (exact Held-Karp on the EnergyAStar
leg matrix, and the paper's PSO with our memetic steps beside it), the driving-direction
slope histogram of the B -> D route (Fig. 13) and the turning-angle counts of the whole
tour (Fig. 14). Prints the tables and JSON, saves the tour maps and the histograms.

    python examples/paper_fig12_14_tours.py [--out DIR] [--cell-size 90] [--seed 0]
"""

from __future__ import annotations

import numpy as np

from _common import demo, emit, parser, save_json
import ompl_field as of
from ompl_field.export import save_figure
from ompl_field.planner import plan_configs
from ompl_field.route import SLOPE_BINS

VEHICLES = ("medium", "large")


def abs_hist(route):
    """Length share (%) of |driving slope| in 5-degree bins 0..50."""
    h = np.array([route.slope_histogram[f"{lo:g}..{lo + 5:g}"] for lo in SLOPE_BINS[:-1]])
    mid = (SLOPE_BINS[:-1] + SLOPE_BINS[1:]) / 2
    out = np.zeros(10)
    for w, m in zip(h, mid):
        out[min(int(abs(m) // 5), 9)] += w
    return 100.0 * out / max(out.sum(), 1e-12)


def figures(res, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=110)
    w = 1.8
    for i, v in enumerate(VEHICLES):
        axes[0].bar(np.arange(0, 50, 5) + 2.5 + (i - 0.5) * w, res[v]["bd_slope_pct"], width=w, label=v)
        tc = res[v]["turns"]
        axes[1].bar(np.arange(4) + (i - 0.5) * 0.38, [tc[a] for a in ("45", "90", "135", "180")], width=0.38,
                    label=f"{v}: {res[v]['bends']} bends")
    axes[0].set_xlabel("|slope| in the driving direction (deg), B -> D")
    axes[0].set_ylabel("share of route length (%)")
    axes[0].set_title("Fig. 13 - slope statistics", fontsize=9)
    axes[1].set_xticks(range(4))
    axes[1].set_xticklabels(["45", "90", "135", "180"])
    axes[1].set_xlabel("turning angle (deg), whole tour")
    axes[1].set_ylabel("count")
    axes[1].set_title("Fig. 14 - turning angle statistics", fontsize=9)
    for ax in axes:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def main():
    ap = parser(__doc__, "fig12_14")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    field, pts = demo(args.cell_size)
    args.out.mkdir(parents=True, exist_ok=True)
    files, res = [], {}
    for v in VEHICLES:
        t = of.plan_tour(field, v, pts, start="C", end="E", solver="exact")
        tp = of.plan_tour(field, v, pts, start="C", end="E", solver="pso", seed=args.seed)
        files += t.write(args.out / f"fig12_tour_{v}.geojson")
        _, bd, _ = plan_configs(field, v, pts["B"], pts["D"], ["energy-astar"])[0]
        turns = {a: sum(leg["route"].turn_counts[a] for leg in t.legs) for a in ("0", "45", "90", "135", "180")}
        bends = turns["45"] + turns["90"] + turns["135"] + turns["180"]
        res[v] = {"order": t.order, "energy_j": t.energy_j, "pso_order": tp.order, "pso_energy_j": tp.energy_j,
                  "pso_gap": tp.gap, "legs": t.summary()["legs"], "bd_slope_pct": abs_hist(bd).tolist(),
                  "bd_length_m": bd.length_m, "turns": turns, "bends": bends,
                  "turn_share_pct": {a: 100.0 * turns[a] / bends if bends else 0.0 for a in ("45", "90", "135")}}
    files.append(figures(res, args.out / "fig13_14_slopes_turns.png"))
    print(f"Fig. 12 - 9-target tour C -> ... -> E on {field.name} (paper: C G I A B D F H E for both vehicles)")
    for v in VEHICLES:
        r = res[v]
        print(f"  {v:<7} exact: {' -> '.join(r['order'])}  {r['energy_j']:.4g} J;  "
              f"PSO (seed {args.seed}): {' -> '.join(r['pso_order'])}  gap {100 * r['pso_gap']:.2f}%")
    print("Fig. 13 - B -> D, share of length with |slope| in 0-5 deg / 5-15 / 15+ deg")
    for v in VEHICLES:
        p = res[v]["bd_slope_pct"]
        print(f"  {v:<7} {p[0]:5.1f}% / {p[1] + p[2]:5.1f}% / {sum(p[3:]):5.1f}%   ({res[v]['bd_length_m']:.0f} m)")
    print("Fig. 14 - bends over the tour (45 / 90 / 135 deg share)")
    for v in VEHICLES:
        s = res[v]["turn_share_pct"]
        print(f"  {v:<7} {res[v]['bends']:4d} bends: {s['45']:.1f}% / {s['90']:.1f}% / {s['135']:.1f}%")
    files.append(save_json({"experiment": "paper 3.3, Fig. 12-14", "field": field.name, "vehicles": res},
                           args.out / "fig12_14.json"))
    emit({"experiment": "fig12_14", **{v: {k: res[v][k] for k in ("order", "energy_j", "pso_gap", "bends",
                                                                 "turn_share_pct")} for v in VEHICLES},
          "files": files})


if __name__ == "__main__":
    main()
