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
``"nlcd"``
    USGS NLCD 2019 (CONUS) class codes, mapped onto Table 1 by analogy (our choice):
    21 developed open space 0.5 (mostly lawn, as grass), 22-24 developed low / medium /
    high intensity 0.1 (paved, as road), 31 barren land 0.8 (as stone), 41-43 deciduous /
    evergreen / mixed forest 0.9, 51 dwarf scrub and 52 shrub/scrub 0.9 (as bush), 71
    grassland/herbaceous, 72 sedge/herbaceous, 73 lichens, 74 moss and 81 pasture/hay 0.5
    (as grass), 82 cultivated crops 0.4 (as soil); 11 open water, 12 perennial ice/snow,
    90 woody wetlands and 95 emergent herbaceous wetlands impassable.

User tables are JSON or TOML files mapping codes to a number or to ``null`` /
``"impassable"``, e.g. TOML ``1 = 0.1`` / ``6 = "impassable"`` (optionally under a
``[friction]`` table), or to a table with ``mu`` and a ``name`` for maps and messages,
e.g. TOML ``11 = {mu = "impassable", name = "open water"}``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Optional, Union

from .errors import FrictionError
from .inputs import parse_json, parse_toml, read_bounded

__all__ = ["PAPER_CLASSES", "PAPER_FRICTION", "WORLDCOVER_FRICTION", "WORLDCOVER_CLASSES", "NLCD_FRICTION",
           "NLCD_CLASSES", "FrictionTable", "NamedFriction", "load_friction", "PRESETS"]

FrictionTable = dict[int, Optional[float]]


class NamedFriction(dict[int, Optional[float]]):
    """A friction table (code -> mu, None = impassable) that also carries its classes'
    names (``names``: code -> name), as a preset or a table file gives them;
    :class:`ompl_field.FieldModel` takes the names from it when it is given none."""

    def __init__(self, table: Mapping[int, Optional[float]], names: Optional[Mapping[int, str]] = None) -> None:
        super().__init__(table)
        self.names: dict[int, str] = dict(names or {})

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

NLCD_FRICTION: FrictionTable = {
    11: None, 12: None, 21: 0.5, 22: 0.1, 23: 0.1, 24: 0.1, 31: 0.8, 41: 0.9, 42: 0.9, 43: 0.9,
    51: 0.9, 52: 0.9, 71: 0.5, 72: 0.5, 73: 0.5, 74: 0.5, 81: 0.5, 82: 0.4, 90: None, 95: None,
}

NLCD_CLASSES: dict[int, str] = {
    11: "open water", 12: "ice/snow", 21: "developed open", 22: "developed low", 23: "developed medium",
    24: "developed high", 31: "barren", 41: "deciduous forest", 42: "evergreen forest", 43: "mixed forest",
    51: "dwarf scrub", 52: "shrub/scrub", 71: "grassland", 72: "sedge", 73: "lichens", 74: "moss",
    81: "pasture/hay", 82: "crops", 90: "woody wetland", 95: "herbaceous wetland",
}

#: The preset tables by name, with their classes' names.
PRESETS: dict[str, tuple[FrictionTable, dict[int, str]]] = {
    "paper": (PAPER_FRICTION, PAPER_CLASSES), "worldcover": (WORLDCOVER_FRICTION, WORLDCOVER_CLASSES),
    "nlcd": (NLCD_FRICTION, NLCD_CLASSES)}


def _check_table(table: Mapping, source: str) -> NamedFriction:
    out: FrictionTable = {}
    names: dict[int, str] = {}
    for key, mu in table.items():
        try:
            code = int(key)
        except (TypeError, ValueError):
            raise FrictionError(f"{source}: class code {key!r} is not an integer") from None
        if isinstance(mu, Mapping):  # {mu = ..., name = "..."}
            unknown = sorted(set(map(str, mu)) - {"mu", "name"})
            if unknown or "mu" not in mu:
                raise FrictionError(f"{source}: class {code} must be a number, 'impassable' or a table with 'mu' "
                                    f"and optionally 'name'" + (f" (unknown key {unknown[0]!r})" if unknown else ""))
            name = mu.get("name")
            if name is not None:
                if not isinstance(name, str) or not name.strip():
                    raise FrictionError(f"{source}: the name of class {code} must be a non-empty string, "
                                        f"got {name!r}")
                names[code] = name.strip()
            mu = mu["mu"]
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
    return NamedFriction(out, names)


def load_friction(friction: Union[str, Path, Mapping, None] = "paper") -> NamedFriction:
    """Return a checked friction table from a preset name, a mapping or a file path, with
    the names of its classes (a preset's, or those the table gives: ``names``).

    Raises
    ------
    FrictionError
        Unknown preset, unreadable file, or a value that is not a coefficient.
    """
    if friction is None:
        friction = "paper"
    if isinstance(friction, NamedFriction):
        return NamedFriction(_check_table(friction, "friction table"), friction.names)
    if isinstance(friction, Mapping):
        return _check_table(friction, "friction table")
    text = str(friction)
    if text in PRESETS:
        table, names = PRESETS[text]
        return NamedFriction(table, names)
    path = Path(text)
    if path.suffix.lower() not in (".json", ".toml"):
        raise FrictionError(
            f"friction must be one of {sorted(PRESETS)} or a .json/.toml file, got {text!r}")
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
