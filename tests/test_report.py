"""``ompl-field report`` and ``campaign --report``: one static page per study, opened in a
real browser (Debian's Chromium, headless): it renders without console errors and every
image loads."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import ompl_field as of
from conftest import run_cli

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)

#: appended to a copy of the page: once everything has loaded, the body gets a line saying
#: how many images there are and how many decoded (naturalWidth > 0)
PROBE = ("<script>window.addEventListener('load', function () { var im = document.images, ok = 0;"
         "for (var i = 0; i < im.length; i++) { if (im[i].complete && im[i].naturalWidth > 0) ok++; }"
         "var d = document.createElement('div'); d.id = 'probe'; d.textContent = 'images ' + im.length + ' loaded ' + ok;"
         "document.body.appendChild(d); });</script>")


def open_in_chromium(page: Path, tmp: Path) -> tuple[str, str]:
    """The DOM after load and Chromium's log (console messages among it)."""
    probe = tmp / "probe.html"
    probe.write_text(page.read_text(encoding="utf-8").replace("</body>", PROBE + "</body>"), encoding="utf-8")
    p = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                        "--no-first-run", "--disable-extensions", f"--user-data-dir={tmp / 'profile'}",
                        "--enable-logging=stderr", "--v=0", "--virtual-time-budget=10000", "--dump-dom",
                        probe.as_uri()], capture_output=True, text=True, timeout=240)
    assert p.returncode == 0, p.stderr[-2000:]
    return p.stdout, p.stderr


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    from ompl_field.benchmark import run_benchmark

    d = tmp_path_factory.mktemp("study")
    f = of.datasets.synthetic_field(16, 16, cell_size=30.0, seed=2)
    cells = np.argwhere(f.passable)
    ss = of.make_setup(f, "medium", f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1]))
    run_benchmark(ss, ["EnergyAStar", "EnergyAStar[refine=0.25]", "RRTConnect", "RRTstar[range=60]"],
                  time_limit=0.3, runs=2, log=d / "s.log", db=d / "s.db")
    return d / "s.db"


def test_report_is_one_self_contained_page(study, tmp_path):
    p = run_cli("report", study, "--out", tmp_path / "r.html")
    assert p.returncode == 0, p.stderr
    page = (tmp_path / "r.html").read_text(encoding="utf-8")
    srcs = re.findall(r"src='([^']*)'", page)
    assert len(srcs) == 2 and all(s.startswith("data:image/png;base64,") for s in srcs)  # one experiment
    assert not re.search(r"(src|href)=['\"]?(https?:)?//", page)  # nothing loaded from anywhere
    for name in ("EnergyAStar[refine=0.25]", "RRTstar[range=60]", "solved", "median / EnergyAStar"):
        assert name in page
    assert "range = 60" in page  # the settings as the log records them
    bad = run_cli("report", tmp_path / "none.db", "--out", tmp_path / "x.html")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "none.db" in bad.stderr
    assert not (tmp_path / "x.html").exists()


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed here (.ci/run installs it)")
def test_report_renders_in_a_browser_without_console_errors_and_every_image_loads(study, tmp_path):
    assert run_cli("report", study, "--out", tmp_path / "r.html").returncode == 0
    dom, log = open_in_chromium(tmp_path / "r.html", tmp_path)
    m = re.search(r"images (\d+) loaded (\d+)", dom)
    assert m is not None, dom[-2000:]
    assert int(m.group(1)) == 2 and m.group(1) == m.group(2)
    console = [ln for ln in log.splitlines() if "CONSOLE" in ln or "Uncaught" in ln]
    assert console == [], console


def test_campaign_report(tmp_path):
    f = of.datasets.synthetic_field(12, 12, cell_size=30.0, seed=3)
    f.to_geotiffs(tmp_path / "dem.tif", tmp_path / "lc.tif")
    cells = np.argwhere(f.passable)
    s, g = f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1])
    (tmp_path / "c.toml").write_text(
        'seed = 1\nruns = 1\ntime_limits = [5]\nplanners = ["EnergyAStar", "EnergyAStar[refine=0.25]"]\n'
        '[fields.syn]\ndem = "dem.tif"\nlandcover = "lc.tif"\n'
        f'[problems.diag]\nfield = "syn"\nstart = [{s[0]}, {s[1]}]\ngoal = [{g[0]}, {g[1]}]\n')
    p = run_cli("campaign", tmp_path / "c.toml", "--workers", "0", "--report", tmp_path / "c.html")
    assert p.returncode == 0, p.stderr
    page = (tmp_path / "c.html").read_text(encoding="utf-8")
    assert "EnergyAStar[refine=0.25]" in page and page.count("data:image/png;base64,") == 2
