"""Planner configurations: a planner and the values of some of its parameters, written
``NAME[param=value,...]`` wherever a planner is named (``bench --planners``, a campaign's
``planners``, ``plan --planner``, :func:`ompl_field.benchmark.run_benchmark`).

OMPL's planners take the parameters their ParamSet declares (the names
``ompl.tools.Benchmark`` logs, e.g. RRTstar's ``range``, ``goal_bias``; listed in
:data:`ompl_field.benchmark.ompl_params.OMPL_PARAMS`), set through the planner's bound
setters. ompl-field's planners take :data:`FIELD_PARAMS` (EnergyAStar's ``moves``,
``refine``, ...), set through the planner's ParamSet (:meth:`ompl_field.EnergyAStar.params`).
A configuration's name is the canonical planner name followed by its parameters as given, values normalised (``RRTstar[range=2000,goal_bias=0.1]``); that name
is its name in every log, table, plot and database.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Optional, Sequence, Union

from ..errors import FieldError
from ..planner import PLAN_REFINE_TIME
from ..planner_settings import HEURISTICS, PlannerSettings, declare_params
from .ompl_params import OMPL_PARAMS

__all__ = ["PlannerConfig", "FIELD_PARAMS", "CONFIG_PARAMS", "REFINED", "PLAN_REFINE_TIME", "parse_config", "split_configs",
           "accepted_params", "field_settings", "set_field_params", "set_ompl_params"]


#: EnergyAStar refined as ``plan`` refines it: the second EnergyAStar configuration of
#: ``bench`` and campaigns by default, beside the pure lattice planner.
REFINED = f"EnergyAStar[refine={PLAN_REFINE_TIME:g}]"

#: The parameters a configuration of an ompl-field planner may set.
CONFIG_PARAMS = ("moves", "refine", "refine_method", "heuristic", "relax", "costs")


def _field_params() -> dict[str, tuple[str, Optional[tuple[str, ...]], str, str]]:
    """:data:`CONFIG_PARAMS` as EnergyAStar's ParamSet declares them
    (:func:`ompl_field.planner_settings.declare_params`): name -> (type, accepted values
    or None, default, what it is); the heading search's heuristics for ``heuristic``."""
    declared = declare_params("EnergyAStar", PlannerSettings, lambda _settings: None)
    out: dict[str, tuple[str, Optional[tuple[str, ...]], str, str]] = {}
    for name in CONFIG_PARAMS:
        p = declared[name]
        choices = tuple(p.range_suggestion.split(",")) if p.kind in ("int", "str") else None
        out[name] = (p.kind, HEURISTICS["heading"] if name == "heuristic" else choices, p.getValue(), p.doc)
    return out


#: :data:`CONFIG_PARAMS` with their type, accepted values (or None), default and meaning.
#: ``refine`` is seconds of continuous refinement after the search (0: none).
FIELD_PARAMS = _field_params()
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


def _field() -> tuple[str, ...]:
    from .names import FIELD_PLANNERS

    return FIELD_PLANNERS


def accepted_params(planner: str) -> list[str]:
    """The parameter names a configuration of ``planner`` (canonical name) may set."""
    if planner in _field():
        from ..planner import PAPER_BASELINES

        if planner != "EnergyAStar" and PAPER_BASELINES[planner].search == "cell":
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


def field_settings(cfg: PlannerConfig, base: PlannerSettings) -> PlannerSettings:
    """``base`` with an ompl-field configuration's parameters set as the planner's ParamSet
    sets them (``refine=0.5``: refine for 0.5 s); FieldError naming a bad one."""
    held = [base]
    declared = declare_params(cfg.planner, lambda: held[0], lambda s: held.__setitem__(0, s))
    for k, v in cfg.params:
        declared.set(k, v)
    return held[0]


def set_field_params(planner: Any, cfg: PlannerConfig) -> None:
    """Set an ompl-field planner's parameters through its ParamSet (FieldError naming a bad one)."""
    for k, v in cfg.params:
        planner.params().set(k, v)


def set_ompl_params(planner: Any, cfg: PlannerConfig) -> None:
    """Set an OMPL planner's parameters through its bound setters."""
    table = OMPL_PARAMS[cfg.planner]
    for k, v in cfg.params:
        setter, typ, _ = table[k]
        conv = {"bool": lambda s: s == "1", "int": int, "float": float}[str(typ)]
        getattr(planner, str(setter))(conv(v))
