"""A planner's declared parameters, with the interface of OMPL's ``ompl::base::ParamSet``.

OMPL's planners declare their parameters in their constructor
(``declareParam<double>("range", this, &RRT::setRange, &RRT::getRange)``); the planner's
``params()`` then lists and sets them by name as text, and ``ompl.tools.Benchmark`` logs
each one as a ``name = value`` line among the planner's common properties. The ompl 2.0.1
wheel binds neither ``ParamSet`` nor ``declareParam`` (``Planner.params()`` raises
``TypeError: Unable to convert function return value``), and ``params()`` is not virtual in
C++, so a Python planner cannot reach the set OMPL's Benchmark reads. :class:`ParamSet` is
that set on the Python side: ompl-field's planners return it from ``params()``, and the
benchmark's log writer (:func:`ompl_field.benchmark.sqlite.save_log`) records its values
where OMPL records a C++ planner's. (A Python planner keeps OMPL's ``printSettings``:
Benchmark calls the C++ one with a stream, and a Python override of it makes
``Benchmark.benchmark`` fail with ``std::bad_cast``.)

Values are text as OMPL gives them: booleans ``0`` / ``1`` (``true`` / ``false`` accepted
when setting), numbers as C++ streams print them (6 significant digits).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Callable, Iterator, Literal, Mapping, Optional

from .errors import FieldError

__all__ = ["Param", "ParamSet", "ParamKind", "param_text", "parse_param"]

log = logging.getLogger("ompl_field")

#: the C++ types OMPL declares parameters with, by their Python names
ParamKind = Literal["bool", "int", "float", "str"]

Value = bool | int | float | str


def param_text(value: Value) -> str:
    """``value`` as OMPL writes a parameter's value: ``0`` / ``1`` for booleans, numbers
    with 6 significant digits (``std::ostream``'s default), text as it is."""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return "inf" if value == math.inf else f"{value:g}"
    return str(value)


def parse_param(kind: ParamKind, text: str, name: str) -> Value:
    """The value of parameter ``name`` of type ``kind`` written ``text``; FieldError naming
    the parameter and the text when it is not one."""
    t = str(text).strip()
    if kind == "bool":
        low = t.lower()
        if low in ("1", "true"):
            return True
        if low in ("0", "false"):
            return False
        raise FieldError(f"parameter {name} must be 0 or 1 (or true/false), got {t!r}")
    if kind == "int":
        try:
            return int(t)
        except ValueError:
            raise FieldError(f"parameter {name} must be an integer, got {t!r}") from None
    if kind == "float":
        try:
            return float(t)
        except ValueError:
            raise FieldError(f"parameter {name} must be a number, got {t!r}") from None
    return t


@dataclass(frozen=True)
class Param:
    """One declared parameter (OMPL's ``GenericParam``): its name, type, what values it
    takes (``range_suggestion``, OMPL's text: ``"8,16,32"``, ``"0.:1.:10."``), and the
    functions that read and change it on its planner."""

    name: str
    kind: ParamKind
    getter: Callable[[], Value]
    setter: Callable[[Value], None]
    range_suggestion: str = ""
    doc: str = ""

    def getName(self) -> str:
        return self.name

    def getValue(self) -> str:
        return param_text(self.getter())

    def setValue(self, text: str) -> None:
        """Set the parameter from its text; FieldError when the text is not a valid value."""
        self.setter(parse_param(self.kind, text, self.name))

    def getRangeSuggestion(self) -> str:
        return self.range_suggestion


class ParamSet:
    """A planner's parameters by name (OMPL's ``ParamSet``): ``getParamNames()``,
    ``getParams()`` (name -> value text), ``setParam(name, text)`` (False when the name is
    unknown or the value invalid, with a warning, as OMPL does; :meth:`set` raises instead)."""

    def __init__(self, owner: str = "") -> None:
        self.owner = owner
        self._params: dict[str, Param] = {}

    def declare(self, param: Param) -> None:
        """Add ``param`` (OMPL's ``declareParam``); a name is declared once."""
        if param.name in self._params:
            raise FieldError(f"parameter {param.name} is declared twice")
        self._params[param.name] = param

    def hasParam(self, name: str) -> bool:
        return name in self._params

    def __contains__(self, name: object) -> bool:
        return name in self._params

    def __len__(self) -> int:
        return len(self._params)

    def size(self) -> int:
        return len(self._params)

    def __iter__(self) -> Iterator[str]:
        return iter(self.getParamNames())

    def __getitem__(self, name: str) -> Param:
        try:
            return self._params[name]
        except KeyError:
            raise FieldError(self._unknown(name)) from None

    def _unknown(self, name: str) -> str:
        return (f"{self.owner or 'the planner'} has no parameter {name!r}; declared: "
                f"{', '.join(self.getParamNames()) or 'none'}")

    def getParamNames(self) -> list[str]:
        """The declared names, sorted (as OMPL's ``std::map`` keeps them)."""
        return sorted(self._params)

    def getParamValues(self) -> list[str]:
        return [self._params[n].getValue() for n in self.getParamNames()]

    def getParams(self) -> dict[str, str]:
        """Every parameter's value as text, by name (what a Benchmark log records)."""
        return {n: self._params[n].getValue() for n in self.getParamNames()}

    def getParam(self, name: str) -> str:
        """Parameter ``name``'s value as text; FieldError when no such parameter is declared."""
        return self[name].getValue()

    def set(self, name: str, text: str) -> None:
        """Set parameter ``name`` from its text; FieldError naming what is wrong."""
        param = self[name]
        try:
            param.setValue(text)
        except FieldError as exc:
            raise FieldError(f"{self.owner + ' ' if self.owner else ''}{exc}") from None

    def setParam(self, name: str, text: str) -> bool:
        """Set parameter ``name`` from its text: True when set; False, with a warning on the
        ``ompl_field`` logger, when the name is unknown or the value invalid (OMPL's
        ``ParamSet::setParam``)."""
        try:
            self.set(name, text)
        except FieldError as exc:
            log.warning("%s", exc)
            return False
        return True

    def setParams(self, values: Mapping[str, str], ignoreUnknown: bool = False) -> bool:
        """Set several parameters; True when every one was set (with ``ignoreUnknown`` the
        undeclared names are skipped)."""
        ok = True
        for name, text in values.items():
            if ignoreUnknown and name not in self._params:
                continue
            ok = self.setParam(name, text) and ok
        return ok

    def print(self) -> str:
        """One ``name = value`` line per parameter, as OMPL's ``ParamSet::print``."""
        return "".join(f"{n} = {v}\n" for n, v in self.getParams().items())

    def get(self, name: str) -> Optional[Param]:
        return self._params.get(name)
