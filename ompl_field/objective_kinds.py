"""The objectives, one record each: what a piece costs, its unit, its heuristic, its OMPL class.

The paper compares four objectives (Fig. 9, Table 4) and we add one; every component
reads them from :data:`OBJECTIVE_KINDS`: the physics (per-piece cost, heuristic
parameters), the OMPL objectives (unit, symmetry) and :func:`ompl_field.make_setup`
(the OMPL class). Pure data: imports nothing of the package.

Examples
--------
>>> objective_kind("planar").unit
'm'
>>> [k.name for k in OBJECTIVE_KINDS.values() if k.unit == "J"]
['energy', 'energy-no-landcover', 'energy-no-terrain']
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Optional

__all__ = ["ObjectiveKind", "OBJECTIVE_KINDS", "OBJECTIVES", "ENERGY_KINDS", "objective_kind"]


@dataclass(frozen=True)
class ObjectiveKind:
    """One objective.

    The energy model of a piece of horizontal length ``d`` and rise ``dz`` is
    ``V_theta m g max(0, mu d + dz)`` (``terrain``) or ``m g mu d`` (not ``terrain``), with
    ``mu`` the end cells' mean friction (``friction="cells"``) or one coefficient for
    every passable class (``"uniform"``, :attr:`ompl_field.Physics.uniform_mu`).
    """

    name: str
    #: ``"J"`` (energies) or ``"m"`` (distances).
    unit: Literal["J", "m"]
    #: What a piece costs: ``"energy"`` (the energy model below), ``"planar"`` (``d``) or
    #: ``"surface"`` (``hypot(d, dz)``).
    move_cost: Literal["energy", "planar", "surface"]
    #: The friction the energy model uses.
    friction: Literal["cells", "uniform"]
    #: Whether the energy model has the climbing term and the cross-slope factor.
    terrain: bool
    #: Heuristic ``max(0, h_a * D + h_b * (z_goal - z))``: ``h_a = m g mu`` with ``mu`` the
    #: field's least coefficient (``"min"``) or the uniform one, or ``h_a = 1`` (None, a
    #: distance) ...
    heuristic_mu: Optional[Literal["min", "uniform"]]
    #: ... and ``h_b = m g`` when True, else 0.
    heuristic_climb: bool
    #: Whether a straight motion costs the same both ways (never on the Dubins space).
    symmetric: bool
    #: The class in :mod:`ompl_field.objectives` that is this objective in OMPL.
    ompl_class: str
    description: str


OBJECTIVE_KINDS: dict[str, ObjectiveKind] = {k.name: k for k in (
    ObjectiveKind("energy", "J", "energy", "cells", True, "min", True, False, "EnergyObjective",
                  "energy with landcover friction and terrain (Fig. 9c, Table 4c)"),
    ObjectiveKind("energy-no-landcover", "J", "energy", "uniform", True, "uniform", True, False,
                  "EnergyNoLandcoverObjective", "energy with one friction coefficient for every class "
                  "(Fig. 10b, Table 4b)"),
    # not symmetric either: a piece vertex on a cell boundary may fall in different cells each way
    ObjectiveKind("energy-no-terrain", "J", "energy", "cells", False, "min", False, False,
                  "EnergyNoTerrainObjective", "friction work on the plane, m g mu d: no climbing term, "
                  "no cross-slope factor (Fig. 9b)"),
    ObjectiveKind("planar", "m", "planar", "cells", True, None, False, True, "PlanarDistanceObjective",
                  "planar length (traditional A*, eq. 1-3, Fig. 9a)"),
    ObjectiveKind("surface", "m", "surface", "cells", True, None, False, True, "SurfaceDistanceObjective",
                  "3-D length over the DEM surface (Fig. 10a, Table 4a)"),
)}

#: Names of the objectives (units J, J, J, m, m).
OBJECTIVES = tuple(OBJECTIVE_KINDS)
#: Names of the objectives measured in joules.
ENERGY_KINDS = tuple(n for n, k in OBJECTIVE_KINDS.items() if k.unit == "J")


def objective_kind(name: str) -> ObjectiveKind:
    """The record of objective ``name``; ValueError naming the valid choices otherwise."""
    try:
        return OBJECTIVE_KINDS[name]
    except (KeyError, TypeError):
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {name!r}") from None
