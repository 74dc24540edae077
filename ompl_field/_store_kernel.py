"""The search kernels' state store (private; see :mod:`ompl_field.search_store`).

A state's cost is stored as the bits of the float64 XOR those of +inf, in int64 arrays:
a state not reached is all zero bits, so a store of zeros takes memory only for the pages
the search touches. The sign bit (closed) is kept as it is. A store is dense (indexed by
state) or an open-addressing table (``keys`` of a power-of-two length, -1 = empty;
linear probing), which costs memory only for the states reached.
"""

from __future__ import annotations

from typing import Any

from numba import njit

from ._queue_kernel import as_bits, as_f64

__all__ = ["INF_BITS", "ZERO_BITS", "gload", "gstore", "slot", "slot_of", "rehash"]

INF_BITS = 0x7FF0000000000000
ZERO_BITS = INF_BITS  # the stored form of a cost of 0.0


@njit(cache=True, nogil=True, inline="always")
def gload(g: Any, i: Any) -> Any:
    """The cost stored at ``g[i]`` (``inf``: not reached; the sign bit set: closed)."""
    return as_f64(g[i] ^ INF_BITS)


@njit(cache=True, nogil=True, inline="always")
def gstore(g: Any, i: Any, v: Any) -> None:
    """Store the cost ``v`` at ``g[i]``."""
    g[i] = as_bits(v) ^ INF_BITS


@njit(cache=True, nogil=True, inline="always")
def slot(keys: Any, s: Any) -> Any:
    """Slot of state ``s`` in the open-addressing table ``keys``: where it is, or the
    empty slot where it goes."""
    m = keys.shape[0] - 1  # a power of two minus one
    i = ((s ^ (s >> 16)) * 73244475) & m
    while True:
        k = keys[i]
        if k == s or k == -1:
            return i
        i = (i + 1) & m


@njit(cache=True, nogil=True)
def slot_of(keys: Any, s: Any) -> Any:
    """:func:`slot` for callers outside the kernels."""
    return slot(keys, s)


@njit(cache=True, nogil=True)
def rehash(keys: Any, g: Any, parent: Any, new_keys: Any, new_g: Any, new_parent: Any) -> None:
    """Move a sparse state table into larger arrays (fresh: keys -1, g zeros; ``parent``
    empty: not kept)."""
    track = parent.shape[0] > 0
    for i in range(keys.shape[0]):
        k = keys[i]
        if k >= 0:
            j = slot(new_keys, k)
            new_keys[j] = k
            new_g[j] = g[i]
            if track:
                new_parent[j] = parent[i]


# numba's cache keyed to every source compiled in (ompl_field._kernel_cache)
from . import _kernel_cache, _queue_kernel  # noqa: E402
_kernel_cache.key_to_sources(globals(), [__file__, _queue_kernel.__file__])
