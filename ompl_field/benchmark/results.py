"""The results of a study: per-run records, progress traces, the files written, and the
summary and table made from them."""

from __future__ import annotations

import math
from dataclasses import dataclass, field as dc_field
from typing import Optional

import numpy as np

from .plots import BenchPlots

__all__ = ["BenchResult"]


@dataclass
class BenchResult(BenchPlots):
    """Per-run records, the progress traces and the files of one study."""

    runs: list                      # one dict per run (see score_solution)
    progress: dict                  # planner -> [[(t, best cost J), ...] per run]
    logs: list
    db: Optional[str]
    config: dict
    planners: list = dc_field(default_factory=list)

    def summary(self) -> list:
        """One row per planner: solved %, mean time, best and median energy of the exact
        solutions, the best energy among violation-free ones, and violation counts."""
        rows = []
        for name in self.planners:
            rs = [r for r in self.runs if r["planner"] == name]
            ok = [r for r in rs if r["exact"]]
            clean = [r for r in ok if r["violations"] == 0]
            energies = [r["energy_j"] for r in ok]
            best = min(ok, key=lambda r: r["energy_j"]) if ok else None
            rows.append({
                "planner": name, "objective": rs[0]["objective"] if rs else "", "runs": len(rs),
                "solved_pct": 100.0 * len(ok) / len(rs) if rs else 0.0,
                "time_s": float(np.mean([r["time_s"] for r in rs])) if rs else math.nan,
                "best_energy_j": best["energy_j"] if best else math.nan,
                "median_energy_j": float(np.median(energies)) if energies else math.nan,
                "best_valid_energy_j": min((r["energy_j"] for r in clean), default=math.nan),
                "length_m": best["length_m"] if best else math.nan,
                "slope_violations": int(sum(r["slope_violations"] for r in ok)),
                "turn_violations": int(sum(r["turn_violations"] for r in ok)),
                "invalid_motions": int(sum(r["invalid_motions"] for r in ok)),
                "invalid_states": int(sum(r["invalid_states"] for r in ok)),
                "valid_solutions": len(clean),
            })
        return rows

    def table(self) -> str:
        rows = self.summary()
        pw = max([26] + [len(r["planner"]) for r in rows])  # configuration names may be long: the columns stay aligned
        ow = max([20] + [len(r["objective"]) for r in rows])
        head = (f"{'planner':<{pw}} {'objective':<{ow}} {'solved':>7} {'time s':>8} {'best MJ':>9} "
                f"{'median MJ':>10} {'valid MJ':>9} {'length m':>9} {'slope':>6} {'turn':>5} {'motion':>6}")
        lines = [head, "-" * len(head)]

        def mj(v: float) -> str:
            return f"{v / 1e6:.2f}" if np.isfinite(v) else "-"

        for r in rows:
            lines.append(
                f"{r['planner']:<{pw}} {r['objective']:<{ow}} {r['solved_pct']:>6.0f}% {r['time_s']:>8.3f} "
                f"{mj(r['best_energy_j']):>9} {mj(r['median_energy_j']):>10} {mj(r['best_valid_energy_j']):>9} "
                f"{r['length_m']:>9.0f} {r['slope_violations']:>6} {r['turn_violations']:>5} "
                f"{r['invalid_motions']:>6}")
        lines.append("energies: every exact solution scored by the full energy model; 'valid': best among "
                     "solutions with no slope, turn or motion violation; violations summed over solutions")
        return "\n".join(lines)
