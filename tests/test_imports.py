"""The import graph points one way (issue 10): the library never imports the command line
or the benchmark package, and the package's top-level modules import each other without
a cycle. Imports are read from the source with ``ast``: module-level and deferred
(inside functions) alike, but not those under ``if TYPE_CHECKING:``, which never run."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: source folder -> the package it is installed as (pyproject's package-dir)
SOURCES = {"ompl_field": "ompl_field", "validators": "ompl_field.validators", "objectives": "ompl_field.objectives"}


def package_modules() -> dict[str, tuple[Path, bool]]:
    """Every module of the installed package: name -> (source file, is a package)."""
    out = {}
    for folder, package in SOURCES.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            parts = list(path.relative_to(ROOT / folder).with_suffix("").parts)
            is_pkg = parts[-1] == "__init__"
            out[".".join([package, *(parts[:-1] if is_pkg else parts)])] = (path, is_pkg)
    return out


def _type_checking_only(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def imported_names(name: str, path: Path, is_pkg: bool) -> set[str]:
    """Dotted names a module imports when it runs: ``import a.b`` gives ``a.b``;
    ``from .x import y`` gives ``<package>.x`` and ``<package>.x.y`` (y may be a module)."""
    package = name if is_pkg else name.rpartition(".")[0]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _type_checking_only(child):
                for stmt in child.orelse:
                    visit_one(stmt)
            else:
                visit_one(child)

    def visit_one(node: ast.AST) -> None:
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.add(module)
            found.update(f"{module}.{a.name}" for a in node.names)
        else:
            visit(node)

    visit(ast.parse(path.read_text(encoding="utf-8"), str(path)))
    return found


def unit(module: str) -> str:
    """The top-level unit a module belongs to: ``ompl_field.cli.plan`` -> ``ompl_field.cli``."""
    return ".".join(module.split(".")[:2])


def import_graph() -> dict[str, set[str]]:
    """module -> the package modules it imports (the root package ``ompl_field`` left out:
    its ``__init__`` imports its names lazily, on first use)."""
    mods = package_modules()
    return {name: {m for m in imported_names(name, path, is_pkg) if m in mods and m != "ompl_field"} - {name}
            for name, (path, is_pkg) in mods.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str]:
    """One cycle of ``graph`` as ``[a, b, ..., a]``, or [] when it has none."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def walk(v: str) -> list[str]:
        state[v] = 1
        path.append(v)
        for w in sorted(graph.get(v, ())):
            if state.get(w) == 1:
                return path[path.index(w):] + [w]
            if w not in state:
                found = walk(w)
                if found:
                    return found
        state[v] = 2
        path.pop()
        return []

    for v in sorted(graph):
        if v not in state:
            found = walk(v)
            if found:
                return found
    return []


def test_the_parser_sees_the_imports():
    graph = import_graph()
    assert {"ompl_field.cli", "ompl_field.benchmark.runner", "ompl_field.validators.motion",
            "ompl_field.objectives.base"} <= set(graph)
    assert "ompl_field.search" in graph["ompl_field.planner"]                 # module level
    assert "ompl_field.export" in graph["ompl_field.tours"]                   # inside a method
    assert "ompl_field.validators.motion" in graph["ompl_field.objectives.base"]  # absolute
    assert "ompl_field.terrain" not in graph["ompl_field._rasterio_io"]       # TYPE_CHECKING only
    assert {"ompl_field.cli.plan", "ompl_field.cli._common"} <= graph["ompl_field.cli"]  # from . import x


def test_find_cycle_finds_one():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "d": {"a", "c"}}) == []


@pytest.mark.parametrize("upper", ["ompl_field.cli", "ompl_field.benchmark", "ompl_field.serve"])
def test_no_upward_import(upper):
    # the command line sits on top of everything, the benchmark package on top of the library;
    # the route service (the serve extra) beside the command line, on top of both (it serves
    # plan's planner configurations): only the command line imports it
    allowed = {"ompl_field.cli": ("ompl_field.cli",),
               "ompl_field.benchmark": ("ompl_field.cli", "ompl_field.benchmark", "ompl_field.serve"),
               "ompl_field.serve": ("ompl_field.cli", "ompl_field.serve")}[upper]
    bad = sorted(f"{m} imports {d}" for m, deps in import_graph().items() if unit(m) not in allowed
                 for d in deps if unit(d) == upper)
    assert bad == []


def test_no_cycle_among_top_level_modules():
    units: dict[str, set[str]] = {}
    for m, deps in import_graph().items():
        units.setdefault(unit(m), set()).update(unit(d) for d in deps if unit(d) != unit(m))
    assert len(units) > 20
    assert find_cycle(units) == []
