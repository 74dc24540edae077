"""GDAL's, PROJ's and rasterio's own messages are not printed beside ours (issue 25, 9):
an error is one line on stderr, with their text folded into it; ``-v`` shows them."""

import matplotlib

matplotlib.use("Agg")

from conftest import run_cli


def test_a_png_named_tif_is_one_line(tif_pair, tmp_path):
    """rasterio's NotGeoreferencedWarning (two lines of Python's warning) was printed
    before our line: now folded into it."""
    import matplotlib.pyplot as plt

    fig = plt.figure()
    fig.savefig(tmp_path / "picture.tif", format="png")
    plt.close(fig)
    p = run_cli("plan", "--dem", tmp_path / "picture.tif", "--landcover", tif_pair[1], "--start", "0,0",
                "--goal", "1,1")
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    assert lines[0].startswith("ompl-field: error: ") and "picture.tif" in lines[0]
    assert "NotGeoreferencedWarning" in lines[0]
    v = run_cli("plan", "-v", "--dem", tmp_path / "picture.tif", "--landcover", tif_pair[1], "--start", "0,0",
                "--goal", "1,1")
    assert v.returncode == 2 and "NotGeoreferencedWarning" in v.stderr


def test_an_unknown_crs_is_one_line(tif_pair):
    """PROJ's "ERROR 1: PROJ: ... crs not found" (GDAL's default handler) came first."""
    dem, lc = tif_pair
    p = run_cli("plan", "--dem", dem, "--landcover", lc, "--crs", "EPSG:99999999", "--start", "0,0",
                "--goal", "1,1")
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "--crs" in p.stderr and "EPSG:99999999" in p.stderr
    v = run_cli("plan", "-v", "--dem", dem, "--landcover", lc, "--crs", "EPSG:99999999", "--start", "0,0",
                "--goal", "1,1")
    assert "PROJ" in v.stderr
