"""Compiled helpers of the terrain model (private; see :mod:`ompl_field.terrain`).

They turn a landcover raster of integer codes (any integer dtype) and the elevation into
the field's small-integer class index in two passes (one marks the classes present, one
fills the index), with no whole-grid temporaries: a class is a pair (landcover code, the
DEM has data there). Codes are found either by their offset from the smallest code
(``lo``; a table over the code range) or by binary search in the sorted distinct codes
(wide code ranges).
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def class_pairs(lc: np.ndarray, z: np.ndarray, lo: int, codes: Optional[np.ndarray], table: np.ndarray,
                out: Optional[np.ndarray]) -> None:
    """One pass over the cells. A cell's pair is (its code's row of ``table``: ``code - lo``,
    or with ``codes`` not None the code's place in the sorted distinct ``codes``; 1 if the
    DEM has data there, else 0). ``out`` None: mark the pairs present, ``table[pair] =
    True`` (``table`` (rows, 2) bool); else ``out[r, c] = table[pair]``."""
    rows, cols = lc.shape
    for r in range(rows):
        for c in range(cols):
            has = 1 if math.isfinite(z[r, c]) else 0
            if codes is None:
                i = np.int64(lc[r, c]) - lo
            else:
                i = np.int64(np.searchsorted(codes, lc[r, c]))
            if out is None:
                table[i, has] = True
            else:
                out[r, c] = table[i, has]
