"""Paper section 3.3 (Fig. 12-14): medium vs large vehicle on the 9-target tour C -> ... -> E.

For each vehicle: the visiting order and its energy (exact Held-Karp on the EnergyAStar
leg matrix, and the paper's PSO with our memetic steps beside it), the driving-direction
slope histogram of the B -> D route (Fig. 13) and the turning-angle counts of the whole
tour (Fig. 14). Prints the tables and JSON, saves the tour maps and the histograms.

The turning rule forbids nothing but U-turns on the demo's 90 m (and the paper's 30 m)
cells, so the tour's turn statistics say nothing about it. The script therefore also
prints, for every vehicle preset, the cell size from which the rule (6 m path width)
forbids only U-turns, computed from ``Vehicle.allowed_turns``, and plans S -> T on a
900 m window of the demo resampled to 6 m (``datasets.demo_turning_window``) where the
medium and the large vehicle take different routes because of turning: each vehicle's
route with and without the rule, the paper's cell search beside it (both readings of its
bend rule), and the turn counts.

    python examples/paper_fig12_14_tours.py [--out DIR] [--cell-size 90] [--seed 0] [--fine-cell-size 6]
"""

from __future__ import annotations

import numpy as np

from _common import demo, emit, parser, save_json
import ompl_field as of
from ompl_field.export import save_figure, write_png
from ompl_field.planner import PAPER_BASELINES, plan_configs
from ompl_field.route import SLOPE_BINS
from ompl_field.vehicles import VEHICLES as PRESETS

VEHICLES = ("medium", "large")
PATH_WIDTH = 6.0


def only_u_turns_from(vehicle, path_width=PATH_WIDTH):
    """Smallest cell size (m, to 1e-6) from which ``vehicle.allowed_turns`` forbids only
    U-turns (bisection; the table only loosens as cells grow)."""
    u_only = np.array([[(b - a) % 8 != 4 for b in range(8)] for a in range(8)])
    lo, hi = 0.1, 100.0
    while hi - lo > 1e-6:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if (vehicle.allowed_turns(mid, path_width) == u_only).all() else (mid, hi)
    return hi


def short_90(route):
    """90-degree turns between two straight (not diagonal) moves at the route's vertices."""
    h = np.round(np.degrees(np.arctan2(np.diff(route.ys), np.diff(route.xs))) / 45.0).astype(int) % 8
    return int(sum((b - a) % 8 in (2, 6) and a % 2 == 0 for a, b in zip(h[:-1], h[1:])))


def turning_case(cell_size, out):
    """S -> T on the demo window at ``cell_size``: per vehicle, EnergyAStar with and without
    the turning rule, and the paper's cell search; returns (result dict, files)."""
    field, pts = of.datasets.demo_turning_window(cell_size)
    res = {"field": field.name, "cell_size_m": field.cell_size, "S": pts["S"], "T": pts["T"]}
    routes = []
    for v in VEHICLES:
        cfgs = [("energy-astar", PAPER_BASELINES["energy-astar"]),
                ("energy-astar, no turning rule", PAPER_BASELINES["energy-astar"].replace(turning=False)),
                ("paper-astar", PAPER_BASELINES["paper-astar"]),
                ("paper-astar, bend=move", PAPER_BASELINES["paper-astar"].replace(bend="move"))]
        rows = {}
        for name, cfg in cfgs:
            try:
                _, r, _ = plan_configs(field, v, pts["S"], pts["T"], [(name, cfg)])[0]
            except of.NoRouteError:
                rows[name] = None
                continue
            rows[name] = {"energy_j": r.energy_j, "length_m": r.length_m, "turn_counts": r.turn_counts,
                          "short_90": short_90(r), "turn_violations": r.turn_violations,
                          "slope_violations": r.slope_violations}
            if name == "energy-astar":
                routes.append((f"{v} (EnergyAStar)", r))
        ours, free = rows["energy-astar"], rows["energy-astar, no turning rule"]
        rows["turning_rule_costs_pct"] = 100.0 * (ours["energy_j"] / free["energy_j"] - 1.0)
        res[v] = rows
    png = out / "fig14_turning_window.png"
    write_png(field, routes, png, title=f"S -> T at {field.cell_size:g} m: the turning rule binds")
    return res, [str(png)]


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
    ap.add_argument("--fine-cell-size", type=float, default=6.0, help="cell size of the turning case, m (default 6)")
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
    thresholds = {n: only_u_turns_from(v) for n, v in PRESETS.items()}
    print(f"Turning rule ({PATH_WIDTH:g} m path width): it forbids nothing but U-turns from these cell sizes on")
    print("  " + ", ".join(f"{n} {t:.2f} m" for n, t in thresholds.items()))
    tc, tc_files = turning_case(args.fine_cell_size, args.out)
    files += tc_files
    print(f"Where it binds - S -> T on {tc['field']} (a 900 m window of the demo):")
    for v in VEHICLES:
        for name in ("energy-astar", "energy-astar, no turning rule", "paper-astar", "paper-astar, bend=move"):
            r = tc[v][name]
            if r is None:
                print(f"  {v:<7} {name:<30} no route")
                continue
            t = r["turn_counts"]
            print(f"  {v:<7} {name:<30} {r['energy_j']:.4g} J  {r['length_m']:6.0f} m  turns 45/90/135: "
                  f"{t['45']}/{t['90']}/{t['135']} (90 between straight moves: {r['short_90']})")
        print(f"  {v:<7} the turning rule costs {tc[v]['turning_rule_costs_pct']:+.2f}% energy")
    files.append(save_json({"experiment": "paper 3.3, Fig. 12-14", "field": field.name, "vehicles": res,
                            "only_u_turns_from_m": thresholds, "turning_case": tc}, args.out / "fig12_14.json"))
    emit({"experiment": "fig12_14", **{v: {k: res[v][k] for k in ("order", "energy_j", "pso_gap", "bends",
                                                                 "turn_share_pct")} for v in VEHICLES},
          "only_u_turns_from_m": thresholds, "turning_case": tc, "files": files})


if __name__ == "__main__":
    main()
