"""Campaign configuration: the TOML (or YAML) file, checked, and expanded into tasks.

A campaign is fields x cell sizes x vehicles x start/goal pairs (the *problems*), times
planners x time limits x runs (the *tasks*). Every task has a key
``<problem>/<time limit>s/<planner>/run<k>`` and a seed derived from the base seed and
that key (:func:`task_seed`), so any run can be reproduced alone. Errors name the file,
the line and the key (:class:`CampaignConfigError`).
"""

from __future__ import annotations

import hashlib
import math
import re
import sys
from dataclasses import dataclass, field as dc_field
from pathlib import Path
from typing import Any, Optional, Union

from ...errors import FieldError
from ...inputs import InputLimitError, load_yaml, parse_toml, read_bounded
from .pairs import MAX_TASKS, SIMPLE_NAME, check_task_count, first_repeat, problem_pairs, task_seed

__all__ = ["CampaignConfigError", "CampaignConfig", "Problem", "load_config", "parse_config", "task_seed",
           "task_key", "input_fingerprints", "MAX_RUNS", "MAX_TASKS"]

_TOP_KEYS = {"seed", "runs", "time_limits", "planners", "vehicles", "objective", "space", "database",
             "timeout_margin", "setup_timeout", "fields", "problems"}
_FIELD_KEYS = {"demo", "dem", "landcover", "friction", "cell_sizes", "crs", "barriers"}
_PROBLEM_KEYS = {"field", "start", "goal", "points", "pairs", "vehicles", "crs"}
_NAME = SIMPLE_NAME

#: Most runs of each planner on each problem and time limit.
MAX_RUNS = 10_000


class CampaignConfigError(FieldError):
    """A campaign file is malformed: the message names the file, line and key."""


def task_key(problem: str, time_limit: float, planner: str, run: int) -> str:
    return f"{problem}/{time_limit:g}s/{planner}/run{run}"


@dataclass
class Problem:
    """One experiment's problem: a field at a cell size, a vehicle, a start and a goal."""

    name: str                 # <pair>/<field>@<cell size>m/<vehicle>
    field: dict               # {"name", "demo" | "dem"+"landcover"(+"friction"), "cell_size"(, "barriers")}
    vehicle: str
    start: tuple              # map units of the field's working CRS, or a demo point name
    goal: tuple


@dataclass
class CampaignConfig:
    path: Optional[Path]
    seed: int
    runs: int
    time_limits: list
    planners: list
    objective: str
    space: str
    database: Path
    timeout_margin: float
    setup_timeout: float
    problems: list = dc_field(default_factory=list)
    #: every file the tasks read (DEMs, landcovers, barriers, points, friction and vehicle files),
    #: absolute paths: the database keeps their content fingerprints (``input_fingerprints``)
    inputs: list = dc_field(default_factory=list)

    def tasks(self) -> list:
        """Every task as a spec dict (what the worker process runs), in a fixed order."""
        out = []
        for prob in self.problems:
            for t in self.time_limits:
                for planner in self.planners:
                    for k in range(self.runs):
                        key = task_key(prob.name, t, planner, k)
                        out.append(dict(key=key, problem=prob.name, planner=planner, time_limit=float(t), run=k,
                                        seed=task_seed(self.seed, key), field=prob.field, vehicle=prob.vehicle,
                                        start=list(prob.start), goal=list(prob.goal), objective=self.objective,
                                        space=self.space, runs=self.runs, base_seed=self.seed,
                                        timeout_margin=self.timeout_margin, setup_timeout=self.setup_timeout))
        return out


class _Where:
    """Finds the line of a key in the source text (TOML tables and YAML marks)."""

    def __init__(self, path: Optional[Path], text: str, yaml_lines: Optional[dict] = None) -> None:
        self.path, self.lines, self.yaml_lines = path, text.splitlines(), yaml_lines

    def line(self, keys: tuple) -> Optional[int]:
        if self.yaml_lines is not None:
            for n in range(len(keys), 0, -1):
                if keys[:n] in self.yaml_lines:
                    return self.yaml_lines[keys[:n]]
            return None
        # TOML: the header [a.b] of the innermost table named, then "key =" below it
        ks = list(keys)
        while ks and isinstance(ks[-1], int):
            ks.pop()
        if not ks or any(isinstance(k, int) for k in ks):
            return None
        for n in range(len(ks), 0, -1):
            hdr = self._header(ks[:n])
            if hdr is None:
                continue
            if n == len(ks):
                return hdr + 1
            found = self._key(ks[n], hdr + 1) if n == len(ks) - 1 else None
            return found or hdr + 1
        found = self._key(ks[0], 0)
        if found is None and len(ks) == 1:  # a table of tables ([fields.x]): its first header
            found = self._header([ks[0]], prefix=True)
            found = None if found is None else found + 1
        return found

    def _header(self, names: list, prefix: bool = False) -> Optional[int]:
        pat = re.compile(r"^\s*\[\s*" + r"\s*\.\s*".join(f'(?:{re.escape(str(t))}|"{re.escape(str(t))}")'
                                                       for t in names) + (r"\s*\." if prefix else r"\s*\]"))
        return next((i for i, ln in enumerate(self.lines) if pat.match(ln)), None)

    def _key(self, key: str, start: int) -> Optional[int]:
        kp = re.compile(rf'^\s*(?:{re.escape(str(key))}|"{re.escape(str(key))}")\s*=')
        for i in range(start, len(self.lines)):
            if re.match(r"^\s*\[", self.lines[i]):
                return None
            if kp.match(self.lines[i]):
                return i + 1
        return None

    def error(self, keys: tuple, message: str) -> CampaignConfigError:
        dotted = ".".join(str(k) if not isinstance(k, int) else f"[{k}]" for k in keys).replace(".[", "[")
        line = self.line(keys)
        where = f"{self.path or '<config>'}" + (f", line {line}" if line else "")
        return CampaignConfigError(f"{where}: {dotted}: {message}")


def load_config(path: Union[str, Path], database: Union[str, Path, None] = None) -> CampaignConfig:
    """Read and check a campaign file (``.toml``; ``.yaml``/``.yml`` with PyYAML)."""
    path = Path(path)
    try:
        raw = read_bounded(path, "campaign file", CampaignConfigError)
    except OSError as exc:
        raise CampaignConfigError(f"cannot read campaign file {path}: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise CampaignConfigError(f"{path}, line {line}: not UTF-8 text (byte 0x{raw[exc.start]:02x}); "
                                  "a campaign file is UTF-8 TOML or YAML") from None
    return parse_config(text, path, database=database)


def parse_config(text: str, path: Optional[Path] = None, database: Union[str, Path, None] = None,
                 fmt: Optional[str] = None) -> CampaignConfig:
    fmt = fmt or ("yaml" if path is not None and path.suffix.lower() in (".yaml", ".yml") else "toml")
    if fmt == "yaml":
        try:
            import yaml
        except ImportError:
            raise CampaignConfigError(f"{path}: YAML campaign files need PyYAML (pip install pyyaml); "
                                      "or write the campaign as TOML") from None
        try:
            data, lines = load_yaml(text)
            where = _Where(path, text, lines)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            line = f", line {mark.line + 1}" if mark is not None else ""
            raise CampaignConfigError(f"{path}{line}: invalid YAML: {getattr(exc, 'problem', exc)}") from None
        except InputLimitError as exc:
            raise CampaignConfigError(f"{path}: {exc}") from None
        if not isinstance(data, dict):
            raise CampaignConfigError(f"{path}: a campaign file is a mapping of keys, got {type(data).__name__}")
    else:
        if sys.version_info >= (3, 11):
            import tomllib
        else:  # Python 3.10
            import tomli as tomllib
        try:
            data = parse_toml(text)
        except InputLimitError as exc:
            raise CampaignConfigError(f"{path or '<config>'}: {exc}") from None
        except tomllib.TOMLDecodeError as exc:
            m = re.search(r"\s*\(at line (\d+), column (\d+)\)\s*$", str(exc))
            at = f", line {m.group(1)}" if m else ""
            msg = str(exc)[:m.start()] if m else str(exc)
            raise CampaignConfigError(f"{path or '<config>'}{at}: invalid TOML: {msg}"
                                      + (f" (column {m.group(2)})" if m else "")) from None
        where = _Where(path, text)
    return _check(data, where, path, database)


def _num(where: _Where, keys: tuple, v: Any, what: str = "a positive number", positive: bool = True,
         integer: bool = False) -> Any:
    ok = (isinstance(v, int) if integer else isinstance(v, (int, float))) and not isinstance(v, bool)
    ok = ok and math.isfinite(v) and (v > 0 if positive else v >= 0)
    if not ok:
        raise where.error(keys, f"must be {what}, got {v!r}")
    return v


def _list(where: _Where, keys: tuple, v: Any, default: Optional[list] = None) -> Any:
    if v is None:
        return default
    if not isinstance(v, list) or not v:
        raise where.error(keys, f"must be a non-empty list, got {v!r}")
    return v


def _check(data: dict, where: _Where, path: Optional[Path], database: Union[str, Path, None]) -> CampaignConfig:
    from .. import check_planners
    from ..configs import REFINED
    from ...objective_kinds import OBJECTIVES
    from ...problem import SPACES
    from ...vehicles import vehicle

    base = path.parent if path is not None else Path.cwd()
    for k in data:
        if k not in _TOP_KEYS:
            raise where.error((k,), f"unknown key; valid: {', '.join(sorted(_TOP_KEYS))}")
    seed = _num(where, ("seed",), data.get("seed", 0), "an integer from 0 to 4294967295", False, True)
    if seed >= 2 ** 32:
        raise where.error(("seed",), f"must be an integer from 0 to 4294967295, got {seed}")
    runs = _num(where, ("runs",), data.get("runs", 1), "a positive integer", True, True)
    if runs > MAX_RUNS:
        raise where.error(("runs",), f"must be a positive integer up to {MAX_RUNS}, got {runs}")
    tl = _list(where, ("time_limits",), data.get("time_limits"), [5.0])
    for i, t in enumerate(tl):
        _num(where, ("time_limits", i), t, "a positive number of seconds")
    if len(set(float(t) for t in tl)) != len(tl):
        raise where.error(("time_limits",), f"has duplicates: {tl}")
    planners = _list(where, ("planners",), data.get("planners"), ["EnergyAStar", REFINED])
    try:
        planners = check_planners([str(p) for p in planners])
    except FieldError as exc:
        raise where.error(("planners",), str(exc)) from None
    vehicles = _list(where, ("vehicles",), data.get("vehicles"), ["medium"])
    for i, v in enumerate(vehicles):
        try:
            vehicle(str(base / v) if str(v).lower().endswith((".json", ".toml")) else str(v))
        except FieldError as exc:
            raise where.error(("vehicles", i), str(exc)) from None
    objective = data.get("objective", "energy")
    if objective not in OBJECTIVES:
        raise where.error(("objective",), f"must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    space = data.get("space", "lattice")
    if space not in SPACES:
        raise where.error(("space",), f"must be one of {', '.join(SPACES)}, got {space!r}")
    margin = _num(where, ("timeout_margin",), data.get("timeout_margin", 10.0), "a positive number of seconds")
    setup_timeout = _num(where, ("setup_timeout",), data.get("setup_timeout", 600.0), "a positive number of seconds")
    if "database" in data and not (isinstance(data["database"], str) and data["database"].strip()):
        raise where.error(("database",), f"must be a file path (a string), got {data['database']!r}")
    db = Path(database) if database is not None else (
        base / data["database"] if "database" in data else
        (path.with_suffix(".db") if path is not None else Path("campaign.db")))

    fields = data.get("fields")
    if not isinstance(fields, dict) or not fields:
        raise where.error(("fields",), "must be a table of named fields, e.g. [fields.demo] demo = true")
    fspecs = {}
    for name, f in fields.items():
        if not isinstance(f, dict):
            raise where.error(("fields", name), f"must be a table, got {f!r}")
        if not _NAME.match(str(name)):
            raise where.error(("fields", name), "names may use letters, digits, '_', '-' and '.' only")
        for k in f:
            if k not in _FIELD_KEYS:
                raise where.error(("fields", name, k), f"unknown key; valid: {', '.join(sorted(_FIELD_KEYS))}")
        demo = f.get("demo", False)
        if not isinstance(demo, bool):
            raise where.error(("fields", name, "demo"), f"must be true or false, got {demo!r}")
        cs = _list(where, ("fields", name, "cell_sizes"), f.get("cell_sizes"), [90.0] if demo else [None])
        for i, c in enumerate(cs):
            if c is not None:
                _num(where, ("fields", name, "cell_sizes", i), c, "a positive number of metres")
        if demo:
            for k in ("dem", "landcover", "friction"):
                if k in f:
                    raise where.error(("fields", name, k), "applies to GeoTIFF fields; the demo terrain has its own")
            src: dict[str, Any] = {"demo": True}
        else:
            for k in ("dem", "landcover"):
                if not isinstance(f.get(k), str):
                    raise where.error(("fields", name, k if k in f else "dem"),
                                      f"a GeoTIFF field needs '{k}' (a file path), or demo = true")
                if not (base / f[k]).is_file():
                    raise where.error(("fields", name, k), f"no such file: {base / f[k]}")
            src = {"dem": str((base / f["dem"]).resolve()), "landcover": str((base / f["landcover"]).resolve()),
                   "friction": f.get("friction", "paper")}
        if "barriers" in f:  # a GeoJSON of lines and polygons burnt in as impassable (ompl_field.barriers)
            if not isinstance(f["barriers"], str) or not (base / f["barriers"]).is_file():
                raise where.error(("fields", name, "barriers"), f"no such file: {base / str(f['barriers'])}")
            src["barriers"] = str((base / f["barriers"]).resolve())
        fspecs[name] = (src, cs, _crs(where, ("fields", name, "crs"), f.get("crs")))

    problems_in = data.get("problems")
    if not isinstance(problems_in, dict) or not problems_in:
        raise where.error(("problems",), "must be a table of named problems, e.g. [problems.A-B] field = ...")
    # first the count of tasks the tables expand to, refused past MAX_TASKS before any
    # pair, point or field is expanded or read
    tables = []
    n_problems = 0
    for pname, p in problems_in.items():
        keys = ("problems", pname)
        if not isinstance(p, dict):
            raise where.error(keys, f"must be a table, got {p!r}")
        if not _NAME.match(str(pname)):
            raise where.error(keys, "names may use letters, digits, '_', '-' and '.' only")
        for k in p:
            if k not in _PROBLEM_KEYS:
                raise where.error(keys + (k,), f"unknown key; valid: {', '.join(sorted(_PROBLEM_KEYS))}")
        fname = p.get("field")
        if fname not in fspecs:
            raise where.error(keys + ("field",), f"must name one of the fields ({', '.join(fspecs)}), got {fname!r}")
        pv = _list(where, keys + ("vehicles",), p.get("vehicles"), vehicles)
        pcrs = _crs(where, keys + ("crs",), p["crs"]) if "crs" in p else fspecs[fname][2]
        n_pairs, make_pairs, file_crs = problem_pairs(where, keys, p, base, seed, pname, _num)
        n_problems += n_pairs * len(fspecs[fname][1]) * len(pv)
        tables.append((keys, fname, pv, make_pairs, pcrs, file_crs))
    check_task_count(where, n_problems, tl, planners, runs)
    problems = []
    loaded: dict = {}
    for keys, fname, pv, make_pairs, pcrs, file_crs in tables:
        src, cells, _ = fspecs[fname]
        pairs = make_pairs()
        for cs in cells:
            fld = _load(loaded, src, cs, where, ("fields", fname))
            # the points' CRS: a points file's own, else the problem's or field's crs key,
            # else the DEM file's own CRS (as on the command line)
            crs = file_crs if file_crs is not None else pcrs if pcrs is not None else (
                fld.source_crs if fld.source_crs is not None else fld.crs)
            resolved = []
            placed: dict = {}  # each point placed once, not once per pair it is in
            for pair, s, g, skeys in pairs:
                xy = []
                for pt, k in ((s, skeys[0]), (g, skeys[1])):
                    kk = keys + (k,) if isinstance(k, str) else k
                    memo = (repr(pt), kk)
                    if memo not in placed:
                        placed[memo] = _point(where, kk, pt, fld, crs)
                    xy.append(placed[memo])
                resolved.append((pair, xy[0], xy[1]))
            for veh in pv:
                for pair, s, g in resolved:
                    vname = Path(str(veh)).stem if str(veh).lower().endswith((".json", ".toml")) else str(veh)
                    fs = dict(src, name=fname, cell_size=cs)
                    label = f"{fld.cell_size:g}m"
                    vspec = str(base / veh) if str(veh).lower().endswith((".json", ".toml")) else str(veh)
                    problems.append(Problem(f"{pair}/{fname}@{label}/{vname}", fs, vspec, s, g))
    dup = first_repeat(p.name for p in problems)
    if dup is not None:
        raise where.error(("problems",), f"two problems expand to the same name {dup!r}")
    return CampaignConfig(path, int(seed), int(runs), [float(t) for t in tl], planners, objective, space, db,
                          float(margin), float(setup_timeout), problems, _input_files(problems, problems_in, base))


def _input_files(problems: list, problems_in: dict, base: Path) -> list:
    """The files the campaign's tasks read (and its points files), absolute, sorted."""
    out = set()
    for prob in problems:
        for k in ("dem", "landcover", "barriers"):
            if prob.field.get(k):
                out.add(str(Path(prob.field[k]).resolve()))
        fr = prob.field.get("friction")
        if isinstance(fr, str) and Path(fr).is_file():  # a table file (the worker reads it as given)
            out.add(str(Path(fr).resolve()))
        if Path(prob.vehicle).is_file():
            out.add(str(Path(prob.vehicle).resolve()))
    for p in problems_in.values():
        if "points" in p:
            out.add(str((base / str(p["points"])).resolve()))
    return sorted(out)


def input_fingerprints(files: list, chunk: int = 1 << 20) -> dict:
    """``{path: SHA-256 hex}`` of each file, read in chunks of ``chunk`` bytes."""
    out = {}
    for name in files:
        h = hashlib.sha256()
        try:
            with open(name, "rb") as fh:
                while True:
                    block = fh.read(chunk)
                    if not block:
                        break
                    h.update(block)
        except OSError as exc:
            raise FieldError(f"cannot read campaign input {name}: {exc.strerror or exc}") from None
        out[name] = h.hexdigest()
    return out


def _crs(where: _Where, keys: tuple, v: Any) -> Any:
    """A ``crs`` key's CRS (e.g. "EPSG:4326"), None when not given."""
    from ...crs import as_crs

    if v is None:
        return None
    if not isinstance(v, str) or not v.strip():
        raise where.error(keys, f"must be a CRS such as \"EPSG:4326\", got {v!r}")
    try:
        return as_crs(v, "crs")
    except FieldError as exc:
        raise where.error(keys, str(exc)) from None


def _load(cache: dict, src: dict, cs: Optional[float], where: _Where, keys: tuple) -> Any:
    from .worker import load_field

    k = (tuple(sorted(src.items())), cs)
    if k not in cache:
        try:
            cache[k] = load_field(dict(src, cell_size=cs))
        except FieldError as exc:
            raise where.error(keys, str(exc)) from None
    return cache[k]


def _point(where: _Where, keys: tuple, pt: Any, fld: Any, crs: Any = None) -> tuple:
    """A start or goal (``[X, Y]`` in ``crs``, or a demo point name) in the working CRS."""
    from ... import datasets
    from ...problem import check_point, place_point

    if isinstance(pt, str) and fld.name.startswith("jacksboro-demo") and pt.strip().upper() in datasets.DEMO_POINTS:
        xy = datasets.demo_points(fld)[pt.strip().upper()]  # working coordinates
        crs = None
    elif (isinstance(pt, (list, tuple)) and len(pt) == 2
          and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in pt)):
        xy = (float(pt[0]), float(pt[1]))
    else:
        names = " or a demo point name A..I" if fld.name.startswith("jacksboro-demo") else ""
        raise where.error(keys, f"must be [X, Y] in the points' CRS{names}, got {pt!r}")
    try:
        if crs is None or crs == fld.crs:
            check_point(fld, xy, f"{keys[-1]} ({fld.name})")
            return xy
        wx, wy = place_point(fld, xy, f"{keys[-1]} ({fld.name})", crs)[:2]
        return (float(wx), float(wy))
    except FieldError as exc:
        raise where.error(keys, str(exc)) from None
