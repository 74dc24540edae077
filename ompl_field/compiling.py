"""When numba compiles: a callback at the first compilation of a process, and the seconds
spent compiling during a block (so that they are not counted as planning time).

The kernels are compiled on their first call after an install or upgrade and kept in
numba's on-disk cache; later processes load them (loading is not compiling, and neither
is reported here). Only numba's ``numba:compile`` events count, in any thread.
This module imports numba only when a function of it is called.
"""

from __future__ import annotations

import threading
from contextlib import contextmanager
from typing import Any, Callable, Iterator

__all__ = ["on_first_compile", "CompileClock", "compile_clock", "compile_marker"]

_first: dict[str, Any] = {}
_lock = threading.Lock()


def on_first_compile(callback: Callable[[], None]) -> None:
    """Call ``callback()`` once, before the next compilation numba starts in this process
    (never, when every kernel comes from the cache). A call before it has fired replaces
    the callback."""
    from numba.core import event

    class _Once(event.Listener):
        def on_start(self, ev: Any) -> None:
            with _lock:
                cb = _first.pop("callback", None)
            if cb is not None:
                cb()

        def on_end(self, ev: Any) -> None:
            pass

    with _lock:
        _first["callback"] = callback
        if "listener" not in _first:
            _first["listener"] = _Once()
            event.register("numba:compile", _first["listener"])


class CompileClock:
    """Seconds numba spent compiling while a :func:`compile_clock` block ran (nested
    compilations counted once)."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._depth = 0
        self._t0 = 0.0
        self._lock = threading.Lock()

    def on_start(self, ev: Any) -> None:
        import time

        with self._lock:
            if self._depth == 0:
                self._t0 = time.perf_counter()
            self._depth += 1

    def on_end(self, ev: Any) -> None:
        import time

        with self._lock:
            self._depth -= 1
            if self._depth == 0:
                self.seconds += time.perf_counter() - self._t0


@contextmanager
def compile_clock() -> Iterator[CompileClock]:
    """A :class:`CompileClock` of the compilations during the block, e.g. to take them out
    of a planning time: ``with compile_clock() as c: solve(); seconds -= c.seconds``."""
    from numba.core import event

    clock = CompileClock()

    class _Listener(event.Listener):
        def on_start(self, ev: Any) -> None:
            clock.on_start(ev)

        def on_end(self, ev: Any) -> None:
            clock.on_end(ev)

    with event.install_listener("numba:compile", _Listener()):
        yield clock


@contextmanager
def compile_marker(path: Any) -> Iterator[None]:
    """While the block runs, the file ``path`` exists exactly while numba compiles (made
    at a compilation's start, removed at its end; nested ones count once): a process
    watching this one from outside can tell compiling from hanging."""
    import os
    from pathlib import Path

    from numba.core import event

    marker = Path(path)
    depth = [0]
    lock = threading.Lock()

    class _Listener(event.Listener):
        def on_start(self, ev: Any) -> None:
            with lock:
                depth[0] += 1
                if depth[0] == 1:
                    marker.touch()

        def on_end(self, ev: Any) -> None:
            with lock:
                depth[0] -= 1
                if depth[0] == 0:
                    try:
                        os.unlink(marker)
                    except FileNotFoundError:
                        pass

    with event.install_listener("numba:compile", _Listener()):
        yield
