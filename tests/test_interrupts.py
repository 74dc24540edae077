"""Ctrl-C on the command line, at every stage: one line ``ompl-field: interrupted`` on
stderr, exit 130, no temporary file, no replaced or half-written output.

Each test starts the CLI in a new session with a child-side hook (``CHILD`` below) that
announces on a pipe when the process has entered the named stage, and stays inside that
stage (the stage's own work, repeated) until the signal comes; the test then sends SIGINT
to the child's process group, as a terminal's Ctrl-C does. No guessed sleeps.
"""

import json
import os
import re
import select
import signal
import socket
import subprocess
import sys
import textwrap

import pytest

import ompl_field as of
from ompl_field.export import route_set_paths
from conftest import corner_pair

CHILD = textwrap.dedent(r'''
    import os, sys, time
    import numpy as np

    stage, mark_fd = os.environ["OF_TEST_STAGE"], int(os.environ["OF_TEST_MARK_FD"])
    marked = []

    def mark():
        if not marked:
            marked.append(True)
            os.write(mark_fd, (stage + "\n").encode())

    def fresh(x):
        """A copy of an array as the caller made it (read-only stays read-only: numba
        compiles another variant for a writable array)."""
        y = x.copy()
        y.flags.writeable = x.flags.writeable
        return y

    def repeat(fn, copy=False):
        """Announce the stage, then stay in it: run the real work again and again."""
        def wrapper(*a, **k):
            mark()
            while True:
                fn(*[fresh(x) if copy and isinstance(x, np.ndarray) else x for x in a], **k)
        return wrapper

    if stage == "raster-read":          # GDAL warping the DEM/landcover onto the grid
        import rasterio.warp
        rasterio.warp.reproject = repeat(rasterio.warp.reproject)
    elif stage == "lattice":            # Physics.lattice's compiled move costs, block after block
        import ompl_field._physics_kernel as PK
        PK.lattice_block = repeat(PK.lattice_block)
    elif stage == "kernel":             # inside the numba kernel (nogil), chunk after chunk
        import ompl_field._astar_kernel as K
        K.search_chunk = repeat(K.search_chunk, copy=True)
    elif stage == "planner":            # an OMPL planner's solve inside ompl.tools.Benchmark
        import ompl.tools as ot
        Real, target = ot.Benchmark, os.environ["OF_TEST_PLANNER"]

        class Benchmark:
            def __init__(self, *a):
                self._bm = Real(*a)

            def setPreRunEvent(self, fn):
                def pre(planner):
                    fn(planner)
                    if planner.getName().endswith(target):  # BIT* calls itself kBITstar
                        mark()  # the run's solve starts next and lasts --time
                self._bm.setPreRunEvent(pre)

            def __getattr__(self, name):
                return getattr(self._bm, name)

        ot.Benchmark = Benchmark
    elif stage == "write":              # saving the PNG again and again (GeoJSON, CSV staged)
        import matplotlib.figure
        matplotlib.figure.Figure.savefig = repeat(matplotlib.figure.Figure.savefig)
    elif stage == "rename":             # renaming the output set into place
        import ompl_field.outputs as io
        real_replace, outdir = os.replace, os.environ["OF_TEST_OUTDIR"]

        def replace(src, dst, **k):
            if str(dst).startswith(outdir) and not marked:
                mark()
                t0 = time.monotonic()
                while not io.exit_pending() and time.monotonic() - t0 < 120:
                    time.sleep(0.005)  # until the signal handler has run (and deferred the exit)
            return real_replace(src, dst, **k)
        os.replace = replace
    elif stage == "statistics":         # ompl_benchmark_statistics converting the logs
        import subprocess
        real_popen = subprocess.Popen
        pid_file = os.environ["OF_TEST_PID_FILE"]
        # a converter that has created its database and ignores SIGINT: only being killed ends it
        slow = ("import os, signal, sys, time; signal.signal(signal.SIGINT, signal.SIG_IGN); "
                "open(sys.argv[1], 'w').write('half'); open(sys.argv[1] + '-journal', 'w'); "
                "open(sys.argv[2], 'w').write(str(os.getpid())); time.sleep(120)")

        class Popen(real_popen):
            def __init__(self, args, *a, **k):
                if "ompl.ompl_benchmark_statistics" in args:
                    db = args[args.index("-d") + 1]
                    args = [sys.executable, "-c", slow, db, pid_file]
                    super().__init__(args, *a, **k)
                    t0 = time.monotonic()
                    while not os.path.exists(pid_file) and time.monotonic() - t0 < 60:
                        time.sleep(0.005)
                    mark()
                else:
                    super().__init__(args, *a, **k)
        subprocess.Popen = Popen
    else:
        raise SystemExit(f"unknown stage {stage}")

    try:
        from ompl_field.cli import entry
    except ImportError:  # before the console entry existed
        from ompl_field.cli import main
        entry = lambda argv: sys.exit(main(argv))
    entry(sys.argv[1:])
''')

OLD = {"route.geojson": "old geojson", "route.csv": "old csv", "route.png": "old png"}


def interrupt_at(stage, args, cwd, env=None, timeout=180, sig=signal.SIGINT):
    """Run the CLI with the stage hook, send ``sig`` (SIGINT) to its process group once it
    is in ``stage``; returns (returncode, stdout, stderr)."""
    r, w = os.pipe()
    full_env = {**os.environ, "OF_TEST_STAGE": stage, "OF_TEST_MARK_FD": str(w), **(env or {})}
    p = subprocess.Popen([sys.executable, "-c", CHILD, *map(str, args)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, pass_fds=(w,), start_new_session=True, env=full_env, cwd=cwd)
    os.close(w)
    try:
        ready, _, _ = select.select([r], [], [], timeout)
        got = os.read(r, 100).decode().strip() if ready else ""
        if got != stage:
            p.kill()
            out, err = p.communicate()
            pytest.fail(f"the child never reached stage {stage!r} (rc {p.returncode}): {err[-2000:]}")
        os.killpg(p.pid, sig)
        out, err = p.communicate(timeout=timeout)
    finally:
        os.close(r)
        if p.poll() is None:
            p.kill()
    return p.returncode, out.decode(), err.decode()


def assert_interrupted(rc, out, err):
    assert (rc, err) == (130, "ompl-field: interrupted\n"), err[-3000:]
    assert out == ""


def dir_listing(d):
    return sorted(p.name for p in d.iterdir())


@pytest.fixture(scope="module")
def tifs(tmp_path_factory):
    return corner_pair(tmp_path_factory.mktemp("irq"), 40, seed=3, relief_m=60.0)


@pytest.fixture
def old_outputs(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    for name, text in OLD.items():
        (out / name).write_text(text)
    return out


def assert_old_outputs_unchanged(out):
    assert {p.name: p.read_text() for p in out.iterdir()} == OLD  # no temporaries either


def test_interrupt_while_reading_rasters(tifs, old_outputs):
    d, a, b = tifs
    res = interrupt_at("raster-read", ["plan", "--dem", d / "dem.tif", "--landcover", d / "lc.tif",
                                       "--cell-size", "20", "--start", a, "--goal", b,
                                       "--out", old_outputs / "route.geojson"], cwd=old_outputs)
    assert_interrupted(*res)
    assert_old_outputs_unchanged(old_outputs)


@pytest.mark.parametrize("stage", ["lattice", "kernel"])
def test_interrupt_while_planning(stage, old_outputs):
    # the paper's cell search builds a lattice of stored move costs; ours computes them in the kernel
    planner = ["--planner", "paper-astar"] if stage == "lattice" else []
    res = interrupt_at(stage, ["plan", "--demo", "--start", "A", "--goal", "B", "--out",
                               old_outputs / "route.geojson"] + planner, cwd=old_outputs)
    assert_interrupted(*res)
    assert_old_outputs_unchanged(old_outputs)


def test_interrupt_in_a_tour_s_leg_searches(old_outputs):
    pts = of.datasets.demo_points(of.datasets.demo_field())
    targets = old_outputs.parent / "targets.csv"
    targets.write_text("name,x,y\n" + "".join(f"{n},{x},{y}\n" for n, (x, y) in pts.items()))
    old = {"tour.geojson": "old", "tour.csv": "old", "tour.png": "old"}
    for name, text in old.items():
        (old_outputs / name).write_text(text)
    res = interrupt_at("kernel", ["tour", "--demo", "--targets", targets, "--start", "C", "--end", "E",
                                  "--out", old_outputs / "tour.geojson"], cwd=old_outputs)
    assert_interrupted(*res)
    assert {p.name: p.read_text() for p in old_outputs.iterdir()} == {**OLD, **old}


@pytest.mark.parametrize("planner", ["RRTstar", "BITstar", "PRMstar"])
def test_interrupt_inside_an_ompl_planner_during_bench(planner, tmp_path):
    # today: exit 134, "terminate called without an active exception" (a KeyboardInterrupt
    # raised in a Python callback called from C++). EnergyAStar runs first, so with PRM*
    # (the proxy experiment) the first experiment's log is already staged as a temporary.
    out = tmp_path / "out"
    out.mkdir()
    old = {"bench.log": "old log", "bench.proxy.log": "old proxy log", "bench.db": "old db",
           "bench-energy.png": "old", "bench-progress.png": "old"}
    for name, text in old.items():
        (out / name).write_text(text)
    res = interrupt_at("planner", ["bench", "--demo", "--cell-size", "300", "--start", "A", "--goal", "B",
                                   "--planners", f"EnergyAStar,{planner}", "--time", "120", "--runs", "1",
                                   "--log", out / "bench.log", "--db", out / "bench.db", "--plots", out / "bench"],
                       cwd=out, env={"OF_TEST_PLANNER": planner})
    assert_interrupted(*res)
    assert {p.name: p.read_text() for p in out.iterdir()} == old


def test_interrupt_while_the_database_is_made_kills_the_converter(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "bench.log").write_text("old log")
    pid_file = tmp_path / "converter.pid"
    res = interrupt_at("statistics", ["bench", "--demo", "--cell-size", "300", "--start", "A", "--goal", "B",
                                      "--planners", "EnergyAStar", "--time", "10", "--runs", "1",
                                      "--log", out / "bench.log", "--db", out / "bench.db"],
                       cwd=out, env={"OF_TEST_PID_FILE": str(pid_file)})
    assert_interrupted(*res)
    assert {p.name: p.read_text() for p in out.iterdir()} == {"bench.log": "old log"}  # no db, journal or log temp
    pid = int(pid_file.read_text())
    with pytest.raises(ProcessLookupError):  # killed (and reaped), not left running
        os.kill(pid, 0)


def test_interrupt_while_writing_outputs_replaces_nothing(old_outputs):
    res = interrupt_at("write", ["plan", "--demo", "--start", "A", "--goal", "B", "--out",
                                 old_outputs / "route.geojson"], cwd=old_outputs)
    assert_interrupted(*res)
    assert_old_outputs_unchanged(old_outputs)  # the staged GeoJSON and CSV are gone too


def test_interrupt_while_renaming_outputs_waits_for_the_whole_set(old_outputs):
    res = interrupt_at("rename", ["plan", "--demo", "--start", "A", "--goal", "B", "--out",
                                  old_outputs / "route.geojson"], cwd=old_outputs,
                       env={"OF_TEST_OUTDIR": str(old_outputs)})
    assert_interrupted(*res)
    new_set = {q.name for q in route_set_paths(old_outputs / "route.geojson")}
    assert dir_listing(old_outputs) == sorted(set(OLD) | new_set)  # no temporaries
    assert json.loads((old_outputs / "route.geojson").read_text())["type"] == "FeatureCollection"
    assert (old_outputs / "route.csv").read_text().startswith("route,i,x,y")
    assert (old_outputs / "route.png").read_bytes()[:4] == b"\x89PNG"  # all three new


def test_only_the_cli_installs_a_sigint_handler():
    """Library code keeps Python's KeyboardInterrupt; the CLI restores the handler."""
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    from ompl_field.cli import main

    assert main(["vehicles", "--json"]) == 0
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_interrupt_while_the_heavy_modules_are_imported():
    """Ctrl-C in the first half second (OMPL and numba being imported) was Python's
    KeyboardInterrupt traceback; the package now imports them lazily, after entry() has
    installed its handler."""
    child = textwrap.dedent('''
        import builtins, os, signal, sys
        import ompl_field.cli
        assert "numba" not in sys.modules and "ompl" not in sys.modules  # import ompl_field is light
        real = builtins.__import__
        def imp(name, *a, **k):
            if name == "numba":  # the first import of numba, inside the command's setup
                os.kill(os.getpid(), signal.SIGINT)
            return real(name, *a, **k)
        builtins.__import__ = imp
        ompl_field.cli.entry(["plan", "--demo", "--start", "A", "--goal", "B"])
    ''')
    p = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, timeout=300)
    assert (p.returncode, p.stderr) == (130, "ompl-field: interrupted\n"), p.stderr[-2000:]


# -- SIGTERM: as Ctrl-C, with its own line and exit 143 ---------------------------------

def assert_terminated(rc, out, err):
    assert (rc, err) == (143, "ompl-field: terminated\n"), err[-3000:]
    assert out == ""


def test_sigterm_while_writing_outputs_removes_the_temporaries(old_outputs):
    # today: killed by the signal (exit -15), the staged .route.geojson.* and .route.csv.* left
    res = interrupt_at("write", ["plan", "--demo", "--start", "A", "--goal", "B", "--out",
                                 old_outputs / "route.geojson"], cwd=old_outputs, sig=signal.SIGTERM)
    assert_terminated(*res)
    assert_old_outputs_unchanged(old_outputs)


def test_sigterm_in_a_tour_and_in_bench(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    old = {"tour.geojson": "old", "tour.csv": "old", "tour.png": "old", "b.log": "old log"}
    for name, text in old.items():
        (out / name).write_text(text)
    res = interrupt_at("kernel", ["tour", "--demo", "--targets", "A,C,E", "--out", out / "tour.geojson"], cwd=out,
                       sig=signal.SIGTERM)
    assert_terminated(*res)
    res = interrupt_at("planner", ["bench", "--demo", "--cell-size", "300", "--start", "A", "--goal", "B",
                                   "--planners", "EnergyAStar,RRTstar", "--time", "120", "--runs", "1",
                                   "--log", out / "b.log"], cwd=out, env={"OF_TEST_PLANNER": "RRTstar"},
                       sig=signal.SIGTERM)  # EnergyAStar's log is staged by then
    assert_terminated(*res)
    assert {p.name: p.read_text() for p in out.iterdir()} == old


def test_the_temporaries_of_a_killed_run_are_removed_by_the_next(old_outputs):
    """SIGKILL cannot be handled: the next run writing beside them removes what a dead
    writer left (its PID is in the names), and nothing else."""
    args = ["plan", "--demo", "--start", "A", "--goal", "B", "--out", old_outputs / "route.geojson"]
    rc, _, _ = interrupt_at("write", args, cwd=old_outputs, sig=signal.SIGKILL)
    assert rc == -signal.SIGKILL
    left = set(dir_listing(old_outputs)) - set(OLD)
    staged = tuple(f".{q.name}." for q in route_set_paths(old_outputs / "route.geojson"))
    assert len(left) >= 3 and all(n.startswith(staged) for n in left), left
    host = re.sub(r"[^A-Za-z0-9-]", "-", socket.gethostname())[:32]
    live = f".route.csv.ompl-field.{host}.{os.getpid()}.abcdefgh.csv"  # a writer still running
    mine = [".route.geojson.keep", ".route.geojson.ompl-field.notes", live]  # the user's own files
    for name in mine:
        (old_outputs / name).write_text("mine")
    r = subprocess.run([sys.executable, "-m", "ompl_field.cli", *map(str, args)], capture_output=True, text=True,
                       timeout=300)
    assert (r.returncode, r.stderr) == (0, ""), r.stderr[-2000:]
    new_set = [q.name for q in route_set_paths(old_outputs / "route.geojson")]
    assert dir_listing(old_outputs) == sorted({*OLD, *new_set, *mine})  # today: the temporaries stay for good
