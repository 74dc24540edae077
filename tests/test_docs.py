"""The docstrings' examples run (doctest) and the main public entries keep theirs."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import ompl_field
import ompl_field.objectives
import ompl_field.validators


def package_modules() -> list[str]:
    """Every module of the installed package (validators and objectives are mapped into
    it from their own folders, so they are walked on their own)."""
    names = []
    for pkg in (ompl_field, ompl_field.validators, ompl_field.objectives):
        names.append(pkg.__name__)
        names += [m.name for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + ".")]
    return sorted(set(names))


#: Public entries whose docstring must hold a runnable example (deleting one fails here).
MUST_HAVE_EXAMPLES = [
    "ompl_field.problem.make_setup",
    "ompl_field.planner.EnergyAStar",
    "ompl_field.terrain.FieldModel.from_arrays",
    "ompl_field.vehicles.vehicle",
    "ompl_field.vehicles.Vehicle.allowed_turns",
    "ompl_field.tours.plan_tour",
    "ompl_field.route.Route.from_setup",
    "ompl_field.benchmark.runner.run_benchmark",
    "ompl_field.lattice",
    "ompl_field.objective_kinds",
]

FLAGS = doctest.ELLIPSIS


def doctests_of(module_name: str) -> list[doctest.DocTest]:
    module = importlib.import_module(module_name)
    return [t for t in doctest.DocTestFinder().find(module) if t.examples]


@pytest.mark.parametrize("module_name", package_modules())
def test_docstring_examples_run(module_name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write files (bench.log) write them here
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    for test in doctests_of(module_name):
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {module_name}"


@pytest.mark.parametrize("qualname", MUST_HAVE_EXAMPLES)
def test_main_entries_have_examples(qualname):
    # a module's own name: some example in the module; else the entry's own docstring
    modules = package_modules()
    module_name = qualname if qualname in modules else max((m for m in modules if qualname.startswith(m + ".")),
                                                           key=len)
    names = {t.name for t in doctests_of(module_name)}
    assert (names if qualname == module_name else {qualname} & names), f"{qualname} has no doctest example"


def test_the_walk_finds_the_mapped_subpackages():
    modules = package_modules()
    assert {"ompl_field.cli.plan", "ompl_field.benchmark.runner", "ompl_field.validators.motion",
            "ompl_field.objectives.energy", "ompl_field.lattice"} <= set(modules)
