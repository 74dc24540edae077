"""No output replaces an input, a device, a FIFO or a link; an output set is committed as
a set (restored when a rename fails) and two commands on the same outputs do not mix;
signals from the process's first line give one line and their exit code."""

import json
import os
import select
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from conftest import corner_pair
from ompl_field.export import route_set_paths
from test_outputs import NO_LOAD, one_line


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    return corner_pair(tmp_path_factory.mktemp("safety"), 20, seed=11, relief_m=60.0)


def no_load(args, cwd):
    """The CLI with loading the rasters made an error: the refusal must come before."""
    return subprocess.run([sys.executable, "-c", NO_LOAD, *map(str, args)], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


def snapshot(d):
    return {p.name: (p.read_bytes() if p.is_file() and not p.is_symlink() else os.readlink(p) if p.is_symlink()
                     else "dir") for p in d.iterdir()}


def conflict_cases(d, a, b):
    """(argv, the output the error must name, what it must say)."""
    field = ["--dem", d / "dem.tif", "--landcover", d / "lc.tif"]
    ab = ["--start", a, "--goal", b]
    bench = ["bench", *field, *ab, "--planners", "EnergyAStar", "--runs", "1"]
    return [
        # the cases: the DEM turned into GeoJSON, the landcover into SQLite, the targets into the CSV
        (["plan", *field, *ab, "--out", d / "dem.tif"], d / "dem.tif", "input (--dem)"),
        (["bench", *field[:2], "--landcover", d / "lc.tif", *ab, "--log", d / "c.log", "--db", d / "lc.tif"],
         d / "lc.tif", "input (--landcover)"),
        (["tour", *field, "--targets", d / "t.csv", "--out", d / "t.geojson"], d / "t.csv", "input (--targets)"),
        # a derived name: the CSV beside the GeoJSON, bench's log
        (["plan", *field, *ab, "--out", d / "lc.geojson"], d / "lc.csv", "input (--landcover)"),
        ([*bench, "--log", d / "h.log"], d / "h.log", "input (--dem)"),  # a hard link to the DEM
        ([*bench[:-4], "--planners", "EnergyAStar,PRMstar", "--runs", "1", "--log", d / "b.log"], d / "b.proxy.log",
         "input (--landcover)"),
        ([*bench, "--log", d / "b.log", "--plots", d / "p"], d / "p-energy.png", "input (--landcover)"),
        # a symbolic link and a hard link to an input
        (["plan", *field, *ab, "--out", d / "sym.geojson"], d / "sym.geojson", "input (--dem)"),
        (["plan", *field, *ab, "--out", d / "hard.geojson"], d / "hard.geojson", "input (--dem)"),
        # a vehicle profile is an input too
        (["plan", *field, *ab, "--vehicle", d / "v.json", "--out", d / "v.geojson"], d / "v.geojson",
         "input (--vehicle)"),
        # not a regular file: a device, a FIFO, a link to something else
        (["plan", *field, *ab, "--out", "/dev/null"], "/dev/null", "a character device"),
        (["plan", *field, *ab, "--out", d / "fifo.geojson"], d / "fifo.geojson", "a FIFO"),
        (["plan", *field, *ab, "--out", d / "other.geojson"], d / "other.geojson", "a symbolic link"),
        # two outputs of one command on one file
        (["plan", *field, *ab, "--out", d / "x.csv"], d / "x.csv", "another of its outputs"),
        ([*bench, "--log", d / "same.log", "--db", d / "same.log"], d / "same.log", "another of its outputs"),
    ]


def test_no_output_replaces_an_input_a_device_a_fifo_or_a_link(pair, tmp_path):
    # today: exit 0, the DEM is GeoJSON, the landcover SQLite, t.csv the route CSV; /dev/null a regular file (root)
    src, a, b = pair
    d = tmp_path
    for name in ("dem.tif", "lc.tif"):
        (d / name).write_bytes((src / name).read_bytes())
    (d / "t.csv").write_text(f"name,x,y\nP,{a}\nQ,{b}\n")
    (d / "v.json").write_text('{"name": "mine", "mass_kg": 500, "max_ascent_deg": 25}')
    (d / "p-energy.png").symlink_to(d / "lc.tif")
    (d / "sym.geojson").symlink_to(d / "dem.tif")
    os.link(d / "dem.tif", d / "hard.geojson")
    os.link(d / "dem.tif", d / "h.log")
    (d / "b.proxy.log").symlink_to(d / "lc.tif")
    (d / "v.geojson").symlink_to(d / "v.json")
    os.mkfifo(d / "fifo.geojson")
    (d / "elsewhere.txt").write_text("not an input")
    (d / "other.geojson").symlink_to(d / "elsewhere.txt")
    (d / "lc.csv").symlink_to(d / "lc.tif")
    before = snapshot(d)
    for args, path, why in conflict_cases(d, a, b):
        r = no_load(args, d)
        line = one_line(r.stderr)
        assert r.returncode == 2, (args, r.stderr)
        assert line.startswith(f"ompl-field: error: cannot write {path} (") and why in line, (args, line)
        assert snapshot(d) == before, args  # nothing written, replaced or removed, not even a probe


def test_the_campaign_database_is_not_an_input(tmp_path, pair):
    src, a, b = pair
    cfg = tmp_path / "c.toml"
    cfg.write_text(textwrap.dedent(f'''
        planners = ["EnergyAStar"]
        time_limits = [1]
        [fields.f]
        dem = "{src / 'dem.tif'}"
        landcover = "{src / 'lc.tif'}"
        [problems.p]
        field = "f"
        start = [{a}]
        goal = [{b}]
    '''))
    for db, what in ((src / "dem.tif", "fields dem"), (cfg, "input (CONFIG)")):
        before = db.read_bytes()
        r = subprocess.run([sys.executable, "-m", "ompl_field.cli", "campaign", cfg, "--workers", "0", "--db", db],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and what in one_line(r.stderr), r.stderr
        assert db.read_bytes() == before


def test_start_equal_to_goal_is_refused_before_anything_is_written(tmp_path):
    # today: the three files are written, then exit 1 with ZeroDivisionError (the savings column)
    r = subprocess.run([sys.executable, "-m", "ompl_field.cli", "plan", "--demo", "--start", "A", "--goal", "A",
                        "--out", tmp_path / "x.geojson"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stderr
    assert one_line(r.stderr).startswith("ompl-field: error: --start A and --goal A are the same point")
    assert list(tmp_path.iterdir()) == []


# -- the set is committed as a set ----------------------------------------------------------

FAIL_RENAME = textwrap.dedent('''
    import os, sys
    import ompl_field.outputs as io

    real = os.replace

    def replace(src, dst, **k):  # the PNG's rename fails, as for an immutable route.png
        if str(dst).endswith("route.png") and ".bak" not in str(src):
            raise PermissionError(1, "Operation not permitted")
        return real(src, dst, **k)

    os.replace = replace
    from ompl_field.cli import entry
    entry(sys.argv[1:])
''')

OLD = {"route.geojson": "old geojson", "route.csv": "old csv", "route.png": "old png"}


def test_a_failing_rename_restores_every_file_of_the_set(tmp_path):
    # today: exit 1 "internal error: PermissionError", the new GeoJSON and CSV beside the old PNG
    for name, text in OLD.items():
        (tmp_path / name).write_text(text)
    r = subprocess.run([sys.executable, "-c", FAIL_RENAME, "plan", "--demo", "--start", "A", "--goal", "B",
                        "--out", tmp_path / "route.geojson"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stderr
    line = one_line(r.stderr)
    assert line.startswith(f"ompl-field: error: cannot write {tmp_path / 'route.png'}: Operation not permitted")
    assert "no output was replaced" in line
    assert {p.name: p.read_text() for p in tmp_path.iterdir()} == OLD  # no temporary, backup or lock left


HOLD = textwrap.dedent('''
    import fcntl, os, sys, time

    role, mark_fd, outdir = sys.argv[1], int(os.environ["OF_TEST_MARK_FD"]), os.environ["OF_TEST_OUTDIR"]
    marked = []

    def mark(what):
        if not marked:
            marked.append(True)
            os.write(mark_fd, (what + "\\n").encode())

    if role == "first":  # renames its first file into place, then waits to be let go
        real, release = os.replace, os.environ["OF_TEST_RELEASE"]

        def replace(src, dst, **k):
            out = real(src, dst, **k)
            if str(dst).startswith(outdir) and not os.path.basename(dst).startswith(".") and not marked:
                mark("renaming")  # (an output, not a file of the machinery)
                t0 = time.monotonic()
                while not os.path.exists(release) and time.monotonic() - t0 < 120:
                    time.sleep(0.005)
            return out
        os.replace = replace
    else:  # says when it finds a lock in the output folder taken
        real_flock = fcntl.flock

        def flock(fd, op):
            try:
                return real_flock(fd, op)
            except BlockingIOError:
                num = fd if isinstance(fd, int) else fd.fileno()
                if os.readlink(f"/proc/self/fd/{num}").startswith(outdir):
                    mark("waiting")
                raise
        fcntl.flock = flock
    from ompl_field.cli import entry
    entry(sys.argv[2:])
''')


def start_held(role, args, outdir, release):
    r, w = os.pipe()
    env = {**os.environ, "OF_TEST_MARK_FD": str(w), "OF_TEST_OUTDIR": str(outdir), "OF_TEST_RELEASE": str(release)}
    p = subprocess.Popen([sys.executable, "-c", HOLD, role, *map(str, args)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, pass_fds=(w,), env=env, text=True)
    os.close(w)
    return p, r


def read_mark(fd, timeout=300):
    """The child's mark, or "" when it exited without one."""
    ready, _, _ = select.select([fd], [], [], timeout)
    assert ready, "no mark and no exit"
    return os.read(fd, 100).decode().strip()


def test_two_commands_on_one_out_commit_one_after_the_other(tmp_path):
    # today: the second command's files land while the first is renaming its own: the
    # folder ends with the second's GeoJSON beside the first's CSV and PNG
    out, ref = tmp_path / "out", tmp_path / "ref"
    out.mkdir()
    ref.mkdir()
    release = tmp_path / "release"
    plan = ["plan", "--demo", "--no-refine", "--start", "A", "--goal"]  # (the refinement stops on the clock)
    second = [*plan, "C", "--out", out / "route.geojson"]
    r = subprocess.run([sys.executable, "-m", "ompl_field.cli", *map(str, [*plan, "C", "--out", ref / "route.geojson"])],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    p1, m1 = start_held("first", [*plan, "B", "--out", out / "route.geojson"], out, release)
    p2 = m2 = None
    try:
        assert read_mark(m1) == "renaming", p1.communicate()[1][-2000:]
        p2, m2 = start_held("second", second, out, release)
        got = read_mark(m2)  # "waiting" (the lock), or "" when it ran through
        release.write_text("go")
        r1, r2 = p1.communicate(timeout=300), p2.communicate(timeout=300)
        assert (p1.returncode, r1[1], p2.returncode, r2[1]) == (0, "", 0, ""), (r1[1][-2000:], r2[1][-2000:])
        assert got == "waiting"
    finally:
        for p in (p1, p2):
            if p is not None and p.poll() is None:
                p.kill()
        for fd in (m1, m2):
            if fd is not None:
                os.close(fd)
    # the second's whole set: the files of the same command run alone (but its planning time)
    def route_of(d):
        feats = json.loads((d / "route.geojson").read_text())["features"]
        return [{**f, "properties": {k: v for k, v in f["properties"].items() if k != "seconds"}} for f in feats]

    assert route_of(out) == route_of(ref)
    for name in ("route.csv", "route.png"):
        assert (out / name).read_bytes() == (ref / name).read_bytes(), name
    assert sorted(p.name for p in out.iterdir()) == sorted(q.name for q in route_set_paths(out / "route.geojson"))


# -- a signal at any moment from the process's start ------------------------------------------

SITE_HOOK = textwrap.dedent('''
    import os, sys

    at, sig = os.environ.get("OF_TEST_SIGNAL_AT"), int(os.environ.get("OF_TEST_SIGNAL", "2"))

    class Finder:  # signals the process when the module is about to be imported
        @staticmethod
        def find_spec(name, path=None, target=None):
            if name == at:
                sys.meta_path.remove(Finder)
                os.kill(os.getpid(), sig)
            return None

    if at:
        sys.meta_path.insert(0, Finder)
''')


@pytest.mark.parametrize("how", ["console script", "python -m"])
def test_a_signal_while_the_package_is_imported_is_one_line(tmp_path, how):
    """Each stage is reached by an import hook (a sitecustomize on PYTHONPATH), not by a
    sleep: the signal comes exactly as the named module is about to be imported."""
    # today: a KeyboardInterrupt traceback (SIGINT) or a silent death by the signal (SIGTERM)
    script = Path(sys.executable).with_name("ompl-field")
    if how == "console script" and not script.exists():
        pytest.skip("the console script is not installed beside this interpreter")
    exe = [str(script)] if how == "console script" else [sys.executable, "-m", "ompl_field.cli"]
    (tmp_path / "sitecustomize.py").write_text(SITE_HOOK)
    for at in ("ompl_field.errors", "ompl_field.cli", "ompl_field.cli._common", "ompl_field.cli.plan"):
        for sig, line, code in ((2, "ompl-field: interrupted\n", 130), (15, "ompl-field: terminated\n", 143)):
            env = {**os.environ, "PYTHONPATH": str(tmp_path), "OF_TEST_SIGNAL_AT": at, "OF_TEST_SIGNAL": str(sig)}
            r = subprocess.run([*exe, "plan", "--demo", "--start", "A", "--goal", "B"], capture_output=True,
                               text=True, timeout=120, env=env)
            assert (r.returncode, r.stderr, r.stdout) == (code, line, ""), (at, sig, r.stderr[-2000:])


def test_only_the_command_s_process_installs_the_early_handler():
    r = subprocess.run([sys.executable, "-c", "import signal, ompl_field.cli; "
                        "print(signal.getsignal(signal.SIGINT) is signal.default_int_handler, "
                        "signal.getsignal(signal.SIGTERM) is signal.SIG_DFL)"],
                       capture_output=True, text=True, timeout=120)
    assert r.stdout.split() == ["True", "True"], r.stderr


def test_a_set_cut_by_sigkill_between_two_renames_is_put_back_by_the_next_run(tmp_path):
    # today: the new GeoJSON stays beside the old CSV and PNG for good
    out = tmp_path / "out"
    out.mkdir()
    for name, text in OLD.items():
        (out / name).write_text(text)
    plan = ["plan", "--demo", "--no-refine", "--start", "A", "--goal", "B"]
    p, m = start_held("first", [*plan, "--out", out / "route.geojson"], out, tmp_path / "never")
    try:
        assert read_mark(m) == "renaming", p.communicate()[1][-2000:]
        p.kill()  # SIGKILL: nothing of the process runs again
        p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
        os.close(m)
    assert (out / "route.geojson").read_text() != OLD["route.geojson"]  # the set is half renamed
    r = subprocess.run([sys.executable, "-m", "ompl_field.cli", *map(str, plan), "--out", out / "other.geojson"],
                       capture_output=True, text=True, timeout=300)
    assert (r.returncode, r.stderr) == (0, ""), r.stderr[-2000:]
    assert {n: (out / n).read_text() for n in OLD} == OLD  # the killed run's set undone
    assert sorted(p.name for p in out.iterdir()) == sorted({*OLD, *(q.name for q in route_set_paths(out / "other.geojson"))})
