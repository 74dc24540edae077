"""Progress reports (ompl_field.progress) and the command line's bar on a terminal.

The bar tests run the CLI with stderr on a pseudo-terminal (the ``pty`` module) and the
bar's delay forced to 0 (``OMPL_FIELD_PROGRESS_DELAY``), so that whether a bar is drawn
never depends on how fast the machine is.
"""

import fcntl
import io
import os
import pty
import re
import select
import signal
import struct
import subprocess
import sys
import termios
import threading

import pytest

import ompl_field as of
from ompl_field import progress
from ompl_field.tours import leg_matrix
from conftest import run_cli


@pytest.fixture
def recorded():
    """A recording reporter installed for the test: the list of its calls."""
    calls = []
    lock = threading.Lock()

    def rec(stage, done, total):
        with lock:
            calls.append((stage, done, total))

    with progress.reporting(rec):
        yield calls


def test_report_is_a_no_op_without_a_reporter():
    assert progress.get_reporter() is None
    assert progress.report("search", 10, 100) is None


def test_reporting_installs_and_restores():
    calls = []
    outer = lambda *a: calls.append(("outer",) + a)
    with progress.reporting(outer):
        with progress.reporting(lambda *a: calls.append(("inner",) + a)):
            progress.report("a", 1, 2)
        progress.report("b", 2, 2)
    progress.report("c", 3, 3)
    assert calls == [("inner", "a", 1, 2), ("outer", "b", 2, 2)]
    assert progress.get_reporter() is None


def test_set_reporter_returns_the_previous_one():
    f = lambda *a: None
    assert progress.set_reporter(f) is None
    try:
        assert progress.get_reporter() is f
    finally:
        assert progress.set_reporter(None) is f


def test_leg_matrix_reports_each_source(recorded):
    field = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
    targets = {"A": (40.0, 40.0), "B": (320.0, 40.0), "C": (320.0, 320.0)}
    leg_matrix(field, "medium", targets)
    legs = [c for c in recorded if c[0] == "legs"]
    assert legs == [("legs", 0, 3), ("legs", 1, 3), ("legs", 2, 3), ("legs", 3, 3)]


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_terminal_bar_nests_stages_and_clears_on_close():
    out = _Tty()
    bar = progress.TerminalBar(out, delay=0.0, interval=60.0)
    bar("planning", 0, 1)
    bar("legs", 3, 9)
    bar("search", 5, 10)
    last = out.getvalue().rsplit("\r", 1)[-1]
    assert last.startswith("planning · legs 3/9 · search") and "5/10" in last, last
    bar("legs", 4, 9)  # the outer stage again: the inner search is over
    assert out.getvalue().rsplit("\r", 1)[-1].startswith("planning · legs"), out.getvalue()
    bar("planning", 1, 1)
    bar.close()
    assert out.getvalue().endswith("\r\x1b[K")
    n = len(out.getvalue())
    bar("planning", 0, 1)  # closed: draws nothing more
    assert len(out.getvalue()) == n and "\n" not in out.getvalue()


def test_terminal_bar_waits_for_its_delay():
    out = _Tty()
    bar = progress.TerminalBar(out, delay=3600.0)
    bar("planning", 0, 1)
    bar.close()
    assert out.getvalue() == ""  # never drawn, nothing to clear


def test_terminal_bar_from_many_threads():
    out = _Tty()
    bar = progress.TerminalBar(out, delay=0.0, interval=0.001)

    def work(i):
        for d in range(200):
            bar(f"stage{i}", d, 200)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    bar.close()
    assert out.getvalue().endswith("\r\x1b[K") and "\n" not in out.getvalue()


def _read_all(fd):
    chunks = []
    while True:
        try:
            ready, _, _ = select.select([fd], [], [], 300)
            data = os.read(fd, 65536) if ready else b""
        except OSError:  # EIO: the child closed its end
            break
        if not data:
            break
        chunks.append(data)
    return b"".join(chunks).decode(errors="replace")


#: the pseudo-terminal's width
COLUMNS = 60


def _cli_on_a_tty(args, env=None, cwd=None):
    """Run the CLI with stderr on a pseudo-terminal; returns (rc, stdout, stderr text)."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, COLUMNS, 0, 0))
    full_env = {**os.environ, "OMPL_FIELD_PROGRESS_DELAY": "0", **(env or {})}
    p = subprocess.Popen([sys.executable, "-m", "ompl_field.cli", *map(str, args)], stdout=subprocess.PIPE,
                         stderr=slave, env=full_env, cwd=cwd)
    os.close(slave)
    try:
        err = _read_all(master)
        out = p.stdout.read().decode()
        p.wait(timeout=300)
    finally:
        os.close(master)
        if p.poll() is None:
            p.kill()
    return p.returncode, out, err


@pytest.mark.parametrize("args", [
    ["plan", "--demo", "--start", "A", "--goal", "B"],
    ["tour", "--demo", "--targets", "A,B,C"],
], ids=["plan", "tour"])
def test_cli_draws_a_bar_on_a_terminal_and_clears_it(args):
    rc, out, err = _cli_on_a_tty(args)
    assert rc == 0, err
    assert "reading rasters" in err and "planning" in err, repr(err)
    assert "\n" not in err and err.endswith("\r\x1b[K"), repr(err[-200:])  # cleared: nothing left drawn
    assert out.startswith("field jacksboro-demo")
    # 3 columns to spare: the "^C" a terminal echoes on Ctrl-C stays on the bar's line (a
    # wrapped one left the bar on screen above the interrupt line)
    drawn = re.findall(r"\r([^\r]*?)\x1b\[K", err)
    assert drawn and max(len(d) for d in drawn) <= COLUMNS - 3, drawn
    if args[0] == "tour":
        assert "planning · legs" in err, repr(err)


def test_cli_draws_no_bar_without_a_terminal():
    res = run_cli("plan", "--demo", "--start", "A", "--goal", "B", env={**os.environ,
                                                                          "OMPL_FIELD_PROGRESS_DELAY": "0"})
    assert res.returncode == 0 and res.stderr == "", res.stderr


def test_cli_draws_no_bar_with_verbose():
    rc, out, err = _cli_on_a_tty(["-v", "plan", "--demo", "--start", "A", "--goal", "B"])
    assert rc == 0 and "\x1b[K" not in err, repr(err[-500:])


def test_ctrl_c_clears_the_bar_and_prints_one_line(tmp_path):
    """Ctrl-C while the kernel runs (the stage hook of test_interrupts), stderr on a terminal
    with the bar drawn: the bar is wiped and the line follows; nothing is drawn after it."""
    from test_interrupts import CHILD

    master, slave = pty.openpty()
    r, w = os.pipe()
    env = {**os.environ, "OMPL_FIELD_PROGRESS_DELAY": "0", "OF_TEST_STAGE": "kernel", "OF_TEST_MARK_FD": str(w)}
    p = subprocess.Popen([sys.executable, "-c", CHILD, "plan", "--demo", "--start", "A", "--goal", "B"],
                         stdout=subprocess.PIPE, stderr=slave, pass_fds=(w,), start_new_session=True, env=env,
                         cwd=tmp_path)
    os.close(slave)
    os.close(w)
    try:
        ready, _, _ = select.select([r], [], [], 180)
        assert ready and os.read(r, 100).decode().strip() == "kernel"
        os.killpg(p.pid, signal.SIGINT)
        err = _read_all(master)
        assert p.wait(timeout=60) == 130
    finally:
        os.close(r)
        os.close(master)
        if p.poll() is None:
            p.kill()
    assert "planning" in err, repr(err)
    assert err.endswith("\r\x1b[Kompl-field: interrupted\r\n"), repr(err[-300:])
    assert err.count("ompl-field: interrupted") == 1 and err.count("\n") == 1
    assert p.stdout.read() == b""
