"""The turning rule (docs/architecture.md, "The turning model") for lattice turns and for arbitrary polylines.

Defined in :mod:`ompl_field.lattice` with the other lattice conventions; importable from
here as ``ompl_field.validators.turning.TurnRule`` and ``heading_index``."""

from __future__ import annotations

from ompl_field.lattice import TurnRule, heading_index

__all__ = ["TurnRule", "heading_index"]
