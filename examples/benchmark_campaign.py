"""Campaign throughput: campaigns in one process (``workers = 0``) and on 1- and 2-worker
LocalClusters against one process running the same runs (``run_benchmark`` per problem,
as OMPL's own Benchmark does), and the overhead per task (its forked process, setup, log
conversion and merge).

Prints one JSON object per measurement, then a summary: ``overhead_per_task_s`` is the
one-process campaign's wall time per task minus the time limit (the default planners,
RRT* and Informed RRT*, plan for the whole limit), ``benchmark_overhead_per_run_s`` the
same of the plain Benchmark (its process's wall time per run minus the limit: its imports
included, as the campaign's fork servers' start is), ``..._over_benchmark_s`` the
difference, and ``throughput_2w_over_1w`` the 2-worker LocalCluster's tasks per second
over the 1-worker one's. With ``--runs-long N`` everything is measured again with N runs,
and ``marginal_*`` gives what one more task costs (the difference of the two wall times
over the extra tasks: the starts paid once per campaign, the interpreter, the imports, the
cluster, the fork servers, cancel out and are given apart as ``*_start_s``), with
``marginal_throughput_2w_over_1w``. Dask's ``distributed`` is imported before any
measurement. The machine is shared and noisy: compare the ratios.

    python examples/benchmark_campaign.py [--runs 6] [--runs-long 25] [--time 0.5]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

IN_PROCESS = r'''
import json, sys, time
from pathlib import Path
t0 = time.perf_counter()
from ompl_field.benchmark import run_benchmark, seed_ompl
seed_ompl(1)
import ompl.util as ou
ou.setLogLevel(ou.LogLevel.LOG_ERROR)
import ompl_field as of
from ompl_field.benchmark.campaign.worker import load_field
jobs, planners, t, runs, out = json.loads(sys.argv[1])
n = 0
for i, (fspec, start, goal) in enumerate(jobs):
    ss = of.make_setup(load_field(fspec), "medium", start, goal)
    res = run_benchmark(ss, planners, time_limit=t, runs=runs, log=Path(out) / f"p{i}.log", db=Path(out) / f"p{i}.db")
    n += len(res.runs)
print(json.dumps({"runs": n, "wall_s": time.perf_counter() - t0}))
'''


def campaign_file(d: Path, cell_size: float, problems: list, planners: list, t: float, runs: int) -> Path:
    text = (f"seed = 1\nruns = {runs}\ntime_limits = [{t}]\nplanners = {json.dumps(planners)}\n\n"
            f"[fields.demo]\ndemo = true\ncell_sizes = [{cell_size}]\n\n")
    for a, b in problems:
        text += f'[problems.{a}-{b}]\nfield = "demo"\nstart = "{a}"\ngoal = "{b}"\n\n'
    (d / "campaign.toml").write_text(text)
    return d / "campaign.toml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--cell-size", type=float, default=300.0, help="demo terrain cell size, m (default 300)")
    ap.add_argument("--problems", default="A-B,D-F", help="demo point pairs (default A-B,D-F)")
    ap.add_argument("--planners", default="RRTstar,InformedRRTstar")
    ap.add_argument("--time", type=float, default=0.5, help="time limit per run, s (default 0.5)")
    ap.add_argument("--runs", type=int, default=3, help="runs per planner and problem (default 3)")
    ap.add_argument("--runs-long", type=int, default=0,
                    help="also measure with this many runs (more than --runs) and give the marginal cost of a task: "
                         "the difference of the two over the extra tasks, each start paid once per campaign cancelled "
                         "out (default 0: only --runs)")
    args = ap.parse_args()
    if args.runs_long and args.runs_long <= args.runs:
        ap.error("--runs-long must be more than --runs")

    import distributed  # noqa: F401  (imported once here, not inside whichever campaign on a cluster runs first)

    problems = [tuple(p.split("-")) for p in args.problems.split(",")]
    planners = args.planners.split(",")
    short = measure(args, problems, planners, args.runs)
    summary = {"summary": True, "tasks": short["one_process"]["tasks"], "cell_size_m": args.cell_size,
               "time_limit_s": args.time, **totals(short, args.time)}
    if args.runs_long:
        long = measure(args, problems, planners, args.runs_long)
        summary.update(tasks_long=long["one_process"]["tasks"], **{f"{k}_long": v for k, v in totals(long, args.time).items()},
                       **marginal(short, long, args.time))
    summary["load_average"] = [round(x, 2) for x in os.getloadavg()]
    print(json.dumps(summary), flush=True)


def measure(args: argparse.Namespace, problems: list, planners: list, runs: int) -> dict:
    """The plain in-process Benchmark and the campaign on 0, 1 and 2 workers, ``runs`` runs
    per planner and problem: one row each (wall time, tasks, the tasks' own timings)."""
    from ompl_field.benchmark.campaign import load_config, run_campaign

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        cfg_path = campaign_file(d, args.cell_size, problems, planners, args.time, runs)
        cfg = load_config(cfg_path)
        n = len(cfg.tasks())
        jobs = [(p.field, list(p.start), list(p.goal)) for p in cfg.problems]
        # the peer: one process, all runs one after another (OMPL Benchmark per problem)
        t0 = time.perf_counter()
        peer = subprocess.run([sys.executable, "-c", IN_PROCESS, json.dumps([jobs, planners, args.time, runs,
                                                                              str(d)])],
                              capture_output=True, text=True, check=True)
        one = time.perf_counter() - t0
        assert json.loads(peer.stdout.strip().splitlines()[-1])["runs"] == n
        rows = {"one_process": {"tasks": n, "wall_s": one, "tasks_per_s": n / one}}
        print(json.dumps({"measurement": "one_process", **rows["one_process"]}), flush=True)
        for workers in (0, 1, 2):
            t0 = time.perf_counter()
            res = run_campaign(cfg_path, workers=workers, db=d / f"w{workers}.db")
            wall = time.perf_counter() - t0
            assert res.ran == n and res.failed == 0
            import sqlite3

            con = sqlite3.connect(d / f"w{workers}.db")
            tim = [json.loads(t) for (t,) in con.execute("SELECT timing FROM campaign_tasks")]
            task_wall = [w for (w,) in con.execute("SELECT wall_s FROM campaign_tasks")]
            logged = [t for (t,) in con.execute("SELECT time FROM runs")]  # OMPL's own clock of each run
            con.close()
            rows[f"campaign_{workers}w"] = dict(
                tasks=n, workers=workers, wall_s=wall, tasks_per_s=n / wall,
                task_wall_median_s=statistics.median(task_wall),
                child_setup_median_s=statistics.median(t["setup_s"] for t in tim),
                child_bench_median_s=statistics.median(t["bench_s"] for t in tim),
                logged_overrun_median_s=statistics.median(logged) - args.time)
            print(json.dumps({"measurement": f"campaign_{workers}_workers", **rows[f"campaign_{workers}w"]}),
                  flush=True)
    return rows


def totals(rows: dict, limit: float) -> dict:
    """The summary of one measurement: per task, everything included (the campaign's and
    the cluster's start shared out over its tasks)."""
    n = rows["one_process"]["tasks"]
    one = rows["one_process"]["wall_s"]
    c0, c1, c2 = rows["campaign_0w"], rows["campaign_1w"], rows["campaign_2w"]
    return {
        "throughput_2w_over_one_process": c2["tasks_per_s"] / rows["one_process"]["tasks_per_s"],
        "throughput_2w_over_1w": c2["tasks_per_s"] / c1["tasks_per_s"],
        # a task's cost beyond its run: the one-process campaign's wall per task minus the limit
        "overhead_per_task_s": c0["wall_s"] / n - limit,
        # the same of the plain in-process Benchmark (its imports included, as the campaign's server start is)
        "benchmark_overhead_per_run_s": one / n - limit,
        "overhead_per_task_over_benchmark_s": (c0["wall_s"] - one) / n,
        # of the one-process campaign's overhead, what OMPL's Benchmark lets the planner run past the limit
        "logged_overrun_median_s": c0["logged_overrun_median_s"],
        "overhead_per_task_1w_over_benchmark_s": (c1["wall_s"] - one) / n,
        # of a task's own wall time, what is not the planning (fresh process, imports, field, setup)
        "task_overhead_median_s": c1["task_wall_median_s"] - c1["child_bench_median_s"],
    }


def marginal(short: dict, long: dict, limit: float) -> dict:
    """What one more task costs, from the two measurements' differences (the wall time of
    the extra tasks over their number): each start paid once per campaign (the interpreter,
    imports, the cluster, the fork servers, the fields) cancels out, and is given apart as
    ``start_s`` (the short measurement's wall time beyond its tasks at the marginal cost)."""
    dn = long["one_process"]["tasks"] - short["one_process"]["tasks"]
    out: dict = {}
    for key, name in (("one_process", "benchmark"), ("campaign_0w", "campaign_0w"), ("campaign_1w", "campaign_1w"),
                      ("campaign_2w", "campaign_2w")):
        per = (long[key]["wall_s"] - short[key]["wall_s"]) / dn
        out[f"marginal_{name}_per_task_s"] = per
        out[f"marginal_{name}_overhead_per_task_s"] = per - limit
        out[f"{name}_start_s"] = short[key]["wall_s"] - short["one_process"]["tasks"] * per
    out["marginal_throughput_2w_over_1w"] = ((long["campaign_1w"]["wall_s"] - short["campaign_1w"]["wall_s"])
                                             / (long["campaign_2w"]["wall_s"] - short["campaign_2w"]["wall_s"]))
    return out

if __name__ == "__main__":
    main()
