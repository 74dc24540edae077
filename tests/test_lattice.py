"""Lattice conventions and the objective registry are defined once (issue 10): every
component uses the same arrays, tables and records, and the public entries agree."""

import math

import numpy as np
import pytest

import ompl_field as of
from ompl_field import (_astar_kernel, lattice, objective_kinds, objectives, physics, problem, search, validators,
                        vehicles)
from ompl_field.lattice import DC, DR, STEP, UX, UY
from ompl_field.objective_kinds import OBJECTIVE_KINDS, objective_kind


def test_one_definition_everywhere():
    # the kernel compiles the lattice's arrays in; the old import paths are re-exports, not copies
    assert _astar_kernel.DR is DR and _astar_kernel.DC is DC and _astar_kernel.STEP is STEP
    assert physics.DR is DR and physics.DC is DC and physics.UX is UX and physics.UY is UY and physics.STEP is STEP
    assert validators.TurnRule is lattice.TurnRule
    assert validators.turning.heading_index is lattice.heading_index
    assert problem.lattice_yaw is lattice.lattice_yaw and problem.wrap_yaw is lattice.wrap_yaw
    assert vehicles.path_rings is lattice.path_rings and vehicles.turn_allowed is lattice.turn_allowed
    assert physics.OBJECTIVES is objective_kinds.OBJECTIVES and of.OBJECTIVES == tuple(OBJECTIVE_KINDS)
    with pytest.raises(ValueError):
        DR[0] = 5  # conventions are read-only


def test_headings_offsets_and_yaws_agree():
    for k in range(8):
        # x east = +col, y north = -row; the unit vector and the offset point the same way
        assert (UX[k], UY[k]) == pytest.approx((DC[k] / STEP[k], -DR[k] / STEP[k]), abs=1e-15)
        assert STEP[k] == math.hypot(DR[k], DC[k])
        yaw = lattice.lattice_yaw(k)
        assert -math.pi <= yaw < math.pi
        assert lattice.heading_index(yaw) == k
        assert lattice.heading_of_offset(DR[k], DC[k]) == k
        assert lattice.HEADING_NAMES[k] == ("E", "NE", "N", "NW", "W", "SW", "S", "SE")[k]
    assert lattice.wrap_yaw(math.pi) == -math.pi  # due west, in SO2's range
    assert lattice.heading_index(0.3) is None
    with pytest.raises(ValueError):
        lattice.heading_of_offset(2, 0)


def test_turn_table_is_the_vehicles_and_the_rules():
    for name, v in of.VEHICLES.items():
        table = v.allowed_turns(6.0, 6.0)
        assert np.array_equal(table, lattice.allowed_turn_table(v.inner_ring_m, v.outer_ring_m, 6.0, 6.0))
        assert np.array_equal(table, lattice.TurnRule(v, 6.0, 6.0).table), name
        assert not table[np.arange(8), (np.arange(8) + 4) % 8].any()  # never reverse


def test_start_headings_are_the_stances_at_the_cell():
    f = of.datasets.synthetic_field(15, 15, cell_size=30.0, seed=3, relief_m=600.0)
    phys = of.Physics(f, of.vehicle("large"))
    seen = set()
    for r, c in np.ndindex(f.shape):
        ok = phys.start_headings((r, c))
        assert ok.shape == (8,) and ok.dtype == bool
        x, y = f.cell_to_world(r, c)
        want = [phys.state_ok(float(x), float(y), lattice.lattice_yaw(k)) for k in range(8)]
        assert ok.tolist() == want
        seen.add(int(ok.sum()))
    assert len(seen) > 2  # cells where the large vehicle may stand in every, some and no heading


def test_registry_drives_physics_and_objectives():
    f = of.datasets.synthetic_field(10, 10, cell_size=30.0, seed=1)
    cells = np.argwhere(f.passable)
    ss = of.make_setup(f, "medium", f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1]))
    phys = ss.field_problem.physics
    for name, k in OBJECTIVE_KINDS.items():
        cls = problem.OBJECTIVE_CLASSES[name]
        assert cls.__name__ == k.ompl_class and cls.kind == name and cls.unit == k.unit
        obj = cls(ss.getSpaceInformation(), phys)
        assert obj.isSymmetric() == k.symmetric
        assert not cls(ss.getSpaceInformation(), phys, dubins=True).isSymmetric()
        h_a, h_b = phys.heuristic_params(name)
        assert (h_b > 0) == k.heuristic_climb and (h_a == 1.0) == (k.heuristic_mu is None)
    assert objective_kinds.ENERGY_KINDS == tuple(n for n, k in OBJECTIVE_KINDS.items() if k.move_cost == "energy")
    with pytest.raises(ValueError, match="objective must be one of energy, energy-no-landcover"):
        objective_kind("joules")
    with pytest.raises(ValueError, match="got 'joules'"):
        phys.cost([0.0, 30.0], [0.0, 0.0], "joules")


def test_field_problem_names_the_setups_objects():
    f = of.datasets.synthetic_field(10, 10, cell_size=30.0, seed=2)
    cells = np.argwhere(f.passable)
    ss = of.make_setup(f, "medium", f.cell_to_world(*cells[0]), f.cell_to_world(*cells[-1]), objective="planar")
    prob = ss.field_problem
    assert isinstance(prob.validity_checker, validators.FieldStateValidityChecker)
    assert isinstance(prob.motion_validator, validators.FieldMotionValidator)
    assert isinstance(prob.optimization_objective, objectives.PlanarDistanceObjective)
    assert prob.goal.getStateCount() == 8 and of.problem_of(prob.space_information) is prob
    assert not hasattr(ss, "_of_refs")


def test_field_search_is_what_the_planner_and_the_tours_run():
    f = of.datasets.synthetic_field(14, 14, cell_size=30.0, seed=4, relief_m=60.0)
    cells = [tuple(map(int, c)) for c in np.argwhere(f.passable)]
    a, b, c = cells[0], cells[len(cells) // 2], cells[-1]
    ss = of.make_setup(f, "large", f.cell_to_world(*a), f.cell_to_world(*c))
    planner = of.EnergyAStar(ss.getSpaceInformation())
    ss.setPlanner(planner)
    ss.solve(30.0)
    res = search.field_search(of.Physics(f, of.vehicle("large")), a, [c])
    assert res.costs[0] == pytest.approx(planner.lattice_cost, rel=1e-12)
    assert {"lattice_built", "lattice_s"} <= set(res.extra)
    legs = of.leg_matrix(f, "large", {"A": f.cell_to_world(*a), "B": f.cell_to_world(*b), "C": f.cell_to_world(*c)})
    multi = search.field_search(of.Physics(f, of.vehicle("large")), a, [b, c], heuristic="none")
    assert legs.costs[0, 1:] == pytest.approx(multi.costs, rel=1e-12)
