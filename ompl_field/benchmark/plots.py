"""Plots of a study: energy per planner and best cost over time (:meth:`BenchResult.plot`)."""

from __future__ import annotations

from pathlib import Path
from typing import Union

import numpy as np

from ..outputs import output_set
from ..export import save_figure
from ..objective_kinds import ENERGY_KINDS
from .registry import FIELD_PLANNERS, PROXY_PLANNERS

__all__ = ["BenchPlots", "plot_paths"]


class BenchPlots:
    """The plots of :class:`~ompl_field.benchmark.BenchResult` (a base class of it)."""

    runs: list
    progress: dict
    config: dict
    planners: list

    def plot(self, prefix: Union[str, Path]) -> list:
        """``<prefix>-energy.png`` (energy per planner) and ``<prefix>-progress.png``
        (best energy over time for the planners that report it, EnergyAStar as points);
        both files are replaced or neither."""
        with output_set():
            return self._plot(*plot_paths(prefix))

    def _plot(self, energy_png: Path, progress_png: Path) -> list:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        out = []
        fig, ax = plt.subplots(figsize=(max(6, 1.1 * len(self.planners)), 4.5), dpi=110)
        for i, name in enumerate(self.planners):
            rs = [r for r in self.runs if r["planner"] == name and r["exact"]]
            good = [r["energy_j"] / 1e6 for r in rs if r["violations"] == 0]
            bad = [r["energy_j"] / 1e6 for r in rs if r["violations"] > 0]
            jit = np.linspace(-0.15, 0.15, max(len(rs), 1))
            ax.plot(i + jit[:len(good)], good, "o", color="#1f77b4", ms=5)
            ax.plot(i + jit[len(good):len(good) + len(bad)], bad, "x", color="#d62728", ms=6)
        ax.plot([], [], "o", color="#1f77b4", label="valid solution")
        ax.plot([], [], "x", color="#d62728", label="solution with violations")
        ax.set_xticks(range(len(self.planners)))
        ax.set_xticklabels([n + ("*" if n in PROXY_PLANNERS else "") for n in self.planners],
                           rotation=30, ha="right")
        ax.set_ylabel("energy (MJ)")
        ax.set_title(f"energy per planner ({self.config.get('time_limit_s')} s, "
                     f"{self.config.get('runs')} runs; * planned with a path-length proxy)", fontsize=9)
        ax.legend(fontsize=8)
        fig.tight_layout()
        out.append(save_figure(fig, energy_png))

        energy = self.config.get("objective") in ENERGY_KINDS
        scale, unit = (1e6, "MJ") if energy else (1.0, "m")
        fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
        for name, traces in self.progress.items():
            if not traces:
                continue
            grid = np.linspace(0, self.config["time_limit_s"], 200)
            vals = []
            for tr in traces:
                if not tr:
                    vals.append(np.full(grid.shape, np.inf))
                    continue
                t = np.array([p[0] for p in tr])
                c = np.array([p[1] for p in tr])
                idx = np.searchsorted(t, grid, side="right") - 1
                vals.append(np.where(idx >= 0, c[np.clip(idx, 0, None)], np.inf))
            med = np.median(np.array(vals), axis=0)
            ax.step(grid, np.where(np.isfinite(med), med / scale, np.nan), where="post", label=f"{name} (median)")
        for name in self.planners if energy else []:  # field figures are energies
            if name in FIELD_PLANNERS:
                rs = [r for r in self.runs if r["planner"] == name and r["exact"]]
                if rs:
                    ax.plot([r["time_s"] for r in rs], [r["energy_j"] / 1e6 for r in rs], "D", label=name)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"best {'energy' if energy else 'cost'} found ({unit})")
        ax.set_title("energy over time" if energy else f"{self.config.get('objective')} cost over time", fontsize=9)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
        fig.tight_layout()
        out.append(save_figure(fig, progress_png))
        return out


def plot_paths(prefix: Union[str, Path]) -> list:
    """The files :meth:`BenchResult.plot` writes for ``prefix``."""
    prefix = Path(prefix)
    return [prefix.with_name(prefix.name + "-energy.png"), prefix.with_name(prefix.name + "-progress.png")]
