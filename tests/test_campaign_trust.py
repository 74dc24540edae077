"""Campaigns under adversity (issue 25): inputs changed between runs, interrupts, a lost
scheduler, bad databases and plots folders, a full disk. Every campaign here is one or two
EnergyAStar tasks (ends on its solution) on a 12x12 synthetic field, run by the command
line in a subprocess; no outcome depends on the machine's speed."""

import hashlib
import json
import os
import sqlite3
import subprocess
import sys

import numpy as np
import pytest

import ompl_field as of
from conftest import run_cli

pytest.importorskip("distributed")


@pytest.fixture
def study(tmp_path):
    """A 12x12, 30 m synthetic field as GeoTIFFs and ``write(runs=..., extra=...)`` that
    writes ``campaign.toml`` (EnergyAStar, 0.1 s) over them."""
    f = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
    f.to_geotiffs(tmp_path / "dem.tif", tmp_path / "lc.tif")
    cells = np.argwhere(f.passable)
    s, g = f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1])

    def write(runs=1, extra="", top=""):
        text = (f"{top}seed = 11\nruns = {runs}\ntime_limits = [0.1]\nplanners = [\"EnergyAStar\"]\n{extra}\n"
                "[fields.syn]\ndem = \"dem.tif\"\nlandcover = \"lc.tif\"\n\n"
                f"[problems.diag]\nfield = \"syn\"\nstart = [{s[0]}, {s[1]}]\ngoal = [{g[0]}, {g[1]}]\n")
        (tmp_path / "campaign.toml").write_text(text)
        return tmp_path / "campaign.toml"

    write.dir = tmp_path
    return write


def _one_line(p, code, needle):
    lines = p.stderr.strip().splitlines()
    assert p.returncode == code and len(lines) == 1 and needle in lines[0], (p.returncode, p.stderr)
    assert lines[0].startswith("ompl-field: ")


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_resume_whose_dem_changed_is_refused(study):
    """Issue 25, 4: the DEM rewritten at the same path (another terrain) after a campaign
    ran: resuming is refused (one line naming the file, exit 2), the database unchanged,
    instead of mixing runs of both terrains in one experiment."""
    cfg = study(runs=1)
    db = study.dir / "c.db"
    p = run_cli("campaign", cfg, "--workers", "0", "--db", db)
    assert p.returncode == 0, p.stderr
    con = sqlite3.connect(db)
    assert {r[0] for r in con.execute("SELECT path FROM campaign_inputs")} == {
        str((study.dir / n).resolve()) for n in ("dem.tif", "lc.tif")}
    con.close()
    # the same cells, another terrain: the start and goal are still passable
    f = of.FieldModel.from_files(study.dir / "dem.tif", study.dir / "lc.tif")
    g = of.FieldModel.from_arrays(np.asarray(f.elevation) * 1.5, f.landcover, f.cell_size, transform=f.transform,
                                  crs=f.crs)
    g.to_geotiffs(study.dir / "dem.tif", study.dir / "lc2.tif")
    before = _digest(db)
    study(runs=2)  # one more run per planner: a resume would add runs on the new terrain
    p = run_cli("campaign", cfg, "--workers", "0", "--db", db)
    _one_line(p, 2, f"{(study.dir / 'dem.tif').resolve()} changed since")
    assert _digest(db) == before
