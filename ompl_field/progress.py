"""Progress of long work: library code reports, a front end (the command line) shows.

Library code calls :func:`report` between chunks of long work: the search between kernel
chunks (expansions done, an upper bound of the states), the tours once per leg search,
the command line once per stage (``"reading rasters"``, ``"planning"``, ``"writing"``).
Nothing is shown unless a reporter is installed (:func:`reporting`, :func:`set_reporter`);
then :func:`report` costs one global read. A reporter is any callable
``(stage, done, total)``; it may be called from any thread (the command line runs its
command in a worker thread, tours may run legs in a pool), so it must be thread-safe, as
:class:`TerminalBar` is.

Stages nest: a report of a stage not yet open opens it inside the open ones (the search
inside a tour's leg inside ``planning``); a report of an open stage closes those opened
inside it; ``done >= total`` (``total > 0``) closes it. ``total == 0`` means unknown; a
stage of one unit (``report(name, 0, 1)`` ... ``report(name, 1, 1)``, as the command
line's stages are) shows only its name and the time it has taken.

This module imports neither numpy nor tqdm (tqdm loads when a :class:`TerminalBar` is
made), so that library modules import it for free.

>>> seen = []
>>> with reporting(lambda stage, done, total: seen.append((stage, done, total))):
...     report("legs", 1, 9)
>>> report("legs", 2, 9)  # no reporter: nothing happens
>>> seen
[('legs', 1, 9)]
"""

from __future__ import annotations

import os
import sys
import threading
import time
from contextlib import contextmanager
from typing import IO, Callable, Iterator, Optional

__all__ = ["Reporter", "report", "reporting", "set_reporter", "get_reporter", "TerminalBar"]

#: ``(stage, done, total)``; ``total == 0``: unknown.
Reporter = Callable[[str, int, int], None]

_reporter: Optional[Reporter] = None
_install_lock = threading.Lock()


def report(stage: str, done: int, total: int) -> None:
    """Tell the installed reporter (if any) that ``done`` of ``total`` units of ``stage``
    are done (``total == 0``: unknown). Without a reporter: one global read, nothing else."""
    r = _reporter
    if r is not None:
        r(stage, done, total)


def get_reporter() -> Optional[Reporter]:
    """The reporter installed process-wide, or None."""
    return _reporter


def set_reporter(reporter: Optional[Reporter]) -> Optional[Reporter]:
    """Install ``reporter`` process-wide (None: none); returns the one it replaces."""
    global _reporter
    with _install_lock:
        previous, _reporter = _reporter, reporter
    return previous


@contextmanager
def reporting(reporter: Reporter) -> Iterator[Reporter]:
    """Install ``reporter`` for the ``with`` block (then the previous one again); a
    reporter with a ``close()`` method (:class:`TerminalBar`) is closed on the way out,
    so a bar is cleared before the block's caller prints its result."""
    previous = set_reporter(reporter)
    try:
        yield reporter
    finally:
        set_reporter(previous)
        close = getattr(reporter, "close", None)
        if close is not None:
            close()


_BAR = "{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}]"


class TerminalBar:
    """A one-line progress bar on a terminal (tqdm's format), drawn only once the work
    has lasted ``delay`` seconds and cleared by :meth:`close`; thread-safe.

    The line shows the open stages, outermost first, and the innermost one's count:
    ``planning · legs 3/9 · search:  41%|████      | 1.20M/2.90M [00:03<00:04]``. A ticker
    thread redraws it every ``interval`` seconds, so that the elapsed time moves while a
    stage reports nothing. :meth:`silence` stops all drawing at once for good (the
    command line's Ctrl-C handler calls it before it writes its last line).
    """

    def __init__(self, stream: Optional[IO[str]] = None, delay: float = 2.0, interval: float = 0.25) -> None:
        from tqdm import tqdm

        self._format = tqdm.format_meter
        self._stream = stream if stream is not None else sys.stderr
        self._delay, self._interval = float(delay), float(interval)
        self._lock = threading.Lock()
        self._t0 = time.monotonic()
        self._stages: list[list] = []      # [name, done, total, started]
        self._shown = False
        self._closed = False
        self._stop = threading.Event()
        self._ticker = threading.Thread(target=self._tick, name="ompl-field-progress", daemon=True)
        self._ticker.start()

    def __call__(self, stage: str, done: int, total: int) -> None:
        with self._lock:
            if self._closed:
                return
            names = [s[0] for s in self._stages]
            now = time.monotonic()
            if stage in names:
                del self._stages[names.index(stage) + 1:]
                entry = self._stages[-1]
                if done < entry[1]:
                    entry[3] = now  # counting again from the start: a new round
                entry[1], entry[2] = done, total
            else:
                self._stages.append([stage, done, total, now])
            if total > 0 and done >= total:
                self._stages.pop()
            self._draw(now)

    def _tick(self) -> None:
        while not self._stop.wait(self._interval):
            with self._lock:
                if self._closed:
                    return
                self._draw(time.monotonic())

    def _draw(self, now: float) -> None:
        """One redraw (under the lock)."""
        if now - self._t0 < self._delay or not self._stages:
            return
        *outer, (name, done, total, started) = self._stages
        prefix = " · ".join([f"{n} {d}/{t}" if t > 1 else n for n, d, t, _ in outer] + [name])
        try:
            width = os.get_terminal_size(self._stream.fileno()).columns or 80  # 0: a pty never sized
        except (OSError, ValueError, AttributeError):
            width = 80
        # 3 columns short of the edge: a terminal's "^C" echo then stays on the bar's line
        # (wrapping, it would leave the bar above the interrupt handler's line)
        width = max(width - 3, 10)
        if total > 1:
            line = self._format(done, total, now - started, ncols=width, prefix=prefix,
                                unit_scale=total >= 10_000, bar_format=_BAR)
        elif total == 0 and done > 0:  # a count without a bound
            line = self._format(done, None, now - started, prefix=prefix, unit_scale=done >= 10_000,
                                bar_format="{desc}: {n_fmt} [{elapsed}]")
        else:
            line = self._format(0, None, now - started, prefix=prefix, bar_format="{desc} [{elapsed}]")
        self._write("\r" + line[:width] + "\x1b[K")
        self._shown = True

    def _write(self, text: str) -> None:
        try:
            self._stream.write(text)
            self._stream.flush()
        except (OSError, ValueError):  # a closed or broken stderr: draw no more
            self._closed = True

    def close(self) -> None:
        """Stop drawing and clear the line if it was drawn."""
        self._stop.set()
        with self._lock:
            if not self._closed and self._shown:
                self._write("\r\x1b[K")
            self._closed = True

    def silence(self, timeout: float = 0.2) -> None:
        """Stop all drawing for good without clearing (a draw under way finishes first,
        up to ``timeout`` seconds); the lock stays held, so nothing draws after it."""
        self._stop.set()
        if self._lock.acquire(timeout=timeout):
            self._closed = True
