"""Kernel benchmark: JSON lines comparing the lattice kernel with pyastar2d and
scikit-image MCP_Geometric on the same seeded isotropic random grids, and the heading
lattice (turning rule) against no heading on the demo terrain at 30 m, with and without
the relaxation step, and with a turn table that binds (the relaxation's worst case).

    python examples/benchmark_kernel.py [--sizes 512 1024 2048]

Cost model for the isotropic grids: moving between 8-neighbours p, q costs
``(w_p + w_q) / 2 * length`` (MCP_Geometric's), computed by the kernel as it relaxes a
move (``search.grid_search``; ``ours_cube_s``: the same search reading a stored cube of
move costs, built outside the timing); pyastar2d uses its own model (cost of the entered
cell), so only its time is comparable. The demo rows run ``search.field_search`` as
EnergyAStar does (move costs from the field's arrays in the kernel). Times are wall-clock seconds, warm
(numba compiled beforehand); ratios are what to read on a noisy machine.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from ompl_field.lattice import DC, DR
from ompl_field.search import field_search, grid_search, lattice_search


def iso_costs(w):
    rows, cols = w.shape
    cost = np.full((rows, cols, 8), np.inf).transpose(2, 0, 1)  # cell-major, as Physics.lattice
    for k in range(8):
        dr, dc = int(DR[k]), int(DC[k])
        L = math.sqrt(2.0) if k % 2 else 1.0
        r0, r1 = max(0, -dr), rows - max(0, dr)
        c0, c1 = max(0, -dc), cols - max(0, dc)
        cost[k, r0:r1, c0:c1] = 0.5 * (w[r0:r1, c0:c1] + w[r0 + dr:r1 + dr, c0 + dc:c1 + dc]) * L
    return cost


def best_of(fn, repeat=3):
    out, best = None, math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[512, 1024, 2048])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    small = np.ones((8, 8))
    lattice_search(iso_costs(small), (0, 0), [(7, 7)], cell_size=1.0, h_a=1.0)  # compile
    grid_search(small, (0, 0), [(7, 7)])
    for n in args.sizes:
        rng = np.random.default_rng(args.seed)
        w = rng.uniform(1.0, 10.0, (n, n))
        cost = iso_costs(w)
        s, g = (0, 0), (n - 1, n - 1)
        res, t_ours = best_of(lambda: grid_search(w, s, [g]))
        res_c, t_cube = best_of(lambda: lattice_search(cost, s, [g], cell_size=1.0, h_a=float(w.min()), h_b=0.0))
        del cost
        rec = {"bench": "isotropic", "n": n, "ours_s": t_ours, "ours_cost": float(res.costs[0]),
               "ours_expansions": res.expansions, "ours_cube_s": t_cube,
               "cube_same_cost": bool(res_c.costs[0] == res.costs[0])}
        try:
            import pyastar2d

            w32 = w.astype(np.float32)
            _, t_py = best_of(lambda: pyastar2d.astar_path(w32, s, g, allow_diagonal=True))
            rec.update(pyastar2d_s=t_py, ratio_vs_pyastar2d=t_ours / t_py)
        except ImportError:
            rec["pyastar2d"] = "not installed"
        try:
            from skimage.graph import MCP_Geometric

            def mcp():
                m = MCP_Geometric(w, fully_connected=True)
                cum, _ = m.find_costs([s], [g])
                return cum[g]

            mc, t_mcp = best_of(mcp)  # (best of 3, as ours)
            rec.update(mcp_s=t_mcp, mcp_cost=float(mc), speedup_vs_mcp=t_mcp / t_ours,
                       same_cost_as_mcp=bool(abs(mc - res.costs[0]) <= 1e-9 * mc))
        except ImportError:
            rec["mcp"] = "not installed"
        print(json.dumps(rec), flush=True)

    import ompl_field as of
    from ompl_field.physics import Physics

    f = of.datasets.demo_field(30.0)
    pts = of.datasets.demo_points(f)
    veh = of.vehicle("medium")
    ph = Physics(f, veh)
    sc, gc = f.world_to_cell(*pts["A"]), f.world_to_cell(*pts["B"])

    def run(**kw):
        return field_search(ph, sc, [gc], **kw)

    r_head, t_head = best_of(lambda: run())
    r_flat, t_flat = best_of(lambda: run(turning=False))
    r_full, t_full = best_of(lambda: run(relax=False))
    print(json.dumps({"bench": "demo-30m", "cells": int(f.shape[0] * f.shape[1]), "heading_s": t_head,
                      "no_heading_s": t_flat, "ratio_heading_vs_none": t_head / t_flat,
                      "relaxed_route_obeys_turns": r_head.extra.get("heading_goals") == 0,
                      "heading_without_relaxation_s": t_full, "ratio_full_heading_vs_none": t_full / t_flat,
                      "heading_cost_j": float(r_head.costs[0]), "no_heading_cost_j": float(r_flat.costs[0]),
                      "full_heading_cost_j": float(r_full.costs[0])}), flush=True)
    # a turn table that binds (0 and 45 degree turns only): the relaxation is checked,
    # fails, and the heading search runs after it: the worst case of the relaxation step
    h = np.arange(8)
    tight = np.abs((h[None, :] - h[:, None] + 4) % 8 - 4) <= 1
    r_t, t_t = best_of(lambda: run(table=tight))
    r_tf, t_tf = best_of(lambda: run(table=tight, relax=False))
    print(json.dumps({"bench": "demo-30m-binding-turns", "heading_s": t_t, "heading_without_relaxation_s": t_tf,
                      "no_heading_s": t_flat, "ratio_heading_vs_none": t_t / t_flat,
                      "ratio_full_heading_vs_none": t_tf / t_flat, "ratio_full_vs_relaxation_on": t_tf / t_t,
                      "full_heading_expansions": r_tf.expansions, "no_heading_expansions": r_flat.expansions,
                      "heading_goals_after_relaxation": r_t.extra.get("heading_goals"),
                      "cost_j": float(r_t.costs[0]), "cost_without_relaxation_j": float(r_tf.costs[0])}),
          flush=True)


if __name__ == "__main__":
    main()
