"""Paper section 3.1 (Fig. 9 a-c): the effect of terrain on the A* algorithm, A -> B.

(a) traditional A* in the plane, (b) the improved A* with landcover but without the
terrain factor (friction work on the plane), (c) the improved A* with landcover and
terrain; and ours, EnergyAStar (the same energy as (c), optimal on the lattice). Every
route is scored by the full energy model. Prints the table and JSON, saves the map and
the elevation profiles.

    python examples/paper_fig9_terrain.py [--out DIR] [--cell-size 90] [--vehicle medium]
"""

from __future__ import annotations

import numpy as np

from _common import demo, emit, parser, save_json
from ompl_field.export import save_figure, write_png
from ompl_field.planner import plan_configs
from ompl_field.route import route_table

CONFIGS = [("(a) traditional-astar", "traditional-astar"), ("(b) paper-astar-no-terrain", "paper-astar-no-terrain"),
           ("(c) paper-astar", "paper-astar"), ("energy-astar (ours)", "energy-astar")]


def profile_png(routes, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4), dpi=110)
    for name, r, _ in routes:
        s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(r.xs), np.diff(r.ys)))])
        ax.plot(s, r.zs, label=f"{name}: {r.energy_j / 1e6:.0f} MJ, max climb {r.extra['max_climb_deg']:.1f} deg")
    ax.set_xlabel("distance along route (m)")
    ax.set_ylabel("elevation (m)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path)


def main():
    args = parser(__doc__, "fig9").parse_args()
    field, pts = demo(args.cell_size)
    from ompl_field.planner import PAPER_BASELINES

    routes = plan_configs(field, args.vehicle, pts["A"], pts["B"],
                          [(label, PAPER_BASELINES[cfg]) for label, cfg in CONFIGS])
    for _, r, _ in routes:
        fx, fy = r.xs, r.ys
        dz = np.diff(r.zs)
        d = np.hypot(np.diff(fx), np.diff(fy))
        r.extra["max_climb_deg"] = float(np.degrees(np.arctan2(dz, d)).max()) if len(d) else 0.0
    args.out.mkdir(parents=True, exist_ok=True)
    files = []
    png = args.out / "fig9_routes.png"
    write_png(field, [(n, r) for n, r, _ in routes], png, title=f"Fig. 9 - terrain effect, A -> B, {args.vehicle}")
    files.append(str(png))
    files.append(profile_png(routes, args.out / "fig9_profiles.png"))
    print(f"Fig. 9 - A -> B on {field.name} ({field.cell_size:g} m), vehicle {args.vehicle}; "
          f"saved against (a)")
    print(route_table(routes, "(a) traditional-astar", by_class=True))
    ref = routes[0][1]
    result = {"experiment": "paper 3.1, Fig. 9", "field": field.name, "vehicle": args.vehicle,
              "routes": {n: {**r.stats(), "saved_vs_a_pct": r.saving_vs(ref)} for n, r, _ in routes}}
    files.append(save_json(result, args.out / "fig9.json"))
    emit({"experiment": "fig9", **{n: {"energy_j": r.energy_j, "length_m": r.length_m,
                                       "max_climb_deg": r.extra["max_climb_deg"], "saved_vs_a_pct": r.saving_vs(ref)}
                                   for n, r, _ in routes}, "files": files})


if __name__ == "__main__":
    main()
