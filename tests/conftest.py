"""Shared fixtures: tiny synthetic rasters and GeoTIFF pairs written to tmp paths."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio
from affine import Affine

import ompl.util as ou

ou.setLogLevel(ou.LogLevel.LOG_ERROR)

#: The time limit of a solve or a benchmark run whose solution a test requires: only a
#: broken planner reaches it. Such runs must end on a solution (EnergyAStar, RRTConnect,
#: or an objective whose cost threshold any solution meets), never on the clock, so that
#: no outcome depends on the machine's speed or load.
PATIENCE_S = 120.0


def run_cli(*args, timeout=300, **kw):
    """``python -m ompl_field.cli ARGS`` in a subprocess (text output captured)."""
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "ompl_field.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, **kw)


_FORK_SERVER = r"""
import json, os, sys, threading, time, traceback
import ompl_field.cli as cli
cli.build_parser()  # the command modules and what they import (numba, OMPL), as entry() loads them
import numpy, rasterio, ompl_field
# numba's compiler context, loaded on a process's first call of a compiled kernel (0.5-1 s)
ompl_field.FieldModel.from_arrays(numpy.zeros((2, 2)), numpy.full((2, 2), 2), 10.0)
assert threading.active_count() == 1, threading.enumerate()  # fork only a single-threaded process
devnull = os.open(os.devnull, os.O_RDONLY)
reply = os.fdopen(os.dup(1), "w")
for line in sys.stdin:
    job = json.loads(line)
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # the case's own process: fds 0, 1, 2 as a subprocess would have them
        try:
            os.dup2(devnull, 0)
            for fd, path in ((1, job["out"]), (2, job["err"])):
                os.dup2(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644), fd)
            sys.argv = ["ompl-field", *job["args"]]
            cli.entry(job["args"])  # leaves with os._exit(code)
            os._exit(99)  # entry() returned: not what the console script does
        except BaseException:
            traceback.print_exc()  # as an uncaught exception in a fresh process: traceback, exit 1
            sys.stderr.flush()
            os._exit(1)
    deadline = time.monotonic() + job["timeout"]
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            code = os.waitstatus_to_exitcode(status)
            break
        if time.monotonic() > deadline:
            os.kill(pid, 9)
            os.waitpid(pid, 0)
            code = "timeout"
            break
        time.sleep(0.002)
    reply.write(json.dumps(code) + "\n")
    reply.flush()
"""


class CliForkServer:
    """Runs ``ompl-field`` cases, each in its own process, without paying the imports each
    time: one server process imports the command line (numba, OMPL, rasterio) and loads
    numba's compiler context (most of a case's 1-2 s) once, then forks a child per case
    whose stdin is /dev/null and whose stdout and stderr are files, and which runs the
    console script's :func:`ompl_field.cli.entry` (the same exit code, streams and
    ``os._exit`` as ``python -m ompl_field.cli``). Not for what happens while the modules
    are imported (test_interrupts does that in real processes)."""

    def __init__(self, workdir):
        import subprocess
        import sys

        self.dir = workdir
        self.n = 0
        self.proc = subprocess.Popen([sys.executable, "-c", _FORK_SERVER], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)

    def __call__(self, *args, timeout=300):
        import json
        import subprocess

        self.n += 1
        out, err = self.dir / f"case{self.n}.out", self.dir / f"case{self.n}.err"
        args = list(map(str, args))
        self.proc.stdin.write(json.dumps(dict(args=args, out=str(out), err=str(err), timeout=timeout)) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        assert line, f"the fork server died (exit {self.proc.wait()})"
        code = json.loads(line)
        assert code != "timeout", f"ompl-field {' '.join(args)}: no exit after {timeout} s"
        return subprocess.CompletedProcess(["ompl-field", *args], code, out.read_text(), err.read_text())

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=60)
        self.proc.stdout.close()


def corner_pair(d, n, seed, relief_m):
    """A seeded n x n synthetic field of 30 m cells written to ``d`` as dem.tif and lc.tif;
    returns ``(d, start, goal)``, the first and last passable cells' centres as X,Y text."""
    import ompl_field as of

    f = of.datasets.synthetic_field(n, n, cell_size=30.0, seed=seed, relief_m=relief_m)
    f.to_geotiffs(d / "dem.tif", d / "lc.tif")
    cells = np.argwhere(f.passable)
    a, b = f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1])
    return d, f"{a[0]:.3f},{a[1]:.3f}", f"{b[0]:.3f},{b[1]:.3f}"


def random_field(seed, n=7, water=0.15):
    """Small seeded terrain (10 m cells) with water obstacles (a ``water`` share of the
    cells) and steep bits: the search tests' terrains."""
    import ompl_field as of

    rng = np.random.default_rng(seed)
    z = np.cumsum(rng.normal(0, 1.5, (n, n)), axis=0) + np.cumsum(rng.normal(0, 1.5, (n, n)), axis=1)
    lc = rng.choice([1, 2, 3, 4, 5], size=(n, n))
    lc[rng.random((n, n)) < water] = 6
    return of.FieldModel.from_arrays(z, lc, 10.0)


def heading_graph(phys, table, start):
    """The (cell, heading) lattice as an explicit networkx graph, the oracle of the search
    tests: node ``"S"`` is the start (no arrival heading; its first moves are those the
    vehicle may stand in there), ``(r, c, h)`` the cell reached in heading h."""
    import networkx as nx

    from ompl_field.lattice import DC, DR

    rows, cols = phys.field.shape
    lat = phys.lattice("energy").cost
    G = nx.DiGraph()
    r0, c0 = start
    ok0 = phys.start_headings((r0, c0))
    for k in range(8):
        if ok0[k] and np.isfinite(lat[k, r0, c0]):
            G.add_edge("S", (r0 + DR[k], c0 + DC[k], k), weight=lat[k, r0, c0])
    for r in range(rows):
        for c in range(cols):
            for h in range(8):
                for k in range(8):
                    if table[h, k] and np.isfinite(lat[k, r, c]):
                        G.add_edge((r, c, h), (r + DR[k], c + DC[k], k), weight=lat[k, r, c])
    return G


def seeded_field(seed, n, cell):
    """A seeded n x n random-walk terrain of ``cell`` m cells with water spots and a wall
    across its middle row to turn around (the turning tests' fields)."""
    import ompl_field as of

    rng = np.random.default_rng(seed)
    z = np.cumsum(rng.normal(0, 0.04 * cell, (n, n)), axis=0) + np.cumsum(rng.normal(0, 0.04 * cell, (n, n)), axis=1)
    lc = rng.choice([1, 2, 3, 4, 5], size=(n, n))
    lc[rng.random((n, n)) < 0.12] = 6
    lc[n // 2, 2:n - 2] = 6  # a wall to turn around
    return of.FieldModel.from_arrays(z, lc, cell)


def _fillet_need(r, phi1_deg, phi2_deg):
    import math

    return r * (math.tan(math.radians(phi1_deg) / 2) + math.tan(math.radians(phi2_deg) / 2))


def counter_graph(phys, table, start, cap=8):
    """The oracle: the ring table's (cell, heading) lattice with the straight run since the
    last bend in the state, as an explicit networkx graph. Node ``(r, c, h, phi, n)``: the
    cell reached in heading h, ``phi`` the last bend's turn in degrees (None on the first
    segment) and n the cells run since (capped at ``cap``, more than any pair needs here);
    a bend of ``phi2`` after ``phi`` needs ``n`` steps of at least
    ``r (tan(phi / 2) + tan(phi2 / 2))`` (the fillet measure), none on the first segment."""
    import math

    import networkx as nx

    from ompl_field.lattice import DC, DR

    rows, cols = phys.field.shape
    s = phys.field.cell_size
    r_min = phys.vehicle.min_turning_radius_m
    lat = phys.lattice("energy").cost
    G = nx.DiGraph()
    r0, c0 = start
    ok0 = phys.start_headings(start)
    todo = []
    for k in range(8):
        if ok0[k] and np.isfinite(lat[k, r0, c0]):
            node = (r0 + DR[k], c0 + DC[k], k, None, 1)
            G.add_edge("S", node, weight=lat[k, r0, c0])
            todo.append(node)
    seen = set(todo)
    while todo:
        r, c, h, phi, n = node = todo.pop()
        for k in range(8):
            if not np.isfinite(lat[k, r, c]):
                continue
            if k == h:
                nxt = (r + DR[k], c + DC[k], k, phi, min(n + 1, cap))
            else:
                d = (k - h) % 8
                phi2 = 45 * min(d, 8 - d)
                if not table[h, k]:
                    continue
                run = n * s * (math.sqrt(2) if h % 2 else 1.0)
                if phi is not None and run < _fillet_need(r_min, phi, phi2) * (1 - 1e-9):
                    continue
                nxt = (r + DR[k], c + DC[k], k, phi2, 1)
            G.add_edge(node, nxt, weight=lat[k, r, c])
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return G


def write_tif(path, arr, crs="EPSG:32616", transform=None, nodata=None, dtype=None):
    """Write a single-band GeoTIFF (crs=None writes one without a CRS)."""
    arr = np.asarray(arr)
    transform = transform or Affine(10.0, 0, 500000.0, 0, -10.0, 4000000.0 + 10.0 * arr.shape[0])
    with rasterio.open(path, "w", driver="GTiff", width=arr.shape[1], height=arr.shape[0], count=1,
                       dtype=dtype or arr.dtype, crs=crs, transform=transform, nodata=nodata) as dst:
        dst.write(arr, 1)
    return path


@pytest.fixture
def tif_pair(tmp_path):
    """A 20x20, 10 m DEM (gentle bowl) and all-soil landcover with a water pond."""
    r, c = np.mgrid[0:20, 0:20]
    z = (100.0 + 0.02 * ((r - 10.0) ** 2 + (c - 10.0) ** 2)).astype("float32")
    lc = np.full((20, 20), 2, dtype="int16")
    lc[8:12, 8:12] = 6
    return write_tif(tmp_path / "dem.tif", z), write_tif(tmp_path / "lc.tif", lc)
