"""Draw the bend primitives of the turning model (ompl_field.turning) for a vehicle at a
few cell sizes into a PNG (default docs/turning_primitives.png): from a state heading
east and one heading north-east, the single step and the two 45 degree bends with their
runs, with the fillet arcs of radius r_min the vehicle drives through them.

    python examples/turning_primitives_figure.py [--vehicle medium] [--out docs/turning_primitives.png]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ompl_field as of  # noqa: E402
from ompl_field.lattice import DC, DR  # noqa: E402
from ompl_field.turning import bend_runs, uses_primitives  # noqa: E402


def fillet(p0, corner, p1, r):
    """Points of the arc of radius r tangent to p0->corner and corner->p1."""
    u = (corner - p0) / np.linalg.norm(corner - p0)
    v = (p1 - corner) / np.linalg.norm(p1 - corner)
    phi = math.acos(float(np.clip(u @ v, -1, 1)))
    t = r * math.tan(phi / 2)
    a, b = corner - t * u, corner + t * v
    nrm = np.array([-u[1], u[0]]) * np.sign(u[0] * v[1] - u[1] * v[0])
    centre = a + r * nrm
    t0, t1 = (math.atan2(float(q[1] - centre[1]), float(q[0] - centre[0])) for q in (a, b))
    dt = (t1 - t0 + math.pi) % (2 * math.pi) - math.pi
    ang = np.linspace(t0, t0 + dt, 30)
    return centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--vehicle", default="medium")
    ap.add_argument("--out", type=Path, default=Path("docs") / "turning_primitives.png")
    args = ap.parse_args()
    veh = of.vehicle(args.vehicle)
    r = veh.min_turning_radius_m
    cells = (1.0, 2.0, 3.0, 6.0)
    fig, axes = plt.subplots(1, len(cells), figsize=(4.2 * len(cells), 4.6))
    for ax, s in zip(axes, cells):
        n_s, n_d = bend_runs(r, s)
        prim = uses_primitives(r, s)
        for h0, colour in ((0, "tab:blue"), (1, "tab:red")):
            # one step in h0 behind the state, then each primitive
            n0 = (n_s if h0 % 2 == 0 else n_d) if prim else 1
            back = np.array([-DC[h0], DR[h0]], dtype=float) * s * n0  # the run behind the state
            o = np.zeros(2)
            ax.plot([back[0], 0], [back[1], 0], color=colour, lw=1, ls=":")
            for h in (h0, (h0 + 1) % 8, (h0 - 1) % 8):
                n = 1 if h == h0 else (n_s if h % 2 == 0 else n_d)
                if not prim and h != h0:
                    n = 1
                d = np.array([DC[h], -DR[h]], dtype=float) * s
                pts = np.array([o + i * d for i in range(n + 1)])
                ax.plot(pts[:, 0], pts[:, 1], "o-", color=colour, ms=3, lw=1.5 if h == h0 else 2.5)
                if h != h0 and prim:
                    fx, fy = fillet(back, o, pts[-1], r)
                    ax.plot(fx, fy, color="k", lw=0.8)
        span = (max(n_s, n_d) + 1.5) * s * 1.5
        ax.set_xlim(-span * 0.6, span)
        ax.set_ylim(-span * 0.6, span * 0.95)
        ax.set_aspect("equal")
        ax.grid(True, lw=0.3)
        title = (f"{s:g} m cells: bend + run of {n_s} straight / {n_d} diagonal cells" if prim
                 else f"{s:g} m cells: single moves, the paper's ring rule")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("x (m)")
    axes[0].set_ylabel("y (m)")
    fig.suptitle(f"Turning primitives of the {veh.name} vehicle (minimum turning radius {r:g} m); "
                 "blue: from heading E, red: from NE; black: the fillet of radius r_min", fontsize=10)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(args.out)


if __name__ == "__main__":
    main()
