"""ompl-field compile (ompl_field.warmup): the demo's calls compiled ahead, in worker
processes, into numba's on-disk cache, from which a later process loads them without
compiling."""

import os
import subprocess
import sys

import pytest

from ompl_field import warmup
from ompl_field.cli import main

WARM = "from ompl_field.warmup import warm; print(warm('sampler'))"  # the part that compiles least


def _warm_in_fresh_process(cache_dir):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    out = subprocess.run([sys.executable, "-c", WARM], capture_output=True, text=True, timeout=900, env=env)
    assert out.returncode == 0, out.stderr
    return float(out.stdout.split()[-1])


@pytest.mark.slow
def test_a_part_compiled_once_is_loaded_by_the_next_process(tmp_path):
    assert _warm_in_fresh_process(tmp_path / "nc") > 0  # an empty cache: compiled
    assert _warm_in_fresh_process(tmp_path / "nc") == 0  # the next process loads every kernel it needs


def test_every_part_runs_once_in_order_and_reports(monkeypatch):
    ran = []
    monkeypatch.setattr(warmup, "PARTS", {"a": lambda: ran.append("a"), "b": lambda: ran.append("b")})
    seen = []
    out = warmup.compile_kernels(1, lambda part, s: seen.append((part, s)))
    assert ran == ["a", "b"] and [p for p, _ in seen] == ["a", "b"]
    assert set(out) == {"a", "b"} and all(s == 0 for s in out.values())  # nothing compiled in those parts


def test_compile_refuses_a_bad_job_count(capsys):
    assert main(["compile", "--jobs", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--jobs must be a positive" in err and len(err.splitlines()) == 1


def test_ctrl_c_while_compiling_is_one_line_and_leaves_no_worker(tmp_path):
    import signal
    import time

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "nc"))
    p = subprocess.Popen([sys.executable, "-m", "ompl_field.cli", "compile", "--jobs", "2"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    first = p.stderr.readline()  # written before the workers start
    assert first.startswith("ompl-field compile: compiling the planning kernels")
    time.sleep(3)  # the workers importing and compiling (an empty cache)
    os.killpg(p.pid, signal.SIGINT)
    out, err = p.communicate(timeout=120)
    assert (p.returncode, out, err) == (130, "", "ompl-field: interrupted\n")
    deadline = time.monotonic() + 30
    while True:  # every process of its group (the workers) is gone
        try:
            os.killpg(p.pid, 0)
        except ProcessLookupError:
            break
        assert time.monotonic() < deadline, "a warm-up worker outlived the command"
        time.sleep(0.2)


def test_the_compile_marker_exists_exactly_while_numba_compiles(tmp_path):
    from numba import njit
    from numba.core import event

    from ompl_field.compiling import compile_marker

    marker = tmp_path / "compiling"
    seen = []

    class Observer(event.Listener):  # installed first: told before the marker's listener
        def on_start(self, ev):
            pass

        def on_end(self, ev):
            seen.append(marker.exists())

    with event.install_listener("numba:compile", Observer()):
        with compile_marker(marker):
            assert not marker.exists()
            njit(lambda x: x + 1)(1)  # a function no cache holds: compiled here
            assert not marker.exists()
    assert seen and all(seen)
