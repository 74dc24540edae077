"""Compiled helpers of the terrain model (private; see :mod:`ompl_field.terrain`).

They turn a landcover raster of integer codes (any integer dtype) and the elevation into
the field's small-integer class index in one pass each, with no whole-grid temporaries:
a class is a pair (landcover code, the DEM has data there). Codes are found either by
their offset from the smallest code (``lo``; a table over the code range) or by binary
search in the sorted distinct codes (wide code ranges).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def mark_pairs_offset(lc, z, lo, seen):
    """``seen[code - lo, has_data] = True`` for every cell (``seen`` (range, 2) bool)."""
    rows, cols = lc.shape
    for r in range(rows):
        for c in range(cols):
            has = 1 if math.isfinite(z[r, c]) else 0
            seen[np.int64(lc[r, c]) - lo, has] = True


@njit(cache=True, nogil=True)
def fill_offset(lc, z, lo, slot, out):
    """``out[r, c] = slot[code - lo, has_data]``."""
    rows, cols = lc.shape
    for r in range(rows):
        for c in range(cols):
            has = 1 if math.isfinite(z[r, c]) else 0
            out[r, c] = slot[np.int64(lc[r, c]) - lo, has]


@njit(cache=True, nogil=True)
def mark_pairs_sorted(lc, z, codes, seen):
    """:func:`mark_pairs_offset` with codes found in the sorted distinct ``codes``."""
    rows, cols = lc.shape
    for r in range(rows):
        for c in range(cols):
            has = 1 if math.isfinite(z[r, c]) else 0
            seen[np.searchsorted(codes, lc[r, c]), has] = True


@njit(cache=True, nogil=True)
def fill_sorted(lc, z, codes, slot, out):
    """:func:`fill_offset` with codes found in the sorted distinct ``codes``."""
    rows, cols = lc.shape
    for r in range(rows):
        for c in range(cols):
            has = 1 if math.isfinite(z[r, c]) else 0
            out[r, c] = slot[np.searchsorted(codes, lc[r, c]), has]
