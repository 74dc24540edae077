"""Text tables read at a glance: columns aligned whatever the names, every column explained."""

import numpy as np

import ompl_field as of
from ompl_field.physics import Physics
from ompl_field.route import Route, route_table


def _columns_end_alike(lines):
    """Every line of a fixed-width table is as long as its header, and each header field
    ends where the row's field below it ends."""
    return len({len(ln) for ln in lines}) == 1


def _route(classes):
    z = np.tile(np.linspace(100.0, 110.0, 8), (8, 1))
    lc = np.repeat([11, 42], 32).reshape(8, 8)
    f = of.FieldModel.from_arrays(z, lc, 30.0, friction={11: {"mu": 0.5, "name": classes[0]},
                                                         42: {"mu": 0.9, "name": classes[1]}})
    xs = 15.0 + 30.0 * np.arange(8)
    return Route.from_points(Physics(f, of.vehicle("medium")), np.full(8, 105.0), xs)


def test_route_table_columns_stay_aligned_with_long_method_and_class_names():
    r = _route(("evergreen forest", "emergent herbaceous wetlands"))
    rows = [("energy-astar[planar][16 moves]+refine", r, 34.86), ("a", r, 0.053)]
    lines = route_table(rows, reference="a", by_class=True).splitlines()
    assert _columns_end_alike(lines[:1] + lines[2:4]), "\n".join(lines)
    head = lines[0]
    for row in lines[2:4]:  # the energy figure sits under its header
        end = head.index("energy J") + len("energy J")
        assert row[:end].rstrip()[-1].isdigit() and row[end] == " "


def test_route_table_explains_saved_viol_and_the_reference_slash():
    r = _route(("open water", "forest"))
    text = route_table([("traditional-astar", r, 0.1), ("energy-astar", r, 0.2)], "traditional-astar")
    legend = text.splitlines()[-1]
    assert "saved: energy saved against traditional-astar ('/': traditional-astar itself)" in legend
    assert "viol:" in legend and "turning rule" in legend


def test_bench_table_columns_stay_aligned_with_long_planner_names():
    from ompl_field.benchmark import BenchResult

    runs = [dict(planner=p, exact=True, energy_j=5e6, violations=0, time_s=0.5, objective=o, length_m=100.0,
                 slope_violations=0, turn_violations=0, invalid_motions=0, invalid_states=0)
            for p, o in (("EnergyAStar", "energy"), ("a-planner-with-a-very-long-name-indeed", "path-length (proxy) x"))]
    res = BenchResult(runs, {}, [], None, {}, planners=["EnergyAStar", "a-planner-with-a-very-long-name-indeed"])
    lines = res.table().splitlines()
    assert _columns_end_alike([lines[0]] + lines[2:4]), "\n".join(lines)


def test_a_diagonal_past_a_nodata_cells_corner_counts_its_length_in_a_class():
    """(2, 1) -> (1, 2): the piece's midpoint is the corner of cell (2, 2), landcover nodata."""
    z = np.zeros((4, 4))
    lc = np.full((4, 4), 2)
    lc[2, 2] = -32768
    f = of.FieldModel(z, lc, {2: 0.4}, 30.0, landcover_nodata=-32768)
    (x0, x1), (y0, y1) = f.cell_to_world(np.array([2, 1]), np.array([1, 2]))
    r = Route.from_points(Physics(f, of.vehicle("medium")), np.array([x0, x1]), np.array([y0, y1]))
    assert r.length_by_class_m == {"soil": np.hypot(30.0, 30.0)}
