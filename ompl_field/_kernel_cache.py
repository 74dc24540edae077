"""Keys numba's on-disk cache of a kernel module's functions to the sources they compile in.

numba keys each cached function to its own source file only. A kernel that inlines, or
calls, compiled functions of another module (or compiles in another module's constant
arrays) then keeps its cached machine code when only that other file changes: after a
``git pull`` into an editable install, the search would go on running yesterday's
physics or queue. :func:`key_to_sources` makes the cache key of every cached function of
a module the digest of its own file and of the files it depends on, so that a change to
any of them compiles it afresh. It sets the stamp numba's cache index compares
(``FunctionCache._cache_file._source_stamp``); where a numba version has no such thing,
it does nothing and numba's own key stays.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any, Sequence

__all__ = ["key_to_sources"]


def sources_digest(files: Sequence[str]) -> bytes:
    """SHA-256 over the files' contents, in order (each prefixed by its length)."""
    h = hashlib.sha256()
    for f in files:
        data = Path(f).read_bytes()
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.digest()


def key_to_sources(namespace: dict[str, Any], files: Sequence[str]) -> int:
    """Key the cached compiled functions defined in the module whose globals are
    ``namespace`` to the contents of ``files`` (the module's own file first, then those
    it compiles in). Returns how many functions were keyed."""
    digest = sources_digest(files)
    module = namespace["__name__"]
    n = 0
    for obj in list(namespace.values()):
        py_func = getattr(obj, "py_func", None)
        cache_file = getattr(getattr(obj, "_cache", None), "_cache_file", None)
        if py_func is None or getattr(py_func, "__module__", None) != module or cache_file is None:
            continue
        if hasattr(cache_file, "_source_stamp"):
            cache_file._source_stamp = digest
            n += 1
    return n
