"""numba's on-disk cache of a kernel is keyed to every source compiled into it
(ompl_field._kernel_cache): after a change to a module whose compiled function a cached
kernel inlines, the kernel runs the new code (numba keys a function to its own file
only), and with nothing changed it is still read from the cache."""

import subprocess
import sys
import textwrap

DEP = """
from numba import njit

@njit(cache=True, inline="always")
def val():
    return {value}
"""

MAIN = """
from numba import njit
from . import dep
from ompl_field import _kernel_cache

@njit(cache=True)
def f():
    return dep.val() * 10

_kernel_cache.key_to_sources(globals(), [__file__, dep.__file__])
"""

RUN = "import kc_demo.main as m; v = m.f(); print(v, sum(m.f.stats.cache_hits.values()))"


def _run(root):
    out = subprocess.run([sys.executable, "-c", RUN], cwd=root, capture_output=True, text=True, timeout=300,
                         env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin", "NUMBA_CACHE_DIR": str(root / "nc")})
    assert out.returncode == 0, out.stderr
    value, hits = out.stdout.split()
    return int(value), int(hits)


def test_a_change_to_an_inlined_module_recompiles_the_kernel(tmp_path):
    pkg = tmp_path / "kc_demo"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "dep.py").write_text(textwrap.dedent(DEP.format(value=1)))
    (pkg / "main.py").write_text(textwrap.dedent(MAIN))
    assert _run(tmp_path) == (10, 0)  # compiled, and cached
    assert _run(tmp_path) == (10, 1)  # nothing changed: read back from the cache
    (pkg / "dep.py").write_text(textwrap.dedent(DEP.format(value=2)))
    assert _run(tmp_path) == (20, 0)  # the inlined module changed: compiled afresh
    assert _run(tmp_path) == (20, 1)
