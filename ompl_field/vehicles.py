"""Vehicle profiles: slope limits (Table 2), turning rings (Table 3, eq. 10-13), mass.

A vehicle's rings decide which lattice turns it may make: the turning rule
(docs/architecture.md, "The turning model") and the headings 0..7 = E, NE, N, NW, W, SW, S, SE are defined in
:mod:`ompl_field.lattice` (``path_rings`` and ``turn_allowed`` are importable from here
too).

Masses are not in the paper: each medium vehicle defaults to 2,200 kg and each large
vehicle to 15,000 kg (a documented assumption; override with ``mass_kg``). Mass and g
scale every energy by the same factor, so they never change an optimal route.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Optional, Union

import numpy as np

from .errors import VehicleError
from .inputs import parse_json, parse_toml, read_bounded
from .move_sets import PAPER_MOVES, check_moves
from .lattice import allowed_turn_table, move_turn_table, path_rings, turn_allowed

__all__ = ["Vehicle", "vehicle", "VEHICLES", "turn_allowed", "path_rings", "rings_from_production",
           "load_vehicle"]

G = 9.80665


def rings_from_production(r1: float, L: float, b: float, n: float, d: float,
                          x: float = 0.0, y: float = 0.0) -> tuple[float, float]:
    """Vehicle ring radii with safety distances from production parameters (eq. 10-13).

    Parameters: minimum turning radius ``r1``, axle distance ``L``, vehicle width ``b``,
    front wheel distance ``n``, front overhang ``d``, outer and inner safety distances
    ``x`` and ``y`` (all metres). Returns ``(r_v, R_v)``.
    """
    for name, val in (("r1", r1), ("L", L), ("b", b), ("n", n), ("d", d), ("x", x), ("y", y)):
        if not math.isfinite(val) or val < 0:
            raise VehicleError(f"{name} must be a finite non-negative length in metres, got {val}")
    if r1 <= L:
        raise VehicleError(f"r1 (minimum turning radius) must exceed L (axle distance), got r1={r1}, L={L}")
    r = math.sqrt(r1 ** 2 - L ** 2) - (b + n) / 2.0  # eq. 10
    R = math.sqrt((L + d) ** 2 + (r + b) ** 2)  # eq. 12
    return r - y, R + x  # eq. 11, 13


@dataclass(frozen=True)
class Vehicle:
    """A ground vehicle: slope limits in degrees, ring radii in metres, mass in kg."""

    name: str
    max_ascent_deg: float
    max_descent_deg: float
    max_cross_slope_deg: float
    inner_ring_m: float
    outer_ring_m: float
    min_turning_radius_m: float
    mass_kg: float
    members: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        for pname in ("max_ascent_deg", "max_descent_deg", "max_cross_slope_deg"):
            v = getattr(self, pname)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0.0 < v < 90.0):
                raise VehicleError(f"{pname} must be in (0, 90), got {v}")
        for pname in ("inner_ring_m", "outer_ring_m", "min_turning_radius_m"):
            v = getattr(self, pname)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise VehicleError(f"{pname} must be a non-negative length in metres, got {v}")
        if self.outer_ring_m < self.inner_ring_m:
            raise VehicleError(
                f"outer_ring_m ({self.outer_ring_m}) must not be smaller than inner_ring_m ({self.inner_ring_m})")
        if not (isinstance(self.mass_kg, (int, float)) and math.isfinite(self.mass_kg) and self.mass_kg > 0):
            raise VehicleError(f"mass_kg must be a positive number, got {self.mass_kg}")

    @property
    def weight_n(self) -> float:
        """m * g in newtons."""
        return self.mass_kg * G

    def with_mass(self, mass_kg: float) -> "Vehicle":
        return replace(self, mass_kg=mass_kg)

    def allowed_turns(self, cell_size: float, path_width: float = 6.0, moves: int = 8) -> np.ndarray:
        """Boolean table ``[arrival heading, next heading]`` of allowed lattice turns for
        this vehicle's rings: 8x8 (:func:`ompl_field.lattice.allowed_turn_table`; headings
        0..7 = E, NE, N, NW, W, SW, S, SE) by default, ``moves`` x ``moves`` for the
        16- and 32-move sets (:func:`ompl_field.lattice.move_turn_table`, headings the
        indices of :func:`ompl_field.lattice.move_set`; on the 8 paper headings it is the
        8x8 table).

        >>> table = vehicle("large").allowed_turns(cell_size=6.0, path_width=6.0)
        >>> bool(table[0, 2]), bool(table[0, 1])  # E then N (90 deg, short radius); E then NE
        (False, True)
        >>> t16 = vehicle("large").allowed_turns(cell_size=6.0, path_width=6.0, moves=16)
        >>> t16.shape, bool(t16[0, 4]), bool(t16[0, 1])  # E then N; E then ENE (26.6 deg)
        ((16, 16), False, True)
        """
        if not (math.isfinite(cell_size) and cell_size > 0):
            raise VehicleError(f"cell_size must be positive, got {cell_size}")
        if not (math.isfinite(path_width) and path_width > 0):
            raise VehicleError(f"path_width must be positive, got {path_width}")
        check_moves(moves, VehicleError)
        if moves == PAPER_MOVES:
            return allowed_turn_table(self.inner_ring_m, self.outer_ring_m, cell_size, path_width)
        return move_turn_table(self.inner_ring_m, self.outer_ring_m, cell_size, path_width, int(moves))

    def as_dict(self) -> dict:
        return {
            "name": self.name, "max_ascent_deg": self.max_ascent_deg,
            "max_descent_deg": self.max_descent_deg, "max_cross_slope_deg": self.max_cross_slope_deg,
            "inner_ring_m": self.inner_ring_m, "outer_ring_m": self.outer_ring_m,
            "min_turning_radius_m": self.min_turning_radius_m, "mass_kg": self.mass_kg,
            "members": list(self.members),
        }


# Table 2 (slope limits per class) and Table 3 (rings per vehicle).
_CLASS_LIMITS = {"medium": (45.0, 50.0, 2200.0), "large": (25.0, 30.0, 15000.0)}
_CROSS = 30.0
_TABLE3 = {
    # name: (class, min turning radius, inner ring, outer ring)
    "baic-warrior": ("medium", 5.280, 2.793, 4.881),
    "range-rover": ("medium", 5.280, 2.443, 5.138),
    "rover-evoque": ("medium", 4.760, 2.146, 4.604),
    "antiriot-water-tank-truck": ("large", 6.026, 2.415, 6.300),
    "fire-sprinkler": ("large", 5.663, 2.121, 6.101),
    "foam-fire-truck": ("large", 6.952, 3.415, 6.908),
}


def _build_presets() -> dict[str, Vehicle]:
    out: dict[str, Vehicle] = {}
    for name, (cls, rmin, rin, rout) in _TABLE3.items():
        asc, desc, mass = _CLASS_LIMITS[cls]
        out[name] = Vehicle(name, asc, desc, _CROSS, rin, rout, rmin, mass)
    for cls, (asc, desc, mass) in _CLASS_LIMITS.items():
        members = tuple(n for n, v in _TABLE3.items() if v[0] == cls)
        out[cls] = Vehicle(
            cls, asc, desc, _CROSS,
            inner_ring_m=max(out[m].inner_ring_m for m in members),
            outer_ring_m=max(out[m].outer_ring_m for m in members),
            min_turning_radius_m=max(out[m].min_turning_radius_m for m in members),
            mass_kg=mass, members=members)
    return out


#: Every preset by name: the two classes first, then the six vehicles of Table 3.
VEHICLES: dict[str, Vehicle] = {n: _build_presets()[n] for n in ("medium", "large", *_TABLE3)}


def vehicle(name: Union[str, Vehicle], mass_kg: Optional[float] = None) -> Vehicle:
    """A preset vehicle by name (``medium``, ``large`` or one of Table 3), or a profile file.

    ``name``: a key of :data:`VEHICLES`, a ``.json``/``.toml`` profile
    (:func:`load_vehicle`) or a :class:`Vehicle` (returned as it is); ``mass_kg``
    overrides the mass (kg), which scales every energy and never changes a route.
    VehicleError names the presets for an unknown name.

    >>> import ompl_field as of
    >>> large = of.vehicle("large")
    >>> large.max_ascent_deg, large.max_descent_deg, large.mass_kg   # Table 2; kg assumed
    (25.0, 30.0, 15000.0)
    >>> large.members
    ('antiriot-water-tank-truck', 'fire-sprinkler', 'foam-fire-truck')
    >>> of.vehicle("large", mass_kg=20000.0).weight_n                 # m g, newtons
    196133.0
    """
    if isinstance(name, Vehicle):
        v = name
    elif name in VEHICLES:
        v = VEHICLES[name]
    elif str(name).lower().endswith((".json", ".toml")):
        v = load_vehicle(name)
    else:
        what = "empty vehicle name" if not str(name).strip() else f"unknown vehicle {name!r}"
        raise VehicleError(f"{what}; choose one of {', '.join(VEHICLES)} or a .json/.toml file")
    return v.with_mass(mass_kg) if mass_kg is not None else v


def load_vehicle(path: Union[str, Path]) -> Vehicle:
    """Read a user profile (JSON or TOML) with the fields of :class:`Vehicle`.

    Instead of ``inner_ring_m`` / ``outer_ring_m`` a profile may give production
    parameters ``r1, L, b, n, d`` (and safety distances ``x, y``), turned into rings by
    eq. 10-13; ``min_turning_radius_m`` then defaults to ``r1``.
    """
    p = Path(path)
    try:
        raw = read_bounded(p, "vehicle profile", VehicleError)
    except OSError as exc:
        raise VehicleError(f"{p}: cannot read vehicle profile ({exc.strerror})") from None
    try:
        data = parse_json(raw) if p.suffix.lower() == ".json" else parse_toml(raw.decode())
    except (ValueError, UnicodeDecodeError) as exc:
        raise VehicleError(f"{p}: not a valid vehicle profile ({exc})") from None
    if not isinstance(data, dict):
        raise VehicleError(f"{p}: expected a mapping of vehicle fields")
    data = dict(data)
    prod = {k: data.pop(k) for k in ("r1", "L", "b", "n", "d", "x", "y") if k in data}
    if prod:
        missing = [k for k in ("r1", "L", "b", "n", "d") if k not in prod]
        if missing:
            raise VehicleError(f"{p}: production parameters need {', '.join(missing)}")
        try:
            rin, rout = rings_from_production(**{k: float(v) for k, v in prod.items()})
        except (TypeError, ValueError) as exc:
            if isinstance(exc, VehicleError):
                raise VehicleError(f"{p}: {exc}") from None
            raise VehicleError(f"{p}: production parameters must be numbers") from None
        data.setdefault("inner_ring_m", rin)
        data.setdefault("outer_ring_m", rout)
        data.setdefault("min_turning_radius_m", float(prod["r1"]))
    data.setdefault("name", p.stem)
    data.setdefault("max_cross_slope_deg", _CROSS)
    data["members"] = tuple(data.get("members", ()))
    known = set(Vehicle.__dataclass_fields__)
    unknown = sorted(set(data) - known)
    if unknown:
        raise VehicleError(f"{p}: unknown vehicle field(s) {', '.join(unknown)}")
    missing = sorted(k for k in known - {"members"} if k not in data)
    if missing:
        raise VehicleError(f"{p}: missing vehicle field(s) {', '.join(missing)}")
    try:
        return Vehicle(**data)
    except VehicleError as exc:
        raise VehicleError(f"{p}: {exc}") from None
