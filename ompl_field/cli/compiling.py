"""``ompl-field compile``: compile the planning kernels into numba's cache now, on every
core, so that the first ``demo``, ``plan``, ``tour`` or ``bench`` after an install starts
at once (README's setup command runs it)."""

from __future__ import annotations

import argparse
import sys
import time

from ._common import EXIT_OK, check_positive

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("compile", help="compile the planning kernels for this machine now (once after an install "
                                       "or upgrade; otherwise the first command compiles them)")
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes compiling at once (default: the usable cores, at most one per "
                        "part of the warm-up)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..warmup import PARTS, compile_kernels

    if args.jobs is not None:
        check_positive(args.jobs, "--jobs", "processes")
    t0 = time.perf_counter()
    print(f"ompl-field compile: compiling the planning kernels for this machine ({', '.join(PARTS)}), "
          f"one to two minutes on 2 cores...", file=sys.stderr, flush=True)

    def done(part: str, seconds: float) -> None:
        what = f"{seconds:.1f} s of compilation" if seconds > 0 else "all cached"
        print(f"  {part}: {what}", file=sys.stderr, flush=True)

    compile_kernels(args.jobs, done)
    print(f"ompl-field compile: the kernels are in numba's cache ({time.perf_counter() - t0:.1f} s)",
          file=sys.stderr)
    return EXIT_OK
