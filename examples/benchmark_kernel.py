"""Kernel benchmark: JSON lines comparing the lattice kernel with pyastar2d and
scikit-image MCP_Geometric on the same seeded isotropic random grids, and the heading
lattice (turning rule) against no heading on the demo terrain at 30 m, with and without
the relaxation step, and with a turn table that binds (the relaxation's worst case).

    python examples/benchmark_kernel.py [--sizes 512 1024 2048] [--rounds 5]

Cost model for the isotropic grids: moving between 8-neighbours p, q costs
``(w_p + w_q) / 2 * length`` (MCP_Geometric's), computed by the kernel as it relaxes a
move (``search.grid_search``; ``ours_cube_s``: the same search reading a stored cube of
move costs, built outside the timing); pyastar2d uses its own model (cost of the entered
cell), so only its time is comparable. The demo rows run ``search.field_search`` as
EnergyAStar does (move costs from the field's arrays in the kernel). Times are wall-clock seconds, warm
(numba compiled beforehand); ratios are what to read on a noisy machine. The searches of a
row run in turn, ``--rounds`` times (ours, pyastar2d, MCP, ours, ...; on the demo the five
searches): the ``*_s`` figures are each one's best, the ratios the median of the rounds'
ratios.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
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


def in_turn(fns, rounds):
    """Run each of ``fns`` (name -> callable) once per round, in turn, ``rounds`` times
    (A B C A B C ...): the last results and each one's times, round by round, so the
    ratios pair runs of the same moment while the machine's speed drifts."""
    out, times = {}, {k: [] for k in fns}
    for _ in range(rounds):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            out[k] = fn()
            times[k].append(time.perf_counter() - t0)
    return out, times


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[512, 1024, 2048])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rounds", type=int, default=5,
                    help="rounds of runs, each search (ours and the peers) once per round, in turn (default 5)")
    args = ap.parse_args()
    small = np.ones((8, 8))
    lattice_search(iso_costs(small), (0, 0), [(7, 7)], cell_size=1.0, h_a=1.0)  # compile
    grid_search(small, (0, 0), [(7, 7)])
    for n in args.sizes:
        rng = np.random.default_rng(args.seed)
        w = rng.uniform(1.0, 10.0, (n, n))
        cost = iso_costs(w)
        s, g = (0, 0), (n - 1, n - 1)
        res_c, t_cube = best_of(lambda: lattice_search(cost, s, [g], cell_size=1.0, h_a=float(w.min()), h_b=0.0))
        del cost
        runs = {"ours": lambda: grid_search(w, s, [g])}
        try:
            import pyastar2d

            w32 = w.astype(np.float32)
            runs["pyastar2d"] = lambda: pyastar2d.astar_path(w32, s, g, allow_diagonal=True)
        except ImportError:
            pass
        try:
            from skimage.graph import MCP_Geometric

            def mcp():
                m = MCP_Geometric(w, fully_connected=True)
                cum, _ = m.find_costs([s], [g])
                return cum[g]

            runs["mcp"] = mcp
        except ImportError:
            pass
        out, times = in_turn(runs, args.rounds)
        res, t_ours = out["ours"], min(times["ours"])
        rec = {"bench": "isotropic", "n": n, "rounds": args.rounds, "ours_s": t_ours, "ours_cost": float(res.costs[0]),
               "ours_expansions": res.expansions, "ours_cube_s": t_cube,
               "cube_same_cost": bool(res_c.costs[0] == res.costs[0])}
        if "pyastar2d" in runs:
            rec.update(pyastar2d_s=min(times["pyastar2d"]),
                       ratio_vs_pyastar2d=statistics.median(a / b for a, b in zip(times["ours"], times["pyastar2d"])))
        else:
            rec["pyastar2d"] = "not installed"
        if "mcp" in runs:
            mc = out["mcp"]
            rec.update(mcp_s=min(times["mcp"]), mcp_cost=float(mc),
                       speedup_vs_mcp=statistics.median(b / a for a, b in zip(times["ours"], times["mcp"])),
                       same_cost_as_mcp=bool(abs(mc - res.costs[0]) <= 1e-9 * mc))
        else:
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

    # a turn table that binds (0 and 45 degree turns only): the relaxation is checked,
    # fails, and the heading search runs after it: the worst case of the relaxation step
    h = np.arange(8)
    tight = np.abs((h[None, :] - h[:, None] + 4) % 8 - 4) <= 1
    out, times = in_turn({"head": lambda: run(), "flat": lambda: run(turning=False),
                          "full": lambda: run(relax=False), "tight": lambda: run(table=tight),
                          "tight_full": lambda: run(table=tight, relax=False)}, args.rounds)
    t = {k: min(v) for k, v in times.items()}

    def ratio(a, b):  # the median of the rounds' ratios
        return statistics.median(x / y for x, y in zip(times[a], times[b]))

    r_head, r_flat, r_full, r_t, r_tf = (out[k] for k in ("head", "flat", "full", "tight", "tight_full"))
    print(json.dumps({"bench": "demo-30m", "cells": int(f.shape[0] * f.shape[1]), "rounds": args.rounds,
                      "heading_s": t["head"], "no_heading_s": t["flat"], "ratio_heading_vs_none": ratio("head", "flat"),
                      "relaxed_route_obeys_turns": r_head.extra.get("heading_goals") == 0,
                      "heading_without_relaxation_s": t["full"], "ratio_full_heading_vs_none": ratio("full", "flat"),
                      "heading_cost_j": float(r_head.costs[0]), "no_heading_cost_j": float(r_flat.costs[0]),
                      "full_heading_cost_j": float(r_full.costs[0])}), flush=True)
    print(json.dumps({"bench": "demo-30m-binding-turns", "rounds": args.rounds, "heading_s": t["tight"],
                      "heading_without_relaxation_s": t["tight_full"], "no_heading_s": t["flat"],
                      "ratio_heading_vs_none": ratio("tight", "flat"),
                      "ratio_full_heading_vs_none": ratio("tight_full", "flat"),
                      "ratio_full_vs_relaxation_on": ratio("tight_full", "tight"),
                      "full_heading_expansions": r_tf.expansions, "no_heading_expansions": r_flat.expansions,
                      "heading_goals_after_relaxation": r_t.extra.get("heading_goals"),
                      "cost_j": float(r_t.costs[0]), "cost_without_relaxation_j": float(r_tf.costs[0])}),
          flush=True)

if __name__ == "__main__":
    main()
