"""Compile the planning kernels ahead of their first use.

numba compiles each kernel on its first call after an install or upgrade and keeps the
machine code in its on-disk cache (beside the package's modules, in ``__pycache__``).
:func:`compile_kernels` makes those first calls now: it plans the demo's own queries (the
A -> B routes of every paper configuration and EnergyAStar refined, the tours of both
vehicles, the 6 m turning window, a sampling planner's route, cost surfaces from A within a
budget) in a few worker processes, so the compilations run on several cores at once and
the next command loads the kernels from the cache. ``ompl-field compile`` runs it; README's setup command calls it.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Callable, Optional

__all__ = ["PARTS", "warm", "compile_kernels"]


def _routes() -> None:
    from . import datasets
    from .planner import PAPER_BASELINES, PLAN_REFINE_TIME, plan_configs

    field = datasets.demo_field(90.0)
    pts = datasets.demo_points(field)
    refined = PAPER_BASELINES["energy-astar"].replace(refine=True, refine_time=PLAN_REFINE_TIME)
    plan_configs(field, "medium", pts["A"], pts["B"],
                 ["traditional-astar", "paper-astar-no-landcover", "paper-astar", ("energy-astar+refine", refined)])


def _tours() -> None:
    from . import datasets
    from .tours import plan_tour

    field = datasets.demo_field(90.0)
    pts = datasets.demo_points(field)
    for vname in ("medium", "large"):
        plan_tour(field, vname, targets=pts, start="C", end="E", solver="auto", seed=0)


def _turning() -> None:
    from . import datasets
    from .planner import plan_configs

    fine, fpts = datasets.demo_turning_window(6.0)
    for vname in ("medium", "large"):
        plan_configs(fine, vname, fpts["S"], fpts["T"], ["energy-astar"])


def _sampler() -> None:
    import ompl.geometric as og

    from . import datasets
    from .problem import make_setup

    field = datasets.demo_field(90.0)
    pts = datasets.demo_points(field)
    ss = make_setup(field, "medium", pts["A"], pts["B"], objective="energy")
    ss.setPlanner(og.RRTstar(ss.getSpaceInformation()))
    ss.solve(0.2)
    # the one-motion and one-point calls every sampler makes (RRT* may not weigh a bound)
    from .problem import problem_of, release_setup

    ph = problem_of(ss.getSpaceInformation()).physics
    (x0, y0), (x1, y1) = pts["A"], pts["B"]
    ph.segment(x0, y0, x1, y1)
    ph.rise(x0, y0, x1, y1)
    release_setup(ss)


def _reach() -> None:
    from . import datasets
    from .surface import cost_surface

    field = datasets.demo_field(90.0)
    pts = datasets.demo_points(field)
    for to in (False, True):  # the sweeps over (cell, heading) both ways, and over cells
        for turning in (True, False):
            cost_surface(field, "medium", [pts["A"]], to=to, turning=turning, budget=2e7, keep_routes=False)


#: The parts of the warm-up, each the demo's calls of one kind; run in this order (the
#: longest first, so that the others fill the second core).
PARTS: dict[str, Callable[[], None]] = {"routes": _routes, "tours": _tours, "turning": _turning,
                                         "sampler": _sampler, "reach": _reach}


def warm(part: str) -> float:
    """Run one part of the warm-up in this process; returns the seconds numba spent
    compiling during it (0 when every kernel came from the cache)."""
    import ompl.util as ou

    from .compiling import compile_clock

    ou.setLogLevel(ou.LogLevel.LOG_ERROR)
    with compile_clock() as clock:
        PARTS[part]()
    return clock.seconds


def compile_kernels(jobs: Optional[int] = None,
                    progress: Optional[Callable[[str, float], None]] = None) -> dict[str, float]:
    """Compile every kernel the commands use into numba's cache, in ``jobs`` processes
    (default: the usable cores, at most one per part). Returns each part's compile
    seconds; ``progress(part, seconds)`` is called as each one ends. The workers are
    fresh interpreters (``python -m ompl_field.warmup PART``), as a later command's,
    registered as the command's children: an interrupt kills them with it."""
    n = jobs if jobs is not None else len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
    n = max(1, min(int(n), len(PARTS)))
    out: dict[str, float] = {}
    if n == 1:
        for part in PARTS:
            out[part] = warm(part)
            if progress is not None:
                progress(part, out[part])
        return out
    with ThreadPoolExecutor(max_workers=n) as pool:  # each thread waits on its worker process
        futures = {part: pool.submit(_warm_in_worker, part) for part in PARTS}
        for part, fut in futures.items():
            out[part] = fut.result()
            if progress is not None:
                progress(part, out[part])
    return out


def _warm_in_worker(part: str) -> float:
    import subprocess
    import sys

    from .outputs import registered_child

    with registered_child([sys.executable, "-m", "ompl_field.warmup", part], stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True) as proc:
        stdout, stderr = proc.communicate()
    if proc.returncode != 0:
        last = next((ln for ln in reversed(stderr.splitlines()) if ln.strip()), f"exit {proc.returncode}")
        raise RuntimeError(f"compiling the kernels of the warm-up's {part!r} part failed: {last}")
    return float(stdout.split()[-1])


def _main(argv: list[str]) -> None:
    """``python -m ompl_field.warmup PART``: run the part, print its compile seconds, and
    leave at once (nanobind would report the OMPL objects the planners' caches hold)."""
    import sys

    seconds = warm(argv[0])
    print(seconds, flush=True)
    sys.stderr.flush()
    os._exit(0)


if __name__ == "__main__":
    import sys

    _main(sys.argv[1:])
