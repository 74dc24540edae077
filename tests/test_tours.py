"""Tours: exact solver vs brute force, PSO success rate, leg matrix vs pairwise A*, Dask."""

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

import ompl_field as of
from conftest import PATIENCE_S
from ompl_field.tours import leg_matrix, read_targets

plan_tour = of.plan_tour  # the public name
from ompl_field.tsp import held_karp, inertia_weight, order_cost, polish, pso

DATA = Path(__file__).parent / "data"


def brute(C, start, end, closed):
    n = len(C)
    best = math.inf
    nodes = [i for i in range(n) if i != start and i != end]
    for perm in itertools.permutations(nodes):
        order = ([start] if start is not None else []) + list(perm) + ([end] if end is not None else [])
        best = min(best, order_cost(C, order, closed))
    return best


@pytest.mark.parametrize("k", [2, 3, 5, 8])
@pytest.mark.parametrize("mode", ["open-fixed-end", "open-free-end", "closed"])
def test_held_karp_equals_brute_force(k, mode):
    for seed in range(5):
        rng = np.random.default_rng(100 * k + seed)
        C = rng.uniform(1, 100, (k, k))
        np.fill_diagonal(C, 0)
        if mode == "open-fixed-end":
            s, e, closed = 0, k - 1, False
        elif mode == "open-free-end":
            s, e, closed = 0, None, False
        else:
            s, e, closed = 0, None, True
        order, cost = held_karp(C, s, e, closed)
        assert cost == pytest.approx(brute(C, s, e, closed), rel=1e-12)
        assert order_cost(C, order, closed) == pytest.approx(cost, rel=1e-12)
        assert sorted(order) == list(range(k))


def test_pso_finds_optimum_in_95_of_100_seeds():
    C = np.array(json.loads((DATA / "tour9.json").read_text())["matrix"])
    _, opt = held_karp(C, 0, 8)
    hits = sum(pso(C, 0, 8, seed=s)[1] <= opt * (1 + 1e-12) for s in range(100))
    assert hits >= 95


def test_inertia_runs_from_0_9_to_exactly_0_4():
    # eq. 16 ends at w_m = 0.4 in the last iteration (was 0.410: k / iterations with k < iterations)
    ws = [inertia_weight(k, 100) for k in range(100)]
    assert ws[0] == 0.9 and ws[-1] == 0.4
    assert all(a > b for a, b in zip(ws, ws[1:]))  # strictly decreasing
    assert ws[50] == pytest.approx(0.9 - 0.5 * (50 / 99) ** 2)
    assert inertia_weight(0, 1) == 0.9  # one iteration: w_i
    assert inertia_weight(19, 20, 1.0, 0.5) == 0.5
    with pytest.raises(ValueError, match="k must be in"):
        inertia_weight(100, 100)
    with pytest.raises(ValueError, match="iterations must be a positive integer"):
        inertia_weight(0, 0)


def test_bare_paper_swarm_is_weaker_than_memetic_on_the_stored_matrix():
    # the paper's swarm alone stalls in one of this matrix's two polish basins; pins that
    # the memetic steps, not luck, make the difference (measured: 36 bare, 100 memetic; 37 bare
    # before eq. 16's inertia ended at exactly 0.4)
    C = np.array(json.loads((DATA / "tour9.json").read_text())["matrix"])
    _, opt = held_karp(C, 0, 8)
    bare = sum(pso(C, 0, 8, seed=s, memetic=False, polish_result=False)[1] <= opt * (1 + 1e-12)
               for s in range(100))
    assert bare < 95


def reference_polish(C, order, lo, hi, closed):
    """The polish neighbourhood written plainly: same moves, same order, full costing."""
    def neighbours(o):
        for seg in (1, 2, 3):
            for i in range(lo, hi - seg + 1):
                run, rest = o[i:i + seg], o[:i] + o[i + seg:]
                for j in range(lo, hi - seg + 1):
                    if j != i:
                        yield rest[:j] + run + rest[j:]
        for i, j in itertools.combinations(range(lo, hi), 2):
            sw = o.copy()
            sw[i], sw[j] = sw[j], sw[i]
            yield sw
            yield o[:i] + o[i:j + 1][::-1] + o[j + 1:]

    order, best = list(order), order_cost(C, order, closed)
    while True:
        for cand in neighbours(order):
            c = order_cost(C, cand, closed)
            if c < best - 1e-9:
                order, best = cand, c
                break
        else:
            return order, best


@pytest.mark.parametrize("fixed_start,fixed_end,closed",
                         [(True, False, False), (True, True, False), (False, False, False),
                          (False, True, False), (True, False, True)])
def test_compiled_polish_equals_plain_reference(fixed_start, fixed_end, closed):
    rng = np.random.default_rng(7)
    for _ in range(40):
        n = int(rng.integers(3, 11))
        C = rng.uniform(1, 100, (n, n))
        start = [int(v) for v in rng.permutation(n)]
        got = polish(C, start, fixed_start, fixed_end, closed)
        lo = 1 if (fixed_start or closed) else 0
        want = reference_polish(C, start, lo, n - (1 if fixed_end else 0), closed)
        assert got[0] == want[0] and got[1] == pytest.approx(want[1], rel=1e-12)
        assert got[1] <= order_cost(C, start, closed) + 1e-9
        if fixed_start or closed:
            assert got[0][0] == start[0]
        if fixed_end:
            assert got[0][-1] == start[-1]


@pytest.fixture(scope="module")
def small():
    f = of.datasets.synthetic_field(28, 28, cell_size=30.0, seed=21, relief_m=60.0)
    cells = np.argwhere(f.passable)
    rng = np.random.default_rng(0)
    pick = cells[rng.choice(len(cells), 4, replace=False)]
    targets = {n: tuple(float(v) for v in f.cell_to_world(*c)) for n, c in zip("PQRS", pick)}
    return f, targets


def test_pso_returns_valid_orders_never_below_optimum():
    C = np.array(json.loads((DATA / "tour9.json").read_text())["matrix"])
    _, opt = held_karp(C, 0, 8)
    for s in range(20):
        order, cost = pso(C, 0, 8, seed=s)
        assert order[0] == 0 and order[-1] == 8 and sorted(order) == list(range(9))
        assert cost == pytest.approx(order_cost(C, order), rel=1e-12) and cost >= opt * (1 - 1e-12)
    assert pso(C, 0, 8, seed=3) == pso(C, 0, 8, seed=3)  # seeded


def test_leg_matrix_equals_pairwise_energy_astar(small):
    f, targets = small
    M = leg_matrix(f, "medium", targets)
    for i, a in enumerate(targets):
        for j, b in enumerate(targets):
            if i == j:
                continue
            ss = of.make_setup(f, "medium", targets[a], targets[b])
            p = of.EnergyAStar(ss.getSpaceInformation())
            ss.setPlanner(p)
            ss.solve(PATIENCE_S)
            want = p.last_cost if ss.haveExactSolutionPath() else math.inf
            assert M.costs[i, j] == pytest.approx(want, rel=1e-9)


def test_process_pool_and_dask_match_serial(small):
    f, targets = small
    serial = plan_tour(f, "medium", targets, start="P", solver="exact")
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(2) as ex:
        pooled = plan_tour(f, "medium", targets, start="P", solver="exact", executor=ex)
    assert pooled.order == serial.order and pooled.energy_j == pytest.approx(serial.energy_j, rel=1e-12)
    distributed = pytest.importorskip("distributed", reason="Dask distributed is not installed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc, \
            distributed.Client(lc) as client:
        dasked = plan_tour(f, "medium", targets, start="P", solver="exact", executor=client)
    assert dasked.order == serial.order and dasked.energy_j == pytest.approx(serial.energy_j, rel=1e-12)


def test_tour_errors(small, tmp_path):
    f, targets = small
    one = dict(list(targets.items())[:1])
    with pytest.raises(of.TourError, match="at least two targets, got 1"):
        plan_tour(f, "medium", one)
    with pytest.raises(of.TourError, match=r"start 'Z' is not a target \(targets: P, Q, R, S\)"):
        plan_tour(f, "medium", targets, start="Z")
    with pytest.raises(of.TourError, match="end 'Z' is not a target"):
        plan_tour(f, "medium", targets, end="Z")
    csvp = tmp_path / "t.csv"
    csvp.write_text("name,x,y\nA,1,2\nA,3,4\n")
    with pytest.raises(of.TourError, match="duplicate target name 'A'"):
        read_targets(csvp)


def test_unreachable_target_named(tmp_path):
    z = np.zeros((10, 10))
    lc = np.full((10, 10), 2)
    lc[:, 6] = 6
    f = of.FieldModel.from_arrays(z, lc, 30.0)
    t = {"A": tuple(f.cell_to_world(1, 1)), "B": tuple(f.cell_to_world(8, 2)), "X": tuple(f.cell_to_world(5, 8))}
    with pytest.raises(of.NoRouteError, match="target X cannot be reached from any other target by vehicle large"):
        plan_tour(f, "large", t)


def test_tour_legs_cost_what_plan_gives_between_the_same_points():
    # on the demo: each leg of the order is planned as plan plans a route (refined), the
    # lattice optimum still reported; a refinement time that does not bind (both converge)
    import json

    from conftest import run_cli

    p = run_cli("tour", "--demo", "--targets", "A,B,C", "--start", "A", "--refine-time", "30", "--json")
    assert p.returncode == 0, p.stderr
    t = json.loads(p.stdout)
    assert len(t["legs"]) == 2 and t["lattice_energy_j"] == pytest.approx(sum(leg["lattice_energy_j"]
                                                                              for leg in t["legs"]), rel=1e-12)
    assert t["energy_j"] < t["lattice_energy_j"] and t["gap"] == 0.0
    for leg in t["legs"]:
        q = run_cli("plan", "--demo", "--start", leg["from"], "--goal", leg["to"], "--refine-time", "30", "--json")
        assert q.returncode == 0, q.stderr
        r = json.loads(q.stdout)
        assert leg["energy_j"] == pytest.approx(r["energy_j"], rel=1e-9)
        assert leg["lattice_energy_j"] == pytest.approx(r["lattice_energy_j"], rel=1e-9)
