"""Plots of a study: energy per planner and best cost over time (:meth:`BenchResult.plot`)."""

from __future__ import annotations

from pathlib import Path
from typing import Union

import numpy as np

from ..outputs import output_set
from ..export import save_figure
from ..objective_kinds import ENERGY_KINDS
from .registry import FIELD_PLANNERS, PROXY_PLANNERS, parse_config_planner

__all__ = ["BenchPlots", "plot_paths", "study_about"]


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
        cfg = self.config
        runs = cfg.get("runs")
        about = study_about(cfg)
        fig, ax = plt.subplots(figsize=(max(6.5, 1.1 * len(self.planners)), 4.8), dpi=110)
        labels = []
        for i, name in enumerate(self.planners):
            mine = [r for r in self.runs if r["planner"] == name]
            rs = [r for r in mine if r["exact"]]
            good = [r["energy_j"] / 1e6 for r in rs if r["violations"] == 0]
            bad = [r["energy_j"] / 1e6 for r in rs if r["violations"] > 0]
            jit = np.linspace(-0.15, 0.15, len(rs)) if len(rs) > 1 else np.zeros(1)
            ax.plot(i + jit[:len(good)], good, "o", color="#1f77b4", ms=5)
            ax.plot(i + jit[len(good):len(good) + len(bad)], bad, "x", color="#d62728", ms=6)
            # a planner without a solution would otherwise be an empty column
            labels.append(f"{name}{'*' if parse_config_planner(name) in PROXY_PLANNERS else ''}\nsolved {len(rs)}/{len(mine)}")
        ax.plot([], [], "o", color="#1f77b4", label="valid solution")
        ax.plot([], [], "x", color="#d62728", label="solution with violations")
        ax.set_xticks(range(len(self.planners)))
        ax.set_xticklabels(labels, rotation=30, ha="right", fontsize=8)
        ax.set_xlim(-0.6, len(self.planners) - 0.4)
        ax.set_ylabel("energy (MJ), re-scored with the full energy model")
        ax.set_title(f"energy per planner\n{about}"
                     + ("\n* planned with a path-length proxy" if {parse_config_planner(n) for n in self.planners} & set(PROXY_PLANNERS) else ""),
                     fontsize=9)
        ax.legend(fontsize=8)
        fig.tight_layout()
        out.append(save_figure(fig, energy_png))

        energy = self.config.get("objective") in ENERGY_KINDS
        scale, unit = (1e6, "MJ") if energy else (1.0, "m")
        fig, ax = plt.subplots(figsize=(7, 4.8), dpi=110)
        for name, traces in self.progress.items():
            if not traces:
                continue
            if not any(traces):  # no solution in any run: say so rather than draw nothing
                ax.plot([], [], ls="", label=f"{name}: no solution")
                continue
            solved = [tr for tr in traces if tr]
            t_end = max([self.config["time_limit_s"]] + [p[0] for tr in solved for p in tr])
            grid = np.linspace(0, t_end, 400)
            vals = []
            for tr in solved:  # the median of the runs that found a solution (the others have none to show)
                t = np.array([p[0] for p in tr])
                c = np.array([p[1] for p in tr])
                idx = np.searchsorted(t, grid, side="right") - 1
                vals.append(np.where(idx >= 0, c[np.clip(idx, 0, None)], np.inf))
            med = np.median(np.array(vals), axis=0)
            shown = np.where(np.isfinite(med), med / scale, np.nan)
            label = f"{name} (median of {len(solved)}/{len(traces)} runs with a solution)"
            line, = ax.step(grid, shown, where="post", label=label)
            first = np.flatnonzero(np.isfinite(shown))
            if len(first):  # where the median first has a solution: visible even when it is one point
                ax.plot(grid[first[0]], shown[first[0]], "o", color=line.get_color(), ms=4)
        for name in self.planners if energy else []:  # field figures are energies
            if parse_config_planner(name) in FIELD_PLANNERS:
                rs = [r for r in self.runs if r["planner"] == name and r["exact"]]
                if rs:
                    ax.plot([r["time_s"] for r in rs], [r["energy_j"] / 1e6 for r in rs], "D", label=name)
        ax.set_xlabel("time since the run started (s)")
        ax.set_xlim(left=0)
        ax.set_ylabel(f"best {'energy' if energy else 'cost'} found ({unit})")
        ax.set_title(("energy over time" if energy else f"{self.config.get('objective')} cost over time")
                     + f"\n{about}", fontsize=9)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
        missing = self._not_over_time(energy)
        if missing:  # say which planners the plot leaves out, and why
            fig.text(0.01, 0.01, "not shown: " + "; ".join(f"{n} ({why})" for n, why in missing.items()),
                     fontsize=7, ha="left", va="bottom", wrap=True)
        fig.tight_layout(rect=(0, 0.06 if missing else 0, 1, 1))
        out.append(save_figure(fig, progress_png))
        return out


    def _not_over_time(self, energy: bool) -> dict:
        """``{planner: reason}`` for the study's planners the progress plot does not draw."""
        out = {}
        for name in self.planners:
            if name in FIELD_PLANNERS:
                if not energy:
                    out[name] = "a lattice search: its cost is drawn only for an energy objective"
                elif not any(r["planner"] == name and r["exact"] for r in self.runs):
                    out[name] = "no solution"
            elif name in PROXY_PLANNERS:
                out[name] = "planned with the path-length proxy: its cost over time is not energy"
            elif not self.progress.get(name):
                out[name] = "OMPL records no best-cost progress for it"
        return out


def study_about(cfg: dict) -> str:
    """The plots' subtitle: field, vehicle, objective, space, time limit and runs, each
    only when the study's configuration has it."""
    runs = cfg.get("runs")
    parts = [str(cfg["field"])] if cfg.get("field") else []
    if cfg.get("vehicle"):
        parts.append(f"vehicle {cfg['vehicle']}")
    if cfg.get("objective"):
        parts.append(f"{cfg['objective']} objective")
    if cfg.get("space"):
        parts.append(f"{cfg['space']} space")
    head = ", ".join(parts)
    tail = f"{cfg.get('time_limit_s')} s" if cfg.get("time_limit_s") is not None else ""
    if runs is not None:
        tail += f" x {runs} run{'s' if runs != 1 else ''}"
    return "; ".join(x for x in (head, tail.strip()) if x)


def plot_paths(prefix: Union[str, Path]) -> list:
    """The files :meth:`BenchResult.plot` writes for ``prefix``."""
    prefix = Path(prefix)
    return [prefix.with_name(prefix.name + "-energy.png"), prefix.with_name(prefix.name + "-progress.png")]
