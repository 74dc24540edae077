"""The paper-reproduction scripts run end to end (coarse demo grid) and their printed
savings are computed from their own runs."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

EX = Path(__file__).resolve().parents[1] / "examples"


def run(script, tmp_path, *extra):
    p = subprocess.run([sys.executable, str(EX / script), "--out", str(tmp_path), "--cell-size", "300", *extra],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads([ln for ln in p.stdout.splitlines() if ln.startswith("{")][-1]), p.stdout


def test_fig9_terrain(tmp_path):
    out, text = run("paper_fig9_terrain.py", tmp_path)
    a = out["(a) traditional-astar"]
    ours = out["energy-astar (ours)"]
    assert ours["energy_j"] <= out["(c) paper-astar"]["energy_j"] * (1 + 1e-12)
    for k in ("(b) paper-astar-no-terrain", "(c) paper-astar", "energy-astar (ours)"):
        assert out[k]["saved_vs_a_pct"] == pytest.approx(100 * (a["energy_j"] - out[k]["energy_j"]) / a["energy_j"])
    assert all(Path(f).stat().st_size > 0 for f in out["files"]) and "Fig. 9" in text


def test_table4_5_landcover(tmp_path):
    out, text = run("paper_table4_5_landcover.py", tmp_path)
    rows = out["table5"]
    assert {r["path"] for r in rows} == {"A->B", "D->F", "F->H"}
    for pair in ("A->B", "D->F", "F->H"):
        ref = next(r for r in rows if r["path"] == pair and r["method"] == "traditional-astar-3d")["energy_j"]
        for r in rows:
            if r["path"] == pair and r["saved_pct"] is not None:
                assert r["saved_pct"] == pytest.approx(100 * (ref - r["energy_j"]) / ref)
    mean = sum(r["saved_pct"] for r in rows if r["method"] == "energy-astar") / 3
    assert out["average_saving_pct"]["energy-astar"] == pytest.approx(mean)
    assert "Table 4" in text and "Table 5" in text


def test_fig12_14_tours(tmp_path):
    out, text = run("paper_fig12_14_tours.py", tmp_path)
    for v in ("medium", "large"):
        assert out[v]["order"][0] == "C" and out[v]["order"][-1] == "E" and sorted(out[v]["order"]) == list("ABCDEFGHI")
        assert out[v]["pso_gap"] >= -1e-12
    assert (tmp_path / "fig13_14_slopes_turns.png").stat().st_size > 0 and "Fig. 14" in text
    assert out["only_u_turns_from_m"]["large"] == pytest.approx(8.39, abs=0.005)
    assert out["only_u_turns_from_m"]["medium"] == pytest.approx(7.33, abs=0.005)
    tc = out["turning_case"]  # the 6 m window: the rule binds for the large vehicle, a little for the medium
    assert 0 < tc["medium"]["turning_rule_costs_pct"] < 0.5 < tc["large"]["turning_rule_costs_pct"]
    assert tc["medium"]["energy-astar"]["short_90"] > 0 == tc["large"]["energy-astar"]["short_90"]
    assert (tmp_path / "fig14_turning_window.png").stat().st_size > 0


def test_departures(tmp_path):
    p = subprocess.run([sys.executable, str(EX / "paper_departures.py"), "--out", str(tmp_path), "--cell-size", "300"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    rows = [json.loads(ln) for ln in p.stdout.splitlines() if ln.startswith("{")]
    mass = next(r for r in rows if r["departure"] == "mass")
    assert mass["table4a_max_kg_if_B_not_below_A"] == pytest.approx(1793, abs=1)  # 4.25e7 / (g 2417.3 m)
    assert mass["table4c_max_kg_if_B_not_below_A"] == pytest.approx(1162, abs=1)
    ratio = next(r for r in rows if r["departure"] == "energy-3d-length")["ratio_vs_literal_eq4_at_deg"]
    assert ratio["45"] == pytest.approx(math.sqrt(2.0))
    per_route = [r for r in rows if r["departure"] == "per-route"]
    assert len(per_route) == 6 and all(r["vs_literal_eq4_pct"] >= 0 and r["vs_recovering_downhill_pct"] >= -1e-9
                                       and r["standing_check_costs_pct"] >= -1e-9 for r in per_route)
    assert [r["mu"] for r in rows if r["departure"] == "uniform-mu"] == [0.4, 0.5, 0.9]
