"""Ctrl-C on the command line: one line ``ompl-field: interrupted``, exit 130, no temporary
file left, no output set half replaced. SIGTERM is handled the same way, with the line
``ompl-field: terminated`` and exit 143 (128 + 15, as a shell reports a process that
SIGTERM ended). SIGKILL cannot be handled: the temporaries of such a run carry its PID in
their names and a later run removes them (``ompl_field.output_files.clean_stale``).

A KeyboardInterrupt raised inside a Python callback that C++ (an OMPL planner) or numba
called aborts the process or turns into a SystemError, so the command line's SIGINT
handler never raises. The command runs in a worker thread while the main thread only
waits (Python runs signal handlers on the main thread, between bytecodes: a C++ call that
blocked the main thread would delay them). On SIGINT (or SIGTERM) the handler kills the registered
child processes and the multiprocessing ones (a campaign's local Dask workers), removes
every registered temporary output, writes the line and leaves with ``os._exit(130)`` at
once: wherever the work is (reading rasters, building the lattice, the kernel, an OMPL
planner inside ``ompl.tools.Benchmark``) nothing of it needs to run again. Only while an
output set is being renamed into place is the exit deferred, until the last file is in
place (see ``ompl_field.outputs.when_settled``).

Library code keeps Python's KeyboardInterrupt: only :func:`run_interruptibly` installs
the handler, for the duration of one command.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from types import FrameType
from typing import Any, Callable, Optional

__all__ = ["run_interruptibly", "interrupted_exit", "flush_std_streams", "LINE", "PROFILE_ENV", "SIGNALS",
           "signal_exit", "TERMINATED_LINE", "EXIT_TERMINATED"]

LINE = "ompl-field: interrupted"
EXIT_INTERRUPTED = 130
TERMINATED_LINE = "ompl-field: terminated"
EXIT_TERMINATED = 143

#: The signals the command line handles: signal -> (its line, its exit code). The same
#: pairs are installed by ``ompl_field/__init__.py`` from the process's start (see there).
SIGNALS: dict[int, tuple[str, int]] = {signal.SIGINT: (LINE, EXIT_INTERRUPTED),
                                      signal.SIGTERM: (TERMINATED_LINE, EXIT_TERMINATED)}


def _quiet_unlink(path: bytes) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def _gil_holding_calls() -> tuple[Callable[[bytes], Any], Callable[[int], Any],
                                Callable[[int, bytes], Any], Callable[[int], Any]]:
    """libc's unlink, usleep, write and _exit called with the GIL held (ctypes.PyDLL), so
    that no other thread runs Python between them; the os module's calls without ctypes."""
    try:
        import ctypes

        libc = ctypes.PyDLL(None)
        write = libc.write
        return libc.unlink, libc.usleep, (lambda fd, data: write(fd, data, len(data))), libc._exit
    except (ImportError, OSError, AttributeError):
        return _quiet_unlink, (lambda us: None), os.write, os._exit


def interrupted_exit(signum: int = signal.SIGINT) -> None:
    """Kill the registered children and the multiprocessing ones, remove every registered
    temporary, write the signal's line and end the process with its exit code (SIGINT:
    130, SIGTERM: 143; see :data:`SIGNALS`).

    The command's worker thread may still be running. Temporaries cannot be registered
    meanwhile (the registry's lock is held), and the removal, the line and the exit are
    libc calls that keep the GIL, so the worker cannot open a temporary's path again
    (which would create it anew) in between; an open() it had already begun is finished
    by the second pass, 2 ms later (shorter than the interpreter's 5 ms switch interval)."""
    from ..outputs import inflight_paths, kill_children, registry_lock
    from ..progress import get_reporter

    silence = getattr(get_reporter(), "silence", None)
    if silence is not None:
        silence()  # a progress bar draws no more: the line below clears what it drew
    text, code = SIGNALS.get(signum, SIGNALS[signal.SIGINT])
    line = (("\r\x1b[K" if os.isatty(2) else "") + text + "\n").encode()  # over a progress bar or ^C
    unlink, pause, write, leave = _gil_holding_calls()
    with registry_lock():
        try:
            kill_children()
            _kill_process_pools()
            paths = [os.fsencode(p) for p in inflight_paths()]
            for p in paths:
                unlink(p)
            pause(2000)
            for p in paths:
                unlink(p)
            write(2, line)
        finally:
            leave(code)


def _kill_process_pools() -> None:
    """Kill the command's multiprocessing children (a campaign's LocalCluster workers, a
    tour's process pool): they share the terminal's process group, so they got the SIGINT
    too, but one that outlived the command by a moment could still write to stderr after
    the line (seen: a Dask worker logging its lost heartbeat, in CI under load). Nothing
    to do when multiprocessing was never imported."""
    mp = sys.modules.get("multiprocessing")
    if mp is None:
        return
    try:
        children = mp.active_children()
    except Exception:
        return
    for proc in children:  # (SIGKILL, not joined: a join lets a Dask nanny's thread run and respawn one)
        try:
            proc.kill()
        except Exception:
            pass


def _on_signal(signum: int, frame: Optional[FrameType]) -> None:
    from ..outputs import when_settled

    when_settled(lambda: interrupted_exit(signum))  # never raises into C++ or numba


def signal_exit(signum: int, frame: Optional[FrameType] = None) -> None:
    """A handler that ends the process at once (:func:`interrupted_exit`), for the time
    around a command (imports, parsing) when nothing is being renamed into place."""
    interrupted_exit(signum)


#: A file to write a cProfile of the command to (pstats format; the command runs in a
#: worker thread and the process leaves with ``os._exit``, so ``python -m cProfile`` sees
#: neither). Written when the command returns or raises, not on Ctrl-C.
PROFILE_ENV = "OMPL_FIELD_PROFILE"


def _call(fn: Callable[..., Any], args: tuple) -> Any:
    """``fn(*args)``, under cProfile when ``$OMPL_FIELD_PROFILE`` names a file."""
    out = os.environ.get(PROFILE_ENV)
    if not out:
        return fn(*args)
    import cProfile

    prof = cProfile.Profile()
    try:
        return prof.runcall(fn, *args)
    finally:
        prof.dump_stats(out)


def run_interruptibly(fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)`` with the command line's SIGINT and SIGTERM handling; returns its result or raises
    its exception (with its traceback). Off the main thread (no signal handler can be
    installed there) it simply calls ``fn``."""
    if threading.current_thread() is not threading.main_thread():
        return _call(fn, args)
    box: dict = {}

    def work() -> None:
        try:
            box["result"] = _call(fn, args)
        except BaseException as exc:  # handed to the main thread
            box["error"] = exc

    previous = {sig: signal.signal(sig, _on_signal) for sig in SIGNALS}
    try:
        worker = threading.Thread(target=work, name="ompl-field-command", daemon=True)
        worker.start()
        while worker.is_alive():
            worker.join(0.5)  # interruptible: the handler runs here
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if "error" in box:
        raise box.pop("error")
    return box.get("result")


def flush_std_streams() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # a closed pipe (| head): nothing more to say
            pass
