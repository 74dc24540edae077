"""A campaign's start/goal pairs: points files, the pairs of a problem table counted
before they are made, and the bound on the tasks a campaign expands to."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np


__all__ = ["MAX_TASKS", "SIMPLE_NAME", "problem_pairs", "read_points", "check_task_count", "first_repeat", "task_seed"]

#: Names of fields, problems and points: letters, digits, '_', '-' and '.'.
SIMPLE_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")

#: Most tasks (problems x time limits x planners x runs) a campaign expands to.
MAX_TASKS = 100_000


def task_seed(base_seed: int, key: str) -> int:
    """OMPL's seed for the task ``key``: 1 .. 2**32 - 1, from SHA-256 of base seed and key."""
    h = int.from_bytes(hashlib.sha256(f"{int(base_seed)}|{key}".encode()).digest()[:4], "big")
    return h or 1


def problem_pairs(where: Any, keys: tuple, p: dict, base: Path, seed: int, pname: str,
                  number: Callable[..., Any]) -> tuple[int, Callable[[], list], Any]:
    """The number of start/goal pairs of one problem table, a function making them,
    ``[(pair name, start, goal, (start key, goal key))]``, and the CRS its points file
    names (None: none named): the count is known before any pair is made (``pairs =
    "all"`` on n points is n * (n - 1) of them). ``where`` makes
    the config's errors (``where.error(keys, message)``), ``number`` checks a number as the
    config's other keys are checked."""
    if "points" in p:
        for k in ("start", "goal"):
            if k in p:
                raise where.error(keys + (k,), "give either start and goal, or points (with pairs)")
        pts_path = base / str(p["points"])
        pts, file_crs = read_points(where, keys + ("points",), pts_path)
        if len(pts) < 2:
            raise where.error(keys + ("points",), f"{pts_path} must list at least two points, has {len(pts)}")
        m = len(pts) - 1
        total = len(pts) * m  # the ordered pairs, as itertools.permutations(range(len(pts)), 2)
        n = p.get("pairs", "all")
        if n != "all":
            number(where, keys + ("pairs",), n, f'"all" or a positive integer up to {total}', True, True)
            if n > total:
                raise where.error(keys + ("pairs",), f"asks for {n} pairs but {len(pts)} points make {total}")

        def make() -> list:
            if n == "all":
                idx: Any = range(total)
            else:
                rng = np.random.default_rng(task_seed(seed, f"pairs/{pname}"))
                idx = sorted(rng.choice(total, size=n, replace=False))
            out = []
            for i in idx:  # the i-th ordered pair (a, b), a != b, in the order of permutations
                a, r = divmod(int(i), m)
                b = r + (r >= a)
                out.append((f"{pname}:{pts[a][0]}-{pts[b][0]}", pts[a][1], pts[b][1],
                            (keys + ("points",), keys + ("points",))))
            return out

        return (total if n == "all" else int(n)), make, file_crs
    if "pairs" in p:
        raise where.error(keys + ("pairs",), "applies with points = <file>")
    for k in ("start", "goal"):
        if k not in p:
            raise where.error(keys, f"needs '{k}' (X, Y in map units, or a demo point name), or points = <file>")
    return 1, (lambda: [(pname, p["start"], p["goal"], ("start", "goal"))]), None


def check_task_count(where: Any, n_problems: int, tl: list, planners: list, runs: int) -> None:
    """Refuse a campaign of more than :data:`MAX_TASKS` tasks, naming the count, its factors
    and the planning time they would take at the time limits."""
    n = n_problems * len(tl) * len(planners) * runs
    if n > MAX_TASKS:
        hours = n_problems * sum(float(t) for t in tl) * len(planners) * runs / 3600
        raise where.error(("problems",), f"the campaign expands to {n} tasks ({n_problems} problems x {len(tl)} "
                                         f"time limits x {len(planners)} planners x {runs} runs, up to "
                                         f"{hours:.3g} h of planning at the time limits); a campaign takes at "
                                         f"most {MAX_TASKS} tasks")


def read_points(where: Any, keys: tuple, path: Path) -> tuple[list, Any]:
    """The points of a points file, ``[(name, (x, y))]``, and the CRS it names, as the
    command line reads a tour's targets (:func:`ompl_field.points_files.read_points_crs`:
    a CSV ``name,x,y``, its header optional here, or GeoJSON points, RFC 7946 lon/lat unless
    a ``crs`` member names another; a CSV has no CRS of its own: None); each name a simple
    one (it names the campaign's problems)."""
    from ...errors import FieldError
    from ...points_files import read_points_crs

    try:
        points, crs = read_points_crs(path, header=False, what="point")
    except FieldError as exc:
        raise where.error(keys, str(exc)) from None
    bad = next((n for n in points if not SIMPLE_NAME.match(str(n))), None)
    if bad is not None:
        raise where.error(keys, f"{path}: point name {bad!r} may use letters, digits, '_', '-' and '.' only")
    return [(str(n), (float(xy[0]), float(xy[1]))) for n, xy in points.items()], crs


def first_repeat(names: Any) -> Optional[str]:
    """The first name that repeats an earlier one (one pass, a set), or None."""
    seen: set = set()
    for n in names:
        if n in seen:
            return n
        seen.add(n)
    return None
