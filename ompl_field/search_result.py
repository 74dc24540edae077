"""What a search returns (:class:`SearchResult`), and the one way to say it was stopped."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

__all__ = ["SearchResult", "timed_out", "unreached", "Cell", "Outcome"]

#: A grid cell, (row, col).
Cell = tuple[int, int]
#: What one search gives the strategy above it: ``(status, costs, paths, expansions)``.
Outcome = tuple[str, np.ndarray, list, int]


@dataclass
class SearchResult:
    """Outcome of one search. ``costs[i]`` is ``inf`` where goal i was not reached."""

    status: str                       # "done" | "exhausted" | "timeout"
    costs: np.ndarray
    paths: list                       # per goal: (rows, cols, headings) arrays or None
    expansions: int
    seconds: float
    extra: dict[str, Any] = field(default_factory=dict)


def unreached(n_goals: int) -> tuple[np.ndarray, list]:
    """The costs and paths of ``n_goals`` goals none reached: ``inf`` and None each."""
    return np.full(n_goals, np.inf), [None] * n_goals


def timed_out(n_goals: int, seconds: float, expansions: int = 0,
              extra: Optional[dict[str, Any]] = None) -> SearchResult:
    """The result of a search stopped by its termination condition: status ``"timeout"``,
    no cost and no path for any of its ``n_goals`` goals."""
    costs, paths = unreached(n_goals)
    return SearchResult("timeout", costs, paths, int(expansions), float(seconds), dict(extra or {}))
