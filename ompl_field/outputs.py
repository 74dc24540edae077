"""Outputs: every file is written to a temporary beside its destination and renamed into
place; output sets (all files replaced or none, committed under a lock with a rollback);
the registry of temporaries and child processes that an interrupted command line
(:mod:`ompl_field.cli`) removes before it leaves. What a destination may be, the
temporaries' names and the locks: :mod:`ompl_field.output_files`.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterable, Iterator, Optional, Union

from .errors import FieldError
from .output_commit import OutputError, recover_commits, replace_all
from .output_files import clean_stale, lock_path, temp_prefix, try_lock, unlock, why_not_replaceable

if TYPE_CHECKING:
    import subprocess

#: A destination file: a path or its string.
Dest = Union[str, "os.PathLike[str]"]



# -- outputs: temporaries, output sets, what an interrupt must clean up -----------------
#
# Every output is written to a temporary file beside its destination and renamed into
# place. The temporaries (and child processes writing them) are registered here, so that
# an interrupted command line (ompl_field.cli) can remove them before it leaves; while a
# temporary is being created or an output set is being renamed into place, an interrupt
# waits (see when_settled) so it never leaves an unregistered temporary or half a set.


class _Inflight:
    lock = threading.RLock()
    temps: set = set()           # temporary paths not yet renamed or removed
    children: set = set()        # subprocess.Popen objects writing temporaries
    dirs: set = set()            # temporary folders (their children's work), removed after them
    hold = 0                     # > 0: creating a temporary or renaming a set into place
    pending: Optional[Callable[[], None]] = None   # run as soon as hold drops to 0


_sets = threading.local()        # .current: the active OutputSet of this thread


@contextlib.contextmanager
def _settling() -> Iterator[None]:
    """A section an interrupt must not cut (see :func:`when_settled`)."""
    with _Inflight.lock:
        _Inflight.hold += 1
    try:
        yield
    finally:
        with _Inflight.lock:
            _Inflight.hold -= 1
            if _Inflight.hold == 0 and _Inflight.pending is not None:
                _Inflight.pending()


def when_settled(fn: Callable[[], None]) -> bool:
    """Run ``fn`` now (True), or, while a temporary is being created or an output set is
    being renamed into place, as soon as that is done (False). For the CLI's interrupt."""
    with _Inflight.lock:
        if _Inflight.hold:
            _Inflight.pending = _Inflight.pending or fn
            return False
        fn()  # under the lock: no other thread starts renaming a set meanwhile
    return True


def kill_children() -> None:
    """Kill (and reap) the registered child processes that write temporaries, then remove
    the registered temporary folders (see :func:`registered_directory`)."""
    import shutil

    with _Inflight.lock:
        for proc in list(_Inflight.children):
            with contextlib.suppress(Exception):
                proc.kill()
                proc.wait(5)
        for d in sorted(_Inflight.dirs):
            shutil.rmtree(d, ignore_errors=True)


@contextlib.contextmanager
def registered_directory(prefix: str, parent: Optional[Dest] = None) -> Iterator[Path]:
    """A new temporary folder (``tempfile.mkdtemp(prefix=prefix, dir=parent)``), registered
    while the block runs so that an interrupted command line removes it (after killing the
    registered children, which may be writing in it), and removed when the block ends."""
    import shutil

    with _settling():
        d = tempfile.mkdtemp(prefix=prefix, dir=None if parent is None else os.fspath(parent))
        with _Inflight.lock:
            _Inflight.dirs.add(d)
    try:
        yield Path(d)
    finally:
        shutil.rmtree(d, ignore_errors=True)
        with _Inflight.lock:
            _Inflight.dirs.discard(d)


def inflight_paths() -> list:
    """Every registered temporary, and the sqlite rollback journal that may sit beside it."""
    with _Inflight.lock:
        return [q for t in sorted(_Inflight.temps) for q in (t, f"{t}-journal")]


def discard_inflight() -> None:
    """Kill the registered child processes and remove every registered temporary."""
    with _Inflight.lock:
        kill_children()
        for p in inflight_paths():
            with contextlib.suppress(OSError):
                os.unlink(p)
        _Inflight.temps.clear()


@contextlib.contextmanager
def registered_child(*popen_args: Any, **popen_kw: Any) -> Iterator[subprocess.Popen[Any]]:
    """Start a ``subprocess.Popen(*popen_args, **popen_kw)`` that writes a temporary output
    and register it while it runs. An interrupt that arrives while the child is being
    started waits until it is registered, so it is always killed, never left running."""
    import subprocess

    with _settling():
        proc = subprocess.Popen(*popen_args, **popen_kw)
        with _Inflight.lock:
            _Inflight.children.add(proc)
    try:
        yield proc
    finally:
        with _Inflight.lock:
            _Inflight.children.discard(proc)


def _forget(tmp: Path) -> None:
    with _Inflight.lock:
        _Inflight.temps.discard(str(tmp))


def _remove(tmp: Path) -> None:
    for p in (Path(tmp), Path(f"{tmp}-journal")):
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
    _forget(tmp)


def current_umask() -> int:
    """The process's umask, read without changing it where Linux allows."""
    try:  # Linux: read it without changing it (os.umask would, for every thread)
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _Inflight.lock:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def atomic_path(dest: Path) -> Path:
    """A new, registered temporary path beside ``dest`` (its folders are created); the
    caller writes it and renames it into place (prefer :func:`atomic_write`)."""
    dest = Path(dest)
    with _settling():
        dest.parent.mkdir(parents=True, exist_ok=True)
        recover_commits(dest.parent)  # a set a killed run was renaming into place: put back
        clean_stale(dest.parent)  # what earlier killed runs left here
        fd, tmp = tempfile.mkstemp(prefix=temp_prefix(dest), suffix=dest.suffix, dir=dest.parent)
        with _Inflight.lock:
            _Inflight.temps.add(tmp)
        os.close(fd)
    return Path(tmp)


def _unwritable(dest: Path) -> Optional[str]:
    """Why ``dest`` cannot be written (None when it can): it is an input, not a regular
    file (:func:`~ompl_field.output_files.why_not_replaceable`), or the nearest existing
    folder above it is not a folder or refuses a new file."""
    reason = why_not_replaceable(dest)
    if reason:
        return reason
    up = dest.parent
    while not up.exists() and up != up.parent:
        up = up.parent
    if not up.is_dir():
        return f"{up} is not a directory"
    try:  # a real probe: permissions, ACLs, read-only file systems, root
        tmp = atomic_path(up / f"{dest.name}.probe")
    except OSError as exc:
        return f"cannot create a file in {up} ({exc.strerror or exc})"
    _remove(tmp)
    return None


def check_writable(paths: Iterable[Optional[Dest]], what: str = "output") -> None:
    """Raise FieldError naming the first of ``paths`` that cannot be written (or that is
    given twice: one file would overwrite the other); writes nothing but a probe file
    (removed at once), so it can run before any planning."""
    seen: dict[str, Dest] = {}
    for p in paths:
        if p is None:
            continue
        key = str(Path(p).resolve())
        if key in seen:
            raise FieldError(f"cannot write {p} ({what}): it is also {seen[key]}, another output of the command")
        seen[key] = p
        reason = _unwritable(Path(p))
        if reason:
            raise FieldError(f"cannot write {p} ({what}): {reason}")


class OutputSet:
    """Outputs that are replaced together or not at all (see :func:`output_set`)."""

    def __init__(self) -> None:
        self.staged: dict[Path, Path] = {}   # destination -> temporary, in the order staged

    def stage(self, dest: Dest) -> Path:
        """A temporary for ``dest``, renamed into place when the set is committed."""
        dest = Path(dest)
        old = self.staged.pop(dest, None)
        if old is not None:
            _remove(old)
        self.staged[dest] = tmp = atomic_path(dest)
        return tmp

    def unstage(self, dest: Dest) -> None:
        tmp = self.staged.pop(Path(dest), None)
        if tmp is not None:
            _remove(tmp)

    def path_of(self, dest: Dest) -> Path:
        """Where ``dest``'s new content is now: its temporary if staged, else ``dest``."""
        return self.staged.get(Path(dest), Path(dest))

    def discard(self) -> None:
        for tmp in self.staged.values():
            _remove(tmp)
        self.staged.clear()

    def commit(self) -> None:
        """Rename every staged file into place, all or none: each destination's old file is
        kept aside (a hard link, else moved) until the last rename is done, and put back if
        any rename fails (OutputError). The destinations' locks are held meanwhile, so two
        commands writing the same files commit one after the other (the second waits)."""
        for dest in self.staged:
            reason = why_not_replaceable(dest)
            if reason:
                raise FieldError(f"cannot write {dest}: {reason}")
        mode = 0o666 & ~current_umask()  # mkstemp makes 0600; outputs follow the umask
        locks = _lock_all(list(self.staged))
        try:
            with _settling():  # an interrupt waits until every file is in place (or restored)
                replace_all(self.staged, mode, _forget)
        finally:
            for dest, fd in locks:
                _forget(lock_path(dest))
                unlock(dest, fd)


#: Seconds between two attempts at a lock another command holds.
LOCK_POLL_S = 0.02


def _lock_all(dests: list[Path]) -> list[tuple[Path, int]]:
    """Take every destination's lock, in one order for every process (no deadlock), each
    registered as a temporary once taken (an interrupt removes it); waits for a lock that
    another process holds, where an interrupt may end the command."""
    held: list[tuple[Path, int]] = []
    try:
        for dest in sorted(dests, key=str):
            while True:
                with _settling():
                    fd = try_lock(dest)
                    if fd is not None:
                        held.append((dest, fd))
                        with _Inflight.lock:
                            _Inflight.temps.add(str(lock_path(dest)))
                if fd is not None:
                    break
                time.sleep(LOCK_POLL_S)
    except BaseException:
        for dest, fd in held:
            _forget(lock_path(dest))
            unlock(dest, fd)
        raise
    return held


def current_output_set() -> Optional[OutputSet]:
    return getattr(_sets, "current", None)


@contextlib.contextmanager
def output_set() -> Iterator[OutputSet]:
    """``with output_set():`` every :func:`atomic_write` inside (in this thread) is staged
    and renamed into place only when the block ends without an error; on any error (or
    interrupt) every staged temporary is removed and no destination is replaced. Nested
    blocks join the outermost set."""
    outer = current_output_set()
    if outer is not None:
        yield outer
        return
    _sets.current = s = OutputSet()
    try:
        try:
            yield s
        except BaseException:
            s.discard()
            raise
        try:
            s.commit()
        finally:
            s.discard()  # whatever a failed commit left
    finally:
        _sets.current = None


@contextlib.contextmanager
def atomic_write(dest: Dest) -> Iterator[Path]:
    """``with atomic_write(dest) as tmp:`` write ``tmp``; on success it replaces ``dest``
    (inside an :func:`output_set`: when the set ends), on any error it is removed and
    ``dest`` is left as it was. The file follows the umask."""
    with output_set() as s:
        tmp = s.stage(dest)
        try:
            yield tmp
        except BaseException:
            s.unstage(dest)
            raise


def staged_path(dest: Dest) -> Path:
    """The file holding ``dest``'s new content in the current output set (its
    temporary until the set is committed), else ``dest``."""
    s = current_output_set()
    return s.path_of(dest) if s is not None else Path(dest)


def registry_lock() -> threading.RLock:
    """The lock that guards the registry: while it is held no temporary is registered,
    renamed or removed (the interrupt handler holds it while it cleans up)."""
    return _Inflight.lock


def exit_pending() -> bool:
    """Whether an interrupt is waiting for the current settled section to end."""
    return _Inflight.pending is not None
