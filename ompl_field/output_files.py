"""What an output may replace, and the files the output machinery keeps beside it.

- :func:`why_not_replaceable`: an output destination must be nothing yet or a regular
  file that is not one of the command's inputs (compared by resolved path and by
  ``(st_dev, st_ino)``, so a symbolic or hard link to an input is caught too); a folder,
  a device, a FIFO, a socket or a symbolic link is never replaced.
- The temporaries and backups of a writer are named ``.NAME.ompl-field.HOST.PID.XXXXXXXX…``
  beside the destination ``NAME``; :func:`clean_stale` removes those of this host whose
  writer process no longer runs (a run killed by SIGKILL, which nothing can handle).
- :func:`try_lock`: the lock file ``.NAME.ompl-field.lock`` beside each destination,
  taken with ``fcntl.flock`` while a set of outputs is renamed into place, so two commands
  writing the same outputs commit one after the other, never interleaved.
"""

from __future__ import annotations

import contextlib
import os
import re
import socket
import stat
import threading
from pathlib import Path
from typing import Iterable, Optional, Union

__all__ = ["protect_inputs", "clear_protected", "protected_input", "why_not_replaceable", "temp_prefix",
           "backup_name", "is_our_temporary", "dead_writer", "clean_stale", "lock_path", "try_lock", "unlock"]

PathLike = Union[str, "os.PathLike[str]"]

_TAG = "ompl-field"
_HOST = re.sub(r"[^A-Za-z0-9-]", "-", socket.gethostname())[:32] or "host"
#: ``.NAME.ompl-field.HOST.PID.XXXXXXXX`` and then anything (the suffix, ``-journal``, ``.bak``)
_TEMP_RE = re.compile(rf"^\..+\.{_TAG}\.(?P<host>[A-Za-z0-9-]+)\.(?P<pid>\d+)\.[a-z0-9_]{{8}}(?:[.-].*)?$")

_lock = threading.Lock()
_protected: dict[str, str] = {}                   # resolved input path -> what it is (a flag)
_protected_ids: dict[tuple[int, int], str] = {}   # (st_dev, st_ino) of an input -> what it is
_cleaned: set[str] = set()                        # folders already swept by this process


def protect_inputs(inputs: Iterable[tuple[PathLike, str]]) -> None:
    """Record the command's input files (``(path, what)``, e.g. ``(dem, "--dem")``): no
    output may be one of them, however it is named."""
    with _lock:
        for p, what in inputs:
            path = Path(p)
            _protected.setdefault(str(path.resolve()), what)
            with contextlib.suppress(OSError):
                st = path.stat()
                _protected_ids.setdefault((st.st_dev, st.st_ino), what)


def clear_protected() -> None:
    """Forget every recorded input (for in-process callers running several commands)."""
    with _lock:
        _protected.clear()
        _protected_ids.clear()


def protected_input(dest: PathLike) -> Optional[str]:
    """What input ``dest`` is (its flag), or None."""
    path = Path(dest)
    with _lock:
        hit = _protected.get(str(path.resolve()))
        if hit is None:
            with contextlib.suppress(OSError):
                st = path.stat()
                hit = _protected_ids.get((st.st_dev, st.st_ino))
    return hit


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def why_not_replaceable(dest: PathLike) -> Optional[str]:
    """Why ``dest`` may not be replaced by an output (None when it may): it is an input of
    the command, a symbolic link, or exists and is not a regular file. Never opens it (a
    FIFO is not read)."""
    path = Path(dest)
    what = protected_input(path)
    if what is not None:
        return f"it is the command's input ({what}); an output never replaces an input"
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        return f"cannot inspect it ({exc.strerror or exc})"
    if stat.S_ISLNK(st.st_mode):
        return f"it is a symbolic link (to {os.readlink(path)}); give the file itself"
    if not stat.S_ISREG(st.st_mode):
        return f"it is {_kind(st.st_mode)}"
    return None


def temp_prefix(dest: Path) -> str:
    """The start of this process's temporary names for ``dest`` (mkstemp adds 8 characters)."""
    return f".{dest.name}.{_TAG}.{_HOST}.{os.getpid()}."


def backup_name(dest: Path, token: str) -> Path:
    """Where the old ``dest`` is kept while a set is committed (``token``: 8 characters)."""
    return dest.with_name(f"{temp_prefix(dest)}{token}.bak")


def is_our_temporary(name: str) -> bool:
    return _TEMP_RE.match(name) is not None


def _dead(pid: int) -> bool:
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except OSError:  # EPERM: it runs, as another user
        return False
    return False


def dead_writer(name: str) -> bool:
    """Whether ``name`` is a temporary, backup or journal of a writer on this host whose
    process no longer runs."""
    m = _TEMP_RE.match(name)
    return m is not None and m.group("host") == _HOST and _dead(int(m.group("pid")))


def clean_stale(folder: Path) -> list[str]:
    """Remove, once per process, the temporaries and backups in ``folder`` that a writer
    on this host left when it was killed (its PID no longer runs), and the lock files no
    process holds; only names of the patterns above. Returns the temporaries removed."""
    key = str(folder)
    with _lock:
        if key in _cleaned:
            return []
        _cleaned.add(key)
    removed = []
    try:
        names = os.listdir(folder)
    except OSError:
        return []
    for name in names:
        if name.startswith(".") and name.endswith(_LOCK_SUFFIX) and len(name) > len(_LOCK_SUFFIX) + 1:
            dest = folder / name[1:-len(_LOCK_SUFFIX)]  # a lock file its killed holder left: if free, remove it
            with contextlib.suppress(OSError):
                fd = try_lock(dest)
                if fd is not None:
                    unlock(dest, fd)
            continue
        if not dead_writer(name):
            continue
        with contextlib.suppress(OSError):
            if stat.S_ISREG(os.lstat(folder / name).st_mode):
                os.unlink(folder / name)
                removed.append(name)
    return removed


_LOCK_SUFFIX = f".{_TAG}.lock"


def lock_path(dest: Path) -> Path:
    return dest.with_name(f".{dest.name}{_LOCK_SUFFIX}")


def try_lock(dest: Path) -> Optional[int]:
    """Take ``dest``'s lock file without waiting: its descriptor, or None while another
    process holds it. The lock file is removed by its holder (:func:`unlock`), so a lock
    taken on a file that was meanwhile removed or replaced is let go and taken again."""
    import fcntl

    path = lock_path(dest)
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return None
        except BaseException:
            os.close(fd)
            raise
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)  # its holder removed it as we opened it: take the new one


def unlock(dest: Path, fd: int) -> None:
    """Remove ``dest``'s lock file and let the lock go (removed first, while held, so no
    other process can take a lock on a file about to disappear)."""
    with contextlib.suppress(OSError):
        os.unlink(lock_path(dest))
    os.close(fd)
