"""Planner configurations: a planner and the values of some of its parameters, written
``NAME[param=value,...]`` wherever a planner is named (``bench --planners``, a campaign's
``planners``, ``plan --planner``, :func:`ompl_field.benchmark.run_benchmark`).

OMPL's planners take the parameters their ParamSet declares (the names
``ompl.tools.Benchmark`` logs, e.g. RRTstar's ``range``, ``goal_bias``; listed in
:data:`ompl_field.benchmark.ompl_params.OMPL_PARAMS`), set through the planner's bound
setters. ompl-field's planners take :data:`FIELD_PARAMS` (EnergyAStar's ``moves``,
``refine``, ...). A configuration's name is the canonical planner name followed by its
parameters as given, values normalised (``RRTstar[range=2000,goal_bias=0.1]``); that name
is its name in every log, table, plot and database.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Optional, Sequence, Union

from ..errors import FieldError
from ..planner import PLAN_REFINE_TIME
from .ompl_params import OMPL_PARAMS

__all__ = ["PlannerConfig", "FIELD_PARAMS", "REFINED", "PLAN_REFINE_TIME", "parse_config", "split_configs",
           "accepted_params", "energy_astar_options", "set_ompl_params"]


#: EnergyAStar refined as ``plan`` refines it: the second EnergyAStar configuration of
#: ``bench`` and campaigns by default, beside the pure lattice planner.
REFINED = f"EnergyAStar[refine={PLAN_REFINE_TIME:g}]"

#: ompl-field's planner parameters: name -> (type, accepted values or None, default, what it is).
#: ``refine`` is seconds of refinement after the search (0: none).
FIELD_PARAMS: dict[str, tuple[str, Optional[tuple[str, ...]], str, str]] = {
    "moves": ("int", ("8", "16", "32"), "8", "move set of the heading search"),
    "refine": ("float", None, "0", "seconds of continuous refinement after the search (0: none)"),
    "refine_method": ("str", ("numpy", "ompl"), "numpy", "the refinement's method"),
    "heuristic": ("str", ("admissible", "paper"), "admissible", "the search's heuristic"),
    "relax": ("bool", None, "1", "solve the relaxation without headings first"),
    "costs": ("str", ("field", "lattice"), "field", "where move costs come from"),
}
#: the parameters of the paper's cell searches (whose search runs on 8 moves with its own heuristic)
_CELL_PARAMS = ("refine", "refine_method")

_NAME = re.compile(r"^\s*([^\[\]=,\s]+)\s*(?:\[(.*)\])?\s*$", re.S)


@dataclass(frozen=True)
class PlannerConfig:
    """One planner configuration: the canonical planner name and its parameters (name,
    normalised value text) in the order given."""

    planner: str
    params: tuple[tuple[str, str], ...] = ()

    @property
    def name(self) -> str:
        if not self.params:
            return self.planner
        return f"{self.planner}[{','.join(f'{k}={v}' for k, v in self.params)}]"

    def __str__(self) -> str:
        return self.name

    def settings(self) -> dict[str, str]:
        """Every parameter of an ompl-field planner with its value in this configuration
        (the defaults where not given), as the OMPL log records a planner's parameters."""
        given = dict(self.params)
        names = accepted_params(self.planner)
        return {k: given.get(k, FIELD_PARAMS[k][2]) for k in sorted(names)} if self.planner in _field() else given


def _field() -> tuple[str, ...]:
    from .names import FIELD_PLANNERS

    return FIELD_PLANNERS


def accepted_params(planner: str) -> list[str]:
    """The parameter names a configuration of ``planner`` (canonical name) may set."""
    if planner in _field():
        from ..planner import PAPER_BASELINES

        if planner != "EnergyAStar" and PAPER_BASELINES[planner].get("search") == "cell":
            return list(_CELL_PARAMS)
        if planner != "EnergyAStar":
            return [k for k in FIELD_PARAMS if k != "heuristic"]
        return list(FIELD_PARAMS)
    return [k for k, (setter, _, _) in OMPL_PARAMS.get(planner, {}).items() if setter is not None]


def _value(planner: str, key: str, text: str, where: str) -> str:
    """The normalised text of ``key=text`` for ``planner``; FieldError naming what is wrong."""
    if planner in _field():
        typ, choices, _, _ = FIELD_PARAMS[key]
    else:
        _, typ_, _ = OMPL_PARAMS[planner][key]
        typ, choices = str(typ_), None
    t = text.strip()
    bad = f"{where}: {planner} parameter {key} must be "
    if typ == "bool":
        low = t.lower()
        if low in ("1", "true", "yes", "on"):
            return "1"
        if low in ("0", "false", "no", "off"):
            return "0"
        raise FieldError(bad + f"0 or 1 (or true/false), got {t!r}")
    if typ == "int":
        try:
            v = int(t)
        except ValueError:
            raise FieldError(bad + f"an integer{_among(choices)}, got {t!r}") from None
        if v < 0 or (choices is not None and str(v) not in choices):
            raise FieldError(bad + f"{'one of ' + ', '.join(choices) if choices else 'a non-negative integer'}, "
                             f"got {t!r}")
        return str(v)
    if typ == "float":
        try:
            f = float(t)
        except ValueError:
            f = math.nan
        if not (math.isfinite(f) and f >= 0):
            raise FieldError(bad + f"a non-negative finite number, got {t!r}")
        return str(int(f)) if f == int(f) and abs(f) < 1e16 else repr(f)  # exact, as short as possible
    assert choices is not None
    if t not in choices:
        raise FieldError(bad + f"one of {', '.join(choices)}, got {t!r}")
    return t


def _among(choices: Optional[tuple[str, ...]]) -> str:
    return f" ({', '.join(choices)})" if choices else ""


def parse_config(text: Union[str, PlannerConfig], valid: Sequence[str] = (), where: str = "planner") -> PlannerConfig:
    """The configuration ``text`` (``NAME`` or ``NAME[param=value,...]``, the name in any
    letter case or an alias), checked: an unknown planner, parameter or value is one
    FieldError naming it and the accepted ones. ``valid``: the planners allowed (default
    every one); ``where``: what the message names (a flag, a config key)."""
    from .names import canonical_planner

    if isinstance(text, PlannerConfig):
        text = text.name
    m = _NAME.match(str(text))
    if m is None:
        raise FieldError(f"{where}: {text!r} is not a planner configuration NAME or NAME[param=value,...]")
    planner = canonical_planner(m.group(1), valid, where)
    accepted = accepted_params(planner)
    params: list[tuple[str, str]] = []
    body = m.group(2)
    if body is not None and body.strip():
        for item in body.split(","):
            key, eq, val = item.partition("=")
            key = key.strip()
            if not eq or not key or not val.strip():
                raise FieldError(f"{where}: {item.strip()!r} in {text!r} is not param=value")
            if key not in accepted:
                raise FieldError(f"{where}: {planner} has no parameter {key!r}; accepted: "
                                 f"{', '.join(accepted) or 'none'}")
            if any(k == key for k, _ in params):
                raise FieldError(f"{where}: {planner} parameter {key} given twice in {text!r}")
            params.append((key, _value(planner, key, val, where)))
    return PlannerConfig(planner, tuple(params))


def split_configs(text: str) -> list[str]:
    """A comma-separated list of configurations, split at the commas outside brackets."""
    out: list[str] = []
    cur: list[str] = []
    depth = 0
    for ch in text:
        if ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        if ch == "," and depth == 0:
            out.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    out.append("".join(cur))
    return [s.strip() for s in out if s.strip()]


def energy_astar_options(cfg: PlannerConfig) -> dict[str, Any]:
    """The EnergyAStar keyword arguments of an ompl-field configuration's parameters."""
    opts: dict[str, Any] = {}
    for k, v in cfg.params:
        if k == "moves":
            opts["moves"] = int(v)
        elif k == "refine":
            opts["refine"] = float(v) > 0
            opts["refine_time"] = float(v)
        elif k == "relax":
            opts["relax"] = v == "1"
        else:
            opts[k] = v
    return opts


def set_ompl_params(planner: Any, cfg: PlannerConfig) -> None:
    """Set an OMPL planner's parameters through its bound setters."""
    table = OMPL_PARAMS[cfg.planner]
    for k, v in cfg.params:
        setter, typ, _ = table[k]
        conv = {"bool": lambda s: s == "1", "int": int, "float": float}[str(typ)]
        getattr(planner, str(setter))(conv(v))
