"""Friction tables: landcover class code -> friction coefficient mu (None = impassable).

Presets
-------
``"paper"``
    Ma et al. 2023, Table 1. Codes: 1 road surface 0.1, 2 soil ground 0.4, 3 grass
    land 0.5, 4 stone ground 0.8, 5 bush 0.9, 6 water (impassable).
``"worldcover"``
    ESA WorldCover 10 m class codes, mapped onto Table 1 by analogy (our choice, not the
    paper's): 10 tree cover 0.9 and 20 shrubland 0.9 (as bush), 30 grassland 0.5,
    40 cropland 0.4 (as soil), 50 built-up 0.1 (as road), 60 bare/sparse 0.8 (as
    stone), 100 moss and lichen 0.5; 70 snow/ice, 80 water, 90 herbaceous wetland and
    95 mangroves impassable.

User tables are JSON or TOML files mapping codes to a number or to ``null`` /
``"impassable"``, e.g. TOML ``1 = 0.1`` / ``6 = "impassable"`` (optionally under a
``[friction]`` table).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Optional, Union

from .errors import FrictionError
from .inputs import parse_json, parse_toml, read_bounded

__all__ = ["PAPER_CLASSES", "PAPER_FRICTION", "WORLDCOVER_FRICTION", "FrictionTable", "load_friction"]

FrictionTable = dict[int, Optional[float]]

#: Class code -> name of the paper's six landcover classes (Table 1).
PAPER_CLASSES: dict[int, str] = {1: "road", 2: "soil", 3: "grass", 4: "stone", 5: "bush", 6: "water"}

PAPER_FRICTION: FrictionTable = {1: 0.1, 2: 0.4, 3: 0.5, 4: 0.8, 5: 0.9, 6: None}

WORLDCOVER_FRICTION: FrictionTable = {
    10: 0.9, 20: 0.9, 30: 0.5, 40: 0.4, 50: 0.1, 60: 0.8,
    70: None, 80: None, 90: None, 95: None, 100: 0.5,
}

WORLDCOVER_CLASSES: dict[int, str] = {
    10: "tree", 20: "shrub", 30: "grass", 40: "crop", 50: "built", 60: "bare",
    70: "snow", 80: "water", 90: "wetland", 95: "mangrove", 100: "moss",
}

_PRESETS = {"paper": PAPER_FRICTION, "worldcover": WORLDCOVER_FRICTION}


def _check_table(table: Mapping, source: str) -> FrictionTable:
    out: FrictionTable = {}
    for key, mu in table.items():
        try:
            code = int(key)
        except (TypeError, ValueError):
            raise FrictionError(f"{source}: class code {key!r} is not an integer") from None
        if mu is None or (isinstance(mu, str) and mu.strip().lower() == "impassable"):
            out[code] = None
            continue
        if isinstance(mu, bool) or not isinstance(mu, (int, float)):
            raise FrictionError(f"{source}: friction of class {code} must be a number or 'impassable', got {mu!r}")
        if not math.isfinite(mu) or not 0.0 <= mu <= 10.0:
            raise FrictionError(f"{source}: friction of class {code} must be in [0, 10], got {mu}")
        out[code] = float(mu)
    if not any(v is not None for v in out.values()):
        raise FrictionError(f"{source}: no passable class in the friction table")
    return out


def load_friction(friction: Union[str, Path, Mapping, None] = "paper") -> FrictionTable:
    """Return a checked friction table from a preset name, a mapping or a file path.

    Raises
    ------
    FrictionError
        Unknown preset, unreadable file, or a value that is not a coefficient.
    """
    if friction is None:
        friction = "paper"
    if isinstance(friction, Mapping):
        return _check_table(friction, "friction table")
    text = str(friction)
    if text in _PRESETS:
        return dict(_PRESETS[text])
    path = Path(text)
    if path.suffix.lower() not in (".json", ".toml"):
        raise FrictionError(
            f"friction must be one of {sorted(_PRESETS)} or a .json/.toml file, got {text!r}")
    try:
        raw = read_bounded(path, "friction table", FrictionError)
    except OSError as exc:
        raise FrictionError(f"{path}: cannot read friction table ({exc.strerror})") from None
    try:
        data = parse_json(raw) if path.suffix.lower() == ".json" else parse_toml(raw.decode())
    except (ValueError, UnicodeDecodeError) as exc:
        raise FrictionError(f"{path}: not a valid {path.suffix[1:].upper()} friction table ({exc})") from None
    if isinstance(data, dict) and "friction" in data and isinstance(data["friction"], dict):
        data = data["friction"]
    if not isinstance(data, dict):
        raise FrictionError(f"{path}: expected a mapping of class code to friction")
    return _check_table(data, str(path))
