"""Renaming an output set into place as a set: every destination's old file is kept aside
(a hard link, else moved) until the last rename is done and put back if any rename fails.

Before the first rename a journal ``.NAME.ompl-field.HOST.PID.XXXXXXXX.commit`` (beside the
set's first destination) lists every destination, where its old file is kept and the new
file's inode (a rename keeps it, so the new file is told from anything else); it is
removed once the last rename is done, and the old files after it. A journal whose writer
no longer runs (killed by SIGKILL between two renames) therefore means an unfinished set:
:func:`recover_commits`, run by the next writer into that folder, puts every old file back.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import threading
from pathlib import Path
from typing import Callable, Optional

from .output_files import backup_name, dead_writer, temp_prefix

__all__ = ["OutputError", "replace_all", "recover_commits"]


class OutputError(Exception):
    """An output set could not be renamed into place; every destination was restored to
    what it was before (the message says so, or names what could not be restored)."""


_lock = threading.Lock()
_recovered: set[str] = set()  # folders already looked at by this process


def _keep_old(dest: Path, backup: Path) -> Optional[bool]:
    """Keep ``dest``'s current file as ``backup``: whether it was moved rather than
    hard-linked, or None when there is none."""
    if not os.path.lexists(dest):
        return None
    try:
        os.link(dest, backup, follow_symlinks=False)
        return False
    except OSError:  # a file system without hard links: move it aside
        os.rename(dest, backup)
        return True


def _file_id(path: "os.PathLike[str] | str") -> tuple[int, int]:
    try:
        st = os.lstat(path)
    except OSError:
        return (-1, -1)
    return (st.st_dev, st.st_ino)


def _write_journal(path: Path, entries: list) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(entries))
    os.replace(tmp, path)


def replace_all(staged: dict[Path, Path], mode: int, forget: Callable[[Path], None]) -> None:
    """Rename each temporary of ``staged`` (destination -> temporary, removed from it as it
    is renamed) onto its destination with ``mode``, all or none (OutputError when one
    fails: every destination is then as it was). ``forget(tmp)``: the registry's."""
    token = secrets.token_hex(4)
    items = list(staged.items())
    if not items:
        return
    backups = [backup_name(d, token) for d, _ in items]
    entries = [[str(d), str(b), *_file_id(t)] for (d, t), b in zip(items, backups)]
    journal = items[0][0].with_name(f"{temp_prefix(items[0][0])}{token}.commit")
    _write_journal(journal, entries)
    done: list[tuple[Path, Optional[Path]]] = []
    dest = items[0][0]
    try:
        for (dest, tmp), backup in zip(items, backups):
            os.chmod(tmp, mode)
            moved = _keep_old(dest, backup)
            try:
                os.replace(tmp, dest)
            except BaseException:
                if moved:
                    os.replace(backup, dest)
                elif moved is not None:
                    os.unlink(backup)
                raise
            forget(tmp)
            del staged[dest]
            done.append((dest, None if moved is None else backup))
    except BaseException as exc:
        lost = _roll_back(done)
        with contextlib.suppress(OSError):
            journal.unlink()
        what = f"{dest}: {exc.strerror or exc}" if isinstance(exc, OSError) else f"{dest}: {exc!r}"
        if lost:
            raise OutputError(f"cannot write {what}; could not restore {'; '.join(lost)}") from exc
        raise OutputError(f"cannot write {what}; no output was replaced (the previous files are as they "
                          f"were)") from exc
    journal.unlink()  # the set is in place
    for _, old in done:
        if old is not None:
            with contextlib.suppress(OSError):
                os.unlink(old)


def _roll_back(done: list[tuple[Path, Optional[Path]]]) -> list[str]:
    """Put every replaced destination back as it was; returns what could not be."""
    lost = []
    for dest, backup in reversed(done):
        try:
            if backup is None:
                os.unlink(dest)  # it did not exist before
            else:
                os.replace(backup, dest)
        except OSError as exc:
            lost.append(f"{dest} ({exc.strerror or exc}; the previous file is kept as {backup})"
                        if backup else f"{dest} ({exc.strerror or exc})")
    return lost


def recover_commits(folder: Path) -> list[str]:
    """Once per process per folder: put back the sets that writers killed while renaming
    them into place left unfinished (their journals in ``folder``); returns the
    destinations restored."""
    key = str(folder)
    with _lock:
        if key in _recovered:
            return []
        _recovered.add(key)
    restored = []
    try:
        names = [n for n in os.listdir(folder) if n.endswith(".commit") and dead_writer(n)]
    except OSError:
        return []
    for name in names:
        try:
            entries = json.loads((folder / name).read_text())
        except (OSError, ValueError):
            continue
        for dest, backup, dev, ino in entries:
            with contextlib.suppress(OSError):
                ours = _file_id(dest) == (dev, ino)  # the killed writer's new file is in place
                if os.path.lexists(backup):
                    if ours or not os.path.lexists(dest):
                        os.replace(backup, dest)
                        restored.append(dest)
                    else:  # not renamed yet (or changed since): the old file is still there
                        os.unlink(backup)
                elif ours:
                    os.unlink(dest)  # there was none before the killed writer's
                    restored.append(dest)
        with contextlib.suppress(OSError):
            (folder / name).unlink()
    return restored
