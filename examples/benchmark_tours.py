"""Tour benchmark: JSON lines.

1. ``demo-tour``: the 9-target demo tour (C -> ... -> E, as in the paper's section 3.3)
   end to end (leg matrix + order + legs) at ``--cell-size`` metres (default 30, the
   target row of issue 11: warm <= 2 s), for the medium and the large vehicle, cold
   (first call, numba compiling) and warm, serial and on a 2-process pool.
2. ``matrix``: order quality and time on seeded asymmetric matrices of 9, 12, 20 and 50
   targets (closed tours from node 0): Held-Karp where it is fast (k <= 12), the
   paper's bare PSO, the memetic PSO (the default of ``tsp.pso``), networkx's ATSP
   heuristics (greedy, simulated annealing, threshold accepting) and elkai/LKH when it
   is installed. ``ratio`` is cost / best cost any solver found on that matrix (1.0 =
   best; where Held-Karp ran, best = optimum).
3. ``pso-success``: the PSO's hit rate of the exact optimum over 100 seeds on seeded
   9-target matrices and on the stored demo matrix (tests/data/tour9.json).

    python examples/benchmark_tours.py [--ks 9 12 20 50] [--matrices 5] [--cell-size 30]

The matrices are energies of a synthetic hilly landscape: planar distance times
friction plus a climb term, so uphill and downhill legs differ as on real terrain.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import networkx as nx
import numpy as np

import ompl_field as of
from ompl_field.tsp import held_karp, order_cost, pso

STORED = Path(__file__).resolve().parents[1] / "tests" / "data" / "tour9.json"


def emit(**rec):
    print(json.dumps(rec), flush=True)


def terrain_matrix(k: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 10_000, (k, 2))
    z = rng.uniform(200, 900, k)
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    climb = np.maximum(0.0, z[None, :] - z[:, None])
    C = 2000 * 9.81 * (0.25 * d + climb) * rng.uniform(1.0, 1.3, (k, k))
    np.fill_diagonal(C, 0.0)
    return C


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def nx_tour(C, method):
    G = nx.DiGraph()
    k = len(C)
    G.add_weighted_edges_from((i, j, float(C[i, j])) for i in range(k) for j in range(k) if i != j)
    approx = nx.approximation
    if method == "greedy":
        cyc = approx.greedy_tsp(G, source=0)
    elif method == "simulated_annealing":
        cyc = approx.simulated_annealing_tsp(G, "greedy", source=0, seed=0)
    else:
        cyc = approx.threshold_accepting_tsp(G, "greedy", source=0, seed=0)
    return cyc[:-1], order_cost(C, cyc[:-1], closed=True)


def elkai_tour(C):
    import elkai

    # LKH works on integers; scale so the rounding is far below the gaps we measure
    scale = 1e6 / C.max()
    M = np.rint(C * scale).astype(int).tolist()
    cyc = elkai.DistanceMatrix(M).solve_tsp(runs=10)
    order = cyc[:-1] if cyc[0] == cyc[-1] else cyc
    i = order.index(0)
    order = order[i:] + order[:i]
    return order, order_cost(C, order, closed=True)


def bench_demo_tour(cell_size: float = 30.0):
    field = of.datasets.demo_field(cell_size)
    targets = of.datasets.demo_points(field)
    for veh in ("medium", "large"):
        tour, cold = timed(lambda: of.plan_tour(field, veh, targets, start="C", end="E"))
        _, warm = timed(lambda: of.plan_tour(field, veh, targets, start="C", end="E"))
        with ProcessPoolExecutor(2) as ex:
            of.plan_tour(field, veh, targets, start="C", end="E", executor=ex)  # warm the workers
            tour2, pool = timed(lambda: of.plan_tour(field, veh, targets, start="C", end="E", executor=ex))
        assert tour2.order == tour.order
        emit(bench="demo-tour", vehicle=veh, targets=len(targets), cell_size_m=cell_size,
             cells=int(field.shape[0] * field.shape[1]),
             order="".join(tour.order), energy_j=tour.energy_j, solver=tour.solver, cold_s=round(cold, 3),
             warm_serial_s=round(warm, 3), warm_pool2_s=round(pool, 3), target_warm_s=2.0)


def bench_matrices(ks, n_mat):
    try:
        import elkai  # noqa: F401
        have_elkai = True
    except ImportError:
        have_elkai = False
        emit(bench="matrix", note="elkai not installed: LKH column skipped (pip install elkai)")
    pso(terrain_matrix(5, 0), 0, None, True)  # compile the polish
    for k in ks:
        for m in range(n_mat):
            C = terrain_matrix(k, 1000 * k + m)
            res = {}
            if k <= 12:
                res["held-karp"] = timed(lambda: held_karp(C, 0, None, True))
            res["pso-bare"] = timed(lambda: pso(C, 0, None, True, seed=0, memetic=False, polish_result=False))
            res["pso-memetic"] = timed(lambda: pso(C, 0, None, True, seed=0))
            for meth in ("greedy", "simulated_annealing", "threshold_accepting"):
                res[f"nx-{meth}"] = timed(lambda: nx_tour(C, meth))
            if have_elkai:
                res["elkai-lkh"] = timed(lambda: elkai_tour(C))
            best = min(r[0][1] for r in res.values())
            for name, ((order, cost), t) in res.items():
                assert sorted(order) == list(range(k)), name
                emit(bench="matrix", k=k, matrix=m, solver=name, ratio=round(cost / best, 6),
                     optimal=("held-karp" in res and cost <= best * (1 + 1e-9)) or None, time_s=round(t, 4))


def bench_pso_success(n_mat):
    mats = [("stored-demo", np.array(json.loads(STORED.read_text())["matrix"]), 0, 8)]
    mats += [(f"terrain-9-{m}", terrain_matrix(9, 9000 + m), 0, 8) for m in range(n_mat)]
    for name, C, s, e in mats:
        opt = held_karp(C, s, e)[1]
        for label, kw in (("bare", dict(memetic=False, polish_result=False)),
                          ("polish-end", dict(memetic=False)), ("memetic", {})):
            (hits, t) = timed(lambda: sum(pso(C, s, e, seed=i, **kw)[1] <= opt * (1 + 1e-12) for i in range(100)))
            emit(bench="pso-success", matrix=name, variant=label, hits_of_100=int(hits), target=95,
                 mean_time_s=round(t / 100, 4))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ks", type=int, nargs="+", default=[9, 12, 20, 50])
    ap.add_argument("--matrices", type=int, default=5, help="seeded matrices per size")
    ap.add_argument("--skip-demo", action="store_true")
    ap.add_argument("--cell-size", type=float, default=30.0, help="demo tour cell size, m (default 30)")
    args = ap.parse_args()
    if not args.skip_demo:
        bench_demo_tour(args.cell_size)
    bench_pso_success(args.matrices)
    bench_matrices(args.ks, args.matrices)


if __name__ == "__main__":
    main()
