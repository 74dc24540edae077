"""ompl-field compile (ompl_field.warmup): the demo's calls compiled ahead, in worker
processes, into numba's on-disk cache, from which a later process loads them without
compiling."""

import os
import subprocess
import sys

import pytest

from ompl_field import warmup
from ompl_field.cli import main

WARM = "from ompl_field.warmup import warm; print(warm('turning'))"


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
