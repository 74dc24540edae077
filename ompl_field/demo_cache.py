"""The demo field's disk cache: data, never code.

A built demo field is kept as one ``.npz`` file (read with ``allow_pickle=False``): its
arrays, plus a ``meta`` member holding JSON (format version, the field's scalar state,
its CRS as WKT and its transform as six numbers, its fingerprint and the demo points).
Reading one back checks the format version, every array's dtype and shape, and the
fingerprint recomputed from the arrays; anything else (a planted pickle, another
layout, a truncated file) is logged and the field is built again, and nothing in the
file is ever executed.

The folder is made ``0700``; an existing folder is used only when it belongs to this
user and no one else can write to it (else nothing is read from or written to it: the
field is built in memory). Files are written to a temporary in the folder and renamed
into place, with the permissions the user's umask gives.
"""

from __future__ import annotations

import json
import logging
import math
import os
import stat
import tempfile
from pathlib import Path
from typing import Any, Optional

import numpy as np

from .outputs import current_umask
from .terrain import FieldModel, deferred_value

__all__ = ["FORMAT", "usable_dir", "save_field", "load_field"]

_logger = logging.getLogger("ompl_field")

#: The cache files' format version (in their JSON): a file of another version is rebuilt.
FORMAT = 1

#: The arrays a field's state holds, their dtypes (None: any of ``_INDEX_DTYPES``) and
#: whether they are a grid (the elevation's shape) or a table (one entry per class).
_ARRAYS: dict = {"_elevation": ("float32", "grid"), "_class_index": (None, "grid"), "_class_codes": ("int64", "table"),
                 "_mu_lut": ("float64", "table"), "_pass_lut": ("bool", "table")}
_INDEX_DTYPES = ("uint8", "uint16")
#: Arrays computed from the content that the file keeps too (the filled elevation needs
#: scipy.ndimage, whose import alone costs a small command 0.1-0.3 s)
_DERIVED = {"z_filled": "float32"}


def usable_dir(d: Path) -> bool:
    """Make ``d`` (mode 0700) or check that the existing ``d`` is a folder of this user
    that neither group nor others can write; False (logged) when it cannot be used."""
    try:
        if not d.exists():
            d.parent.mkdir(parents=True, exist_ok=True)
            os.mkdir(d, 0o700)
        st = os.stat(d)
    except OSError as exc:
        _logger.info("demo cache %s not used: %s", d, exc.strerror or exc)
        return False
    if not stat.S_ISDIR(st.st_mode):
        _logger.warning("demo cache %s not used: not a directory", d)
        return False
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        _logger.warning("demo cache %s not used: owned by another user (uid %d)", d, st.st_uid)
        return False
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        _logger.warning("demo cache %s not used: group or others can write to it (mode %o)", d,
                        stat.S_IMODE(st.st_mode))
        return False
    return True


def _kept_json(value: Any) -> Any:
    """A CRS or transform entry of a field's state as JSON (ValueError for anything else)."""
    if value is None:
        return None
    obj = value.get()
    if obj is None:
        return None
    if hasattr(obj, "to_wkt"):
        return {"crs_wkt": obj.to_wkt(), "label": value.label()}
    coeffs = tuple(obj)[:6] if hasattr(obj, "__iter__") else ()
    if len(coeffs) == 6 and all(isinstance(c, float) for c in coeffs):
        return {"affine": list(coeffs)}
    raise ValueError(f"cannot keep {type(obj).__name__} in the cache")


def save_field(path: Path, field: FieldModel, points: dict) -> None:
    """Write ``field`` (its state, its derived arrays) and its demo ``points`` to ``path``
    (a temporary renamed into place). Raises ValueError for a field state the format
    cannot hold, OSError when the file cannot be written."""
    state = field.__getstate__()
    arrays: dict = {}
    scalars: dict = {}
    kept: dict = {}
    for key, value in state.items():
        if key == "_lazy":
            continue
        if isinstance(value, np.ndarray):
            arrays[key] = value
        elif all(hasattr(value, a) for a in ("get", "label")):  # the CRS and transform entries
            kept[key] = "same:_crs" if key == "_source_crs" and value is state.get("_crs") else _kept_json(value)
        elif isinstance(value, dict):
            scalars[key] = {"items": [[int(k), v] for k, v in value.items()]}
        elif isinstance(value, tuple):
            scalars[key] = {"tuple": list(value)}
        elif value is None or isinstance(value, (str, int, float, bool)):
            scalars[key] = {"value": value}
        else:
            raise ValueError(f"cannot keep the field's {key} ({type(value).__name__}) in the cache")
    for key in _DERIVED:
        arrays["derived." + key] = np.ascontiguousarray(getattr(field, key))
    meta = {"format": FORMAT, "scalars": scalars, "kept": kept, "fingerprint": field.fingerprint,
            "points": {k: [float(x), float(y)] for k, (x, y) in points.items()}}
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".part")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)
        os.chmod(tmp, 0o666 & ~current_umask())  # mkstemp makes 0600: the file follows the umask
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


class _Bad(Exception):
    """A cache file that is not one this version wrote."""


def _meta(arrays: Any) -> dict:
    raw = arrays["meta"]
    if raw.dtype != np.uint8 or raw.ndim != 1:
        raise _Bad("meta is not JSON bytes")
    meta = json.loads(raw.tobytes().decode("utf-8"))
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise _Bad(f"format {meta.get('format') if isinstance(meta, dict) else None!r}, not {FORMAT}")
    return meta


def _restore_kept(entry: Any) -> Any:
    if entry is None:
        return None
    if isinstance(entry, dict) and isinstance(entry.get("crs_wkt"), str) and isinstance(entry.get("label"), str):
        wkt = entry["crs_wkt"]

        def make_crs() -> Any:
            from rasterio.crs import CRS

            return CRS.from_wkt(wkt)

        return deferred_value(make_crs, entry["label"])
    coeffs = entry.get("affine") if isinstance(entry, dict) else None
    if isinstance(coeffs, list) and len(coeffs) == 6 and all(isinstance(c, float) and math.isfinite(c) for c in coeffs):
        def make_affine() -> Any:
            from affine import Affine

            return Affine(*coeffs)

        return deferred_value(make_affine)
    raise _Bad(f"bad CRS or transform entry {entry!r}")


def _restore_scalar(entry: Any) -> Any:
    if not isinstance(entry, dict) or len(entry) != 1:
        raise _Bad(f"bad entry {entry!r}")
    (kind, v), = entry.items()
    if kind == "value" and (v is None or isinstance(v, (str, int, float, bool))):
        return v
    if kind == "tuple" and isinstance(v, list) and all(isinstance(x, (int, float)) for x in v):
        return tuple(v)
    if kind == "items" and isinstance(v, list) and all(isinstance(p, list) and len(p) == 2 and isinstance(p[0], int)
                                                       for p in v):
        return {k: val for k, val in v}
    raise _Bad(f"bad entry {entry!r}")


def _check_arrays(arrays: dict) -> None:
    z = arrays.get("_elevation")
    idx = arrays.get("_class_index")
    if z is None or idx is None or z.ndim != 2 or min(z.shape) < 2:
        raise _Bad("no elevation grid")
    k = None
    for key, (dtype, kind) in _ARRAYS.items():
        a = arrays.get(key)
        if a is None:
            raise _Bad(f"no {key}")
        if (a.dtype.name not in _INDEX_DTYPES) if dtype is None else (a.dtype.name != dtype):
            raise _Bad(f"{key} is {a.dtype}")
        if kind == "grid" and a.shape != z.shape:
            raise _Bad(f"{key} has shape {a.shape}, the elevation {z.shape}")
        if kind == "table":
            k = a.shape[0] if k is None else k
            if a.ndim != 1 or a.shape[0] != k or k == 0:
                raise _Bad(f"{key} has shape {a.shape}")
    if int(idx.max()) >= int(k or 0):
        raise _Bad("class index out of its tables")
    for key, dtype in _DERIVED.items():
        a = arrays.get("derived." + key)
        if a is None or a.dtype.name != dtype or a.shape != z.shape:
            raise _Bad(f"derived {key} missing or of another dtype or shape")


def load_field(path: Path) -> Optional[tuple[FieldModel, dict]]:
    """The field and demo points kept in ``path``, or None: no such file, or one that is
    not a valid cache file of this version (logged; the caller builds the field again)."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {name: npz[name] for name in npz.files}
        meta = _meta(arrays)
        _check_arrays(arrays)
        state: dict = {k: v for k, v in arrays.items() if k in _ARRAYS or not (k == "meta" or k.startswith("derived."))}
        for key, entry in meta["scalars"].items():
            state[str(key)] = _restore_scalar(entry)
        for key, entry in meta["kept"].items():
            state[str(key)] = None if entry == "same:_crs" else _restore_kept(entry)
        if meta["kept"].get("_source_crs") == "same:_crs":
            state["_source_crs"] = state.get("_crs")
        # the derived arrays, not the fingerprint: that is computed again from the arrays
        state["_lazy"] = {key: arrays["derived." + key] for key in _DERIVED}
        field = FieldModel.__new__(FieldModel)
        field.__setstate__(state)  # the pickle protocol's restore, on data checked above
        if field.fingerprint != meta["fingerprint"]:
            raise _Bad("its arrays do not match its fingerprint")
        points = {str(k): (float(x), float(y)) for k, (x, y) in meta["points"].items()}
    except FileNotFoundError:
        return None
    except Exception as exc:  # not a cache file of this version: never executed, built again
        _logger.warning("demo cache %s is not a valid cache file (%s: %s); building the demo field again",
                        path, type(exc).__name__, exc)
        return None
    return field, points
