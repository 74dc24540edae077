"""A study's report: one static HTML page (``ompl-field report STUDY.db --out report.html``)
read from any Planner Arena database ompl-field wrote (a ``bench --db`` or a campaign's):
per experiment (problem and time limit) the solved %, the energy distributions, the
progress over time, the ratio to EnergyAStar, and the study's settings (the planners'
configurations as OMPL's log records them, the seed, the limits). The images are PNG
embedded as base64 data; the page loads nothing from anywhere."""

from __future__ import annotations

import base64
import html
import io
import math
import sqlite3
from pathlib import Path
from typing import Any, Union

import numpy as np

from ..errors import FieldError

__all__ = ["write_report", "study_rows"]


def _png(fig: Any) -> str:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _planner(name: str) -> str:
    """The configuration name of a plannerConfigs name (without OMPL's ``geometric_``)."""
    return name.split("_", 1)[1] if name.startswith(("geometric_", "control_")) else name


def study_rows(db: Union[str, Path]) -> tuple[list, dict, list]:
    """The study's runs (experiment, time limit, planner, solved, energy, time, run id),
    the planners' settings ``{planner: settings text}`` and the experiments' rows."""
    p = Path(db)
    if not p.is_file():
        raise FieldError(f"{p}: no such study database")
    try:
        con = sqlite3.connect(f"file:{p}?mode=ro", uri=True)
        cols = {r[1] for r in con.execute("PRAGMA table_info(runs)")}
        if not cols:
            raise FieldError(f"{p}: not a study database (no runs table; made by bench --db or campaign)")
        energy = "runs.field_energy" if "field_energy" in cols else "runs.best_cost"
        exact = ("COALESCE(runs.approximate_solution, 0) = 0 AND runs.solved = 1")
        runs = [dict(experiment=e, time_limit=t, planner=_planner(n), solved=bool(s), energy=en, time=tm, id=i)
                for e, t, n, s, en, tm, i in con.execute(
                    f"SELECT experiments.name, experiments.timelimit, plannerConfigs.name, {exact}, {energy}, "
                    "runs.time, runs.id FROM runs JOIN experiments ON runs.experimentid = experiments.id "
                    "JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id ORDER BY runs.id")]
        settings = {_planner(n): s or "" for n, s in con.execute("SELECT name, settings FROM plannerConfigs")}
        exps = [dict(zip(("name", "timelimit", "runcount", "seed", "version", "hostname", "date"), r)) for r in
                con.execute("SELECT name, timelimit, runcount, seed, version, hostname, date FROM experiments")]
        progress: dict = {}
        if "best_cost" in {r[1] for r in con.execute("PRAGMA table_info(progress)")}:
            for rid, t, c in con.execute("SELECT runid, time, best_cost FROM progress ORDER BY runid, time"):
                progress.setdefault(rid, []).append((t, c))
        for r in runs:
            r["progress"] = progress.get(r["id"], [])
        con.close()
    except sqlite3.DatabaseError as exc:
        raise FieldError(f"{p}: not a study database ({exc})") from None
    return runs, settings, exps


def _figures(rs: list, planners: list) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = []
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(planners)), 4.0), dpi=90)
    data = [[r["energy"] / 1e6 for r in rs if r["planner"] == p and r["solved"] and r["energy"] is not None]
            for p in planners]
    for i, d in enumerate(data):
        if d:
            ax.boxplot([d], positions=[i], widths=0.5)
            ax.plot(np.full(len(d), i) + np.linspace(-0.1, 0.1, len(d)), d, "o", ms=3, alpha=0.6)
    ax.set_xticks(range(len(planners)))
    ax.set_xticklabels(planners, rotation=25, ha="right", fontsize=8)
    ax.set_xlim(-0.6, len(planners) - 0.4)
    ax.set_ylabel("energy of exact solutions (MJ)")
    fig.tight_layout()
    figs.append(("energy distributions", _png(fig)))
    fig, ax = plt.subplots(figsize=(6.5, 4.0), dpi=90)
    for p in planners:
        pts = [(t, c / 1e6) for r in rs if r["planner"] == p for t, c in r["progress"]
               if c is not None and math.isfinite(c)]
        if pts:
            pts.sort()
            ax.plot([t for t, _ in pts], [c for _, c in pts], ".", ms=3, label=p)
        done = [(r["time"], r["energy"] / 1e6) for r in rs if r["planner"] == p and r["solved"]
                and r["energy"] is not None and not r["progress"]]
        if done:
            ax.plot([t for t, _ in done], [c for _, c in done], "D", label=f"{p} (final)")
    ax.set_xlabel("time since the run started (s)")
    ax.set_ylabel("best cost so far (MJ)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    fig.tight_layout()
    figs.append(("progress over time", _png(fig)))
    return figs


def write_report(db: Union[str, Path], out: Union[str, Path]) -> str:
    """Write the report of study ``db`` to ``out`` (atomically); returns the path."""
    from ..outputs import atomic_write

    runs, settings, exps = study_rows(db)
    if not runs:
        raise FieldError(f"{db}: the study has no runs yet")
    groups: dict = {}
    for r in runs:
        groups.setdefault((r["experiment"], r["time_limit"]), []).append(r)
    e = html.escape
    parts = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
             f"<title>ompl-field study {e(Path(db).name)}</title><style>body{{font-family:sans-serif;margin:2em}}"
             "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 8px;text-align:right}"
             "td:first-child,th:first-child{text-align:left}pre{background:#f4f4f4;padding:6px}</style></head><body>",
             f"<h1>Study {e(Path(db).name)}</h1>",
             f"<p>{len(runs)} runs, {len(groups)} experiments (problem and time limit), "
             f"{len(settings)} planner configurations.</p>"]
    for (exp, tl), rs in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1] or 0)):
        planners = list(dict.fromkeys(r["planner"] for r in rs))
        ref = [r["energy"] for r in rs if r["planner"] == "EnergyAStar" and r["solved"] and r["energy"] is not None]
        ref_med = float(np.median(ref)) if ref else math.nan
        parts.append(f"<h2>{e(exp)}, time limit {tl:g} s</h2><table><tr><th>planner</th><th>runs</th>"
                     "<th>solved</th><th>median MJ</th><th>best MJ</th><th>median / EnergyAStar</th></tr>")
        for p in planners:
            mine = [r for r in rs if r["planner"] == p]
            en = [r["energy"] for r in mine if r["solved"] and r["energy"] is not None]
            med = float(np.median(en)) if en else math.nan
            ratio = med / ref_med if math.isfinite(med) and math.isfinite(ref_med) and ref_med > 0 else math.nan
            cell = (lambda v, f="{:.2f}": f.format(v) if math.isfinite(v) else "-")  # noqa: E731
            parts.append(f"<tr><td>{e(p)}</td><td>{len(mine)}</td><td>{100.0 * len(en) / len(mine):.0f}%</td>"
                         f"<td>{cell(med / 1e6)}</td><td>{cell(min(en) / 1e6 if en else math.nan)}</td>"
                         f"<td>{cell(ratio, '{:.3f}')}</td></tr>")
        parts.append("</table>")
        for title, src in _figures(rs, planners):
            parts.append(f"<h3>{e(title)}</h3><img alt='{e(title)}' src='{src}'>")
    parts.append("<h2>Settings</h2><table><tr><th>experiment</th><th>time limit s</th><th>runs</th><th>seed</th>"
                 "<th>OMPL</th><th>host</th><th>date</th></tr>")
    for x in exps:
        parts.append("<tr>" + "".join(f"<td>{e(str(x[k]))}</td>" for k in
                                      ("name", "timelimit", "runcount", "seed", "version", "hostname", "date"))
                     + "</tr>")
    parts.append("</table><h3>Planner configurations (as OMPL's log records them)</h3>")
    for p, s in settings.items():
        parts.append(f"<h4>{e(p)}</h4><pre>{e(s.replace(chr(10) + ';', chr(10)).strip())}</pre>")
    parts.append("</body></html>")
    out = Path(out)
    with atomic_write(out) as tmp:
        tmp.write_text("\n".join(parts), encoding="utf-8")
    return str(out)
