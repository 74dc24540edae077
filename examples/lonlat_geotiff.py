"""Write a small lon/lat GeoTIFF pair and a GeoJSON of points: the README's worked example.

    python examples/lonlat_geotiff.py OUTDIR

writes ``OUTDIR/dem.tif`` (EPSG:4326, 80 x 80 cells of 0.0005 degrees, about 43 x 56 m, a
hill and a valley near Boulder, Colorado), ``OUTDIR/landcover.tif`` (the paper's class
codes 1..6 on the same grid: a road, soil, grass, bush, a stony hilltop and a pond) and
``OUTDIR/points.geojson`` (RFC 7946 lon/lat Points A, B, C, as QGIS exports them), then
prints the ``ompl-field`` commands that plan on them. Deterministic, no download.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import rasterio
from affine import Affine

LON0, LAT0, STEP, N = -105.30, 40.04, 0.0005, 80
POINTS = {"A": (-105.2965, 40.0045), "B": (-105.2630, 40.0355), "C": (-105.2700, 40.0080)}


def terrain() -> tuple[np.ndarray, np.ndarray]:
    """Elevation (m) and landcover codes (1 road, 2 soil, 3 grass, 4 stone, 5 bush, 6 water)."""
    r, c = np.mgrid[0:N, 0:N].astype(float)
    hill = 140.0 * np.exp(-((r - 30) ** 2 + (c - 45) ** 2) / (2 * 12.0 ** 2))
    z = 1650.0 + 1.2 * c + 0.6 * r + hill - 40.0 * np.exp(-((r - 60) ** 2) / (2 * 6.0 ** 2))
    lc = np.full((N, N), 2, dtype="int16")                   # soil
    lc[(r + c) % 17 < 6] = 3                                 # grass stripes
    lc[hill > 60] = 5                                        # bush on the hillside
    lc[hill > 120] = 4                                       # stony top
    lc[np.abs(r - 0.9 * c - 8) < 1.0] = 1                    # a road
    lc[((r - 62) ** 2 + (c - 20) ** 2) < 36] = 6             # a pond
    return z.astype("float32"), lc


def write(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    z, lc = terrain()
    tf = Affine(STEP, 0.0, LON0, 0.0, -STEP, LAT0)
    for name, arr, nodata in (("dem.tif", z, -9999.0), ("landcover.tif", lc, 0)):
        with rasterio.open(out / name, "w", driver="GTiff", width=N, height=N, count=1, dtype=arr.dtype,
                           crs="EPSG:4326", transform=tf, nodata=nodata) as dst:
            dst.write(arr, 1)
    feats = [{"type": "Feature", "properties": {"name": n}, "geometry": {"type": "Point", "coordinates": [x, y]}}
             for n, (x, y) in POINTS.items()]
    (out / "points.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": feats}, indent=1))


def main(argv: list) -> int:
    out = Path(argv[1] if len(argv) > 1 else "lonlat-example")
    write(out)
    (ax, ay), (bx, by) = POINTS["A"], POINTS["B"]
    d = out.as_posix()
    print(f"wrote {d}/dem.tif, {d}/landcover.tif (EPSG:4326) and {d}/points.geojson (lon/lat)")
    print("plan A -> B (points in the DEM's own CRS: lon,lat):")
    print(f"  ompl-field plan --dem {d}/dem.tif --landcover {d}/landcover.tif "
          f"--start {ax},{ay} --goal {bx},{by} --out {d}/route.geojson")
    print("visit the GeoJSON's points from A, ending at B:")
    print(f"  ompl-field tour --dem {d}/dem.tif --landcover {d}/landcover.tif "
          f"--targets {d}/points.geojson --start A --end B --out {d}/tour.geojson")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
