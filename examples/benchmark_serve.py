"""The route service under load: ``ompl-field serve --demo`` (30 m by default) in a
subprocess, warm, ``--clients`` concurrent clients sending /route requests between seeded
random passable points. Prints one JSON object per measurement:

- ``load``: errors, client latency (median, p90), the server's own time per route
  (``properties.seconds``), requests per second, the server's peak memory (VmHWM) after
  the first ``--early`` requests and after all of them;
- ``no_route``: the answers "no route" (422 ``no_route``: random points the vehicle cannot
  join; not counted as errors) and how many of them the library gives in process too;
- ``in_process``: the same queries solved in this process one at a time
  (:class:`ompl_field.serve.RouteService`, i.e. ``plan``'s EnergyAStar, refined), median,
  and the ratio of the service's medians to it;
- ``latency_clients_eq_workers``: those queries again with 2 clients on 2 workers (no
  request waits behind another), their latency median and its ratio to the in-process one;
- ``throughput``: ``--throughput-requests`` requests with 1 worker and with 2 workers,
  requests per second and their ratio.

Needs the serve extra. ``--requests 1000`` (the default) takes about as many seconds as
routes between random points of the demo take at 30 m; the machine's load counts: run it
alone for figures worth comparing.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import subprocess
import sys
import time
import urllib.error
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from typing import Iterator

import numpy as np


@contextlib.contextmanager
def serving(cell_size: float, workers: int, processes: bool) -> Iterator[tuple[subprocess.Popen, str]]:
    """``serve --demo`` in a subprocess: (its process, its base URL), ended on leaving."""
    proc = subprocess.Popen([sys.executable, "-m", "ompl_field.cli", "serve", "--demo", "--cell-size", f"{cell_size:g}",
                             "--port", "0", "--workers", str(workers), "--time-limit", "120", "--queue", "256",
                             "--processes" if processes else "--threads"],
                            stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    try:
        for line in proc.stderr:
            if " on http://" in line:
                yield proc, line.split(" on ", 1)[1].split("/ ", 1)[0]
                return
        raise SystemExit(f"the server did not start (exit {proc.wait()})")
    finally:
        proc.terminate()
        proc.wait(60)


def vm(pid: int) -> dict[str, int]:
    with open(f"/proc/{pid}/status") as fh:
        return {ln.split(":")[0]: int(ln.split()[1]) for ln in fh if ln.startswith(("VmRSS", "VmHWM"))}


def memory(pid: int) -> dict[str, int]:
    """VmHWM and VmRSS (KiB) of the server and its worker processes (the children of any
    of its threads), summed: pages the forked workers share with the server count in each."""
    import glob

    pids = [pid]
    for f in glob.glob(f"/proc/{pid}/task/*/children"):
        try:
            with open(f) as fh:
                pids += [int(p) for p in fh.read().split()]
        except OSError:
            pass
    out = {"VmHWM": 0, "VmRSS": 0}
    for p in pids:
        for k, v in vm(p).items():
            out[k] += v
    return out


def get(url: str) -> tuple[int, dict, float]:
    t0 = time.perf_counter()
    try:
        with urllib.request.urlopen(url, timeout=300) as r:
            status, body = r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        status, body = e.code, json.loads(e.read())
    return status, body, time.perf_counter() - t0


def queries(field, n: int, seed: int) -> list[str]:
    from ompl_field.export import to_lonlat

    rng = np.random.default_rng(seed)
    cells = np.argwhere(field.passable)
    out = []
    while len(out) < n:
        a, b = cells[rng.integers(len(cells), size=2)]
        if (a == b).all():
            continue
        xs, ys = field.cell_to_world(np.array([a[0], b[0]]), np.array([a[1], b[1]]))
        lon, lat = to_lonlat(field, xs, ys)
        out.append(f"start={float(lon[0])!r},{float(lat[0])!r}&goal={float(lon[1])!r},{float(lat[1])!r}")
    return out


def run_load(base: str, qs: list[str], clients: int) -> tuple[list[tuple[int, dict, float]], float]:
    t0 = time.perf_counter()
    with ThreadPoolExecutor(clients) as pool:
        got = list(pool.map(lambda q: get(f"{base}/route?{q}"), qs))
    return got, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cell-size", type=float, default=30.0)
    ap.add_argument("--requests", type=int, default=1000)
    ap.add_argument("--early", type=int, default=100, help="requests after which the peak memory is read first")
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--in-process", type=int, default=50, help="queries solved in process for the comparison")
    ap.add_argument("--throughput-requests", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--mode", choices=("processes", "threads"), default="processes",
                    help="how the load run's server plans (serve's default --processes, or --threads)")
    args = ap.parse_args()

    import ompl_field as of
    from ompl_field.cli._common import quiet_ompl
    from ompl_field.serve import RequestError, RouteService

    quiet_ompl()  # the in-process solves log as the server's do: not at all

    field = of.datasets.demo_field(args.cell_size)
    qs = queries(field, args.requests + args.clients, args.seed)
    warm, qs = qs[:args.clients], qs[args.clients:]
    common = {"field": field.name, "clients": args.clients, "seed": args.seed}

    with serving(args.cell_size, 2, args.mode == "processes") as (proc, base):
        run_load(base, warm, args.clients)  # compiled kernels loaded, lattice built
        first, t_first = run_load(base, qs[:args.early], args.clients)
        early = memory(proc.pid)
        rest, t_rest = run_load(base, qs[args.early:], args.clients)
        late = memory(proc.pid)
    got = first + rest
    ok = [g for g in got if g[0] == 200]
    errors: dict[str, int] = {}
    no_route = [i for i, (s, body, _) in enumerate(got) if s == 422 and body.get("error", {}).get("kind") == "no_route"]
    for i, (s, body, _) in enumerate(got):
        if s != 200 and i not in no_route:
            kind = f"{s} {body.get('error', {}).get('kind', '')}"
            errors[kind] = errors.get(kind, 0) + 1
    lat = [dt for *_, dt in ok]
    served = [b["properties"]["seconds"] for _, b, _ in ok]
    print(json.dumps({"measurement": "load", **common, "mode": args.mode, "workers": 2, "requests": len(got), "answered": len(ok),
                      "no_route": len(no_route), "errors": errors, "latency_median_s": statistics.median(lat),
                      "latency_p90_s": float(np.percentile(lat, 90)), "server_seconds_median": statistics.median(served),
                      "requests_per_s": len(got) / (t_first + t_rest),
                      "peak_rss_kib_after_early": early["VmHWM"], "peak_rss_kib_after_all": late["VmHWM"],
                      "rss_kib_after_early": early["VmRSS"], "rss_kib_after_all": late["VmRSS"],
                      "early": args.early, "peak_ratio": late["VmHWM"] / early["VmHWM"]}), flush=True)

    service = RouteService(field, time_limit=120.0)
    # a "no route" answer is the library's too: the same query in process finds none
    agree = 0
    for i in no_route:
        try:
            service.route(dict(kv.split("=", 1) for kv in qs[i].split("&")))
        except RequestError as exc:
            agree += exc.kind == "no_route"
    print(json.dumps({"measurement": "no_route", **common, "answers": len(no_route), "library_agrees": agree}),
          flush=True)
    sample = [i for i, g in enumerate(got) if g[0] == 200][:args.in_process]
    inproc, lat_s, srv_s = [], [], []
    for i in sample:
        q = dict(kv.split("=", 1) for kv in qs[i].split("&"))
        t0 = time.perf_counter()
        try:
            service.route(q)
        except RequestError:
            continue
        inproc.append(time.perf_counter() - t0)
        lat_s.append(got[i][2])
        srv_s.append(got[i][1]["properties"]["seconds"])
    med = statistics.median(inproc)
    print(json.dumps({"measurement": "in_process", **common, "load_average": os.getloadavg(), "queries": len(inproc), "median_s": med,
                      "service_latency_median_s": statistics.median(lat_s),
                      "service_server_seconds_median_s": statistics.median(srv_s),
                      "latency_ratio": statistics.median(lat_s) / med,
                      "server_seconds_ratio": statistics.median(srv_s) / med}), flush=True)

    # latency when every client has a worker (clients = workers = 2): the service's own
    # cost per request, without the queueing of more clients than cores
    with serving(args.cell_size, 2, args.mode == "processes") as (proc, base):
        run_load(base, warm, 2)
        paired, _ = run_load(base, [qs[i] for i in sample], 2)
    two = [dt for s, _, dt in paired if s == 200]
    print(json.dumps({"measurement": "latency_clients_eq_workers", **common, "mode": args.mode, "clients": 2,
                      "workers": 2, "queries": len(two), "latency_median_s": statistics.median(two),
                      "latency_ratio": statistics.median(two) / med, "load_average": os.getloadavg()}), flush=True)

    tq = qs[:args.throughput_requests]
    for mode in ("processes", "threads"):
        rates = {}
        for workers in (1, 2):
            with serving(args.cell_size, workers, mode == "processes") as (proc, base):
                run_load(base, warm, args.clients)
                got_t, dt = run_load(base, tq, args.clients)
            rates[workers] = len(tq) / dt
            print(json.dumps({"measurement": "throughput", **common, "mode": mode, "workers": workers,
                              "requests": len(tq), "errors": sum(1 for g in got_t if g[0] != 200), "seconds": dt,
                              "requests_per_s": rates[workers]}), flush=True)
        print(json.dumps({"measurement": "throughput_ratio", **common, "mode": mode,
                          "two_over_one": rates[2] / rates[1], "load_average": os.getloadavg()}), flush=True)


if __name__ == "__main__":
    main()
