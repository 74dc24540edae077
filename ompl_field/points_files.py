"""Points files: the one reader of named points, for a tour's targets and a campaign's
points (CSV ``name,x,y`` or GeoJSON Point features), with the CRS their coordinates are in.
"""

from __future__ import annotations

import csv
import json
import logging
import math
from pathlib import Path
from typing import Any, Optional, Union

from .errors import TourError
from .inputs import parse_json, read_bounded

__all__ = ["read_points_crs", "read_targets_crs", "read_targets", "GEOJSON_CRS"]

log = logging.getLogger("ompl_field")


def _decode_targets(p: Path, raw: bytes) -> str:
    """Text of a points file: UTF-8 (with or without the BOM a spreadsheet writes),
    UTF-16 with a BOM, else Windows-1252 / Latin-1 (what spreadsheets save as "CSV" on
    Windows); a binary file (a workbook, an image) is refused."""
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        try:
            return raw.decode("utf-16")
        except UnicodeDecodeError:
            raise TourError(f"{p}: not valid UTF-16 text despite its byte-order mark") from None
    if b"\x00" in raw or raw.startswith(b"PK\x03\x04"):
        raise TourError(f"{p}: not a text file (a spreadsheet workbook? save it as CSV or GeoJSON)")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        pass
    for enc in ("cp1252", "latin-1"):
        try:
            text = raw.decode(enc)
        except UnicodeDecodeError:
            continue
        log.info("%s: not UTF-8; read as %s", p, enc)
        return text
    raise TourError(f"{p}: not UTF-8 text")  # pragma: no cover - latin-1 decodes every byte


#: The CRS of a GeoJSON file without a (legacy, 2008-spec) ``crs`` member: RFC 7946 lon/lat.
GEOJSON_CRS = "EPSG:4326"


def read_targets(path: Union[str, Path]) -> dict:
    """The targets of :func:`read_targets_crs`, without their CRS."""
    return read_targets_crs(path)[0]


def read_targets_crs(path: Union[str, Path]) -> tuple[dict, Optional[str]]:
    """A tour's targets file (:func:`read_points_crs` with its header required):
    ``({name: (x, y)}, CRS or None)``."""
    return read_points_crs(path)


def _geojson_crs(p: Path, data: dict) -> str:
    """RFC 7946 lon/lat, or the CRS a legacy ``"crs": {"type": "name", "properties": {"name":
    "urn:ogc:def:crs:EPSG::32616"}}`` member names."""
    from .crs import as_crs, crs_label

    member = data.get("crs")
    if member is None:
        return GEOJSON_CRS
    props = member.get("properties") if isinstance(member, dict) else None
    name = props.get("name") if isinstance(props, dict) else None
    if not isinstance(name, str):
        raise TourError(f"{p}: the 'crs' member must be {{\"type\": \"name\", \"properties\": {{\"name\": ...}}}}, "
                        f"got {json.dumps(member)[:80]}")
    try:
        label = crs_label(as_crs(name))
    except Exception:
        raise TourError(f"{p}: unknown CRS {name!r} in the 'crs' member") from None
    return GEOJSON_CRS if label in ("OGC:CRS84", GEOJSON_CRS) else label  # type: ignore[return-value]


def read_points_crs(path: Union[str, Path], header: bool = True, what: str = "target",
                    ) -> tuple[dict[str, tuple[float, float]], Optional[str]]:
    """Named points from a CSV (``name,x,y``) or a GeoJSON file of Point features (name in
    ``properties.name``, else ``T<i>``), ``{name: (x, y)}`` in the file's order, and the
    CRS of their coordinates: RFC 7946 lon/lat (``"EPSG:4326"``) for GeoJSON unless the
    file has a legacy ``crs`` member naming another; None for a CSV (the caller's CRS: on
    the command line ``--crs`` or the DEM's). TourError naming the file, the line or
    feature and what is wrong (``what``: what a point is called in it, ``target``).

    A CSV starts with the header ``name,x,y`` (with ``header=False`` the header may be left
    out); lines whose first cell starts with ``#`` are comments. It may be UTF-8 (with a BOM
    or not), UTF-16 with a BOM or Windows-1252/Latin-1, and separated by commas, semicolons
    or tabs (with semicolons or tabs a decimal comma is read too, as spreadsheets in many
    locales write it)."""
    p = Path(path)
    try:
        raw = read_bounded(p, f"{what}s file", TourError)
    except OSError as exc:
        raise TourError(f"{p}: cannot read {what}s ({exc.strerror})") from None
    text = _decode_targets(p, raw)
    out: dict = {}
    crs: Optional[str] = None
    decimal_comma = False

    def number(v: Any) -> float:
        if isinstance(v, str) and decimal_comma and "," in v and "." not in v:
            v = v.replace(",", ".")
        if isinstance(v, bool):
            raise TypeError
        return float(v)

    def add(name: Any, x: Any, y: Any, where: str) -> None:
        name = str(name).strip()
        if not name:
            raise TourError(f"{p}: {where}: empty {what} name")
        if name in out:
            raise TourError(f"{p}: {where}: duplicate {what} name {name!r}")
        try:
            xy = (number(x), number(y))
        except (TypeError, ValueError):
            raise TourError(f"{p}: {where}: coordinates of {name!r} are not numbers, got {x!r}, {y!r}") from None
        if not all(math.isfinite(v) for v in xy):
            raise TourError(f"{p}: {where}: coordinates of {name!r} must be finite, got {x!r}, {y!r}")
        out[name] = xy

    if p.suffix.lower() in (".geojson", ".json"):
        try:
            data = parse_json(text)
        except ValueError as exc:
            raise TourError(f"{p}: not valid JSON ({exc})") from None
        feats = data.get("features") if isinstance(data, dict) else None
        if not isinstance(feats, list):
            raise TourError(f"{p}: not a GeoJSON FeatureCollection (no list of features)")
        crs = _geojson_crs(p, data)
        for i, f in enumerate(feats):
            geom = (f.get("geometry") if isinstance(f, dict) else None) or {}
            if not isinstance(geom, dict) or geom.get("type") != "Point":
                raise TourError(f"{p}: feature {i} is not a Point")
            xy = geom.get("coordinates")
            if not isinstance(xy, list) or len(xy) < 2:
                raise TourError(f"{p}: feature {i}: a Point needs coordinates [x, y], got {xy!r}")
            props = f.get("properties") if isinstance(f.get("properties"), dict) else {}
            name = props.get("name")
            add(f"T{i}" if name is None else name, xy[0], xy[1], f"feature {i}")
    else:
        lines = text.splitlines()
        head = next((ln for ln in lines if ln.strip() and not ln.lstrip().startswith("#")), "")
        delim = "," if "," in head else ";" if ";" in head else "\t" if "\t" in head else ","
        decimal_comma = delim != ","
        rows = [(ln, row) for ln, row in enumerate(csv.reader(lines, delimiter=delim), start=1)
                if row and "".join(row).strip() and not row[0].lstrip().startswith("#")]
        has_header = bool(rows) and [c.strip().lower() for c in rows[0][1][:3]] == ["name", "x", "y"]
        if header and not has_header:
            raise TourError(f"{p}: expected a CSV header 'name,x,y', got {head[:60]!r}")
        for ln, row in rows[1:] if has_header else rows:
            if len(row) < 3:
                raise TourError(f"{p}: line {ln}: expected name,x,y")
            add(row[0], row[1], row[2], f"line {ln}")
    return out, crs
