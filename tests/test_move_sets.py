"""Larger move sets (issue 12): 8, 16 and 32 moves and the turning rule on them."""

import math

import numpy as np
import pytest

import ompl_field as of
from ompl_field import lattice as L
from ompl_field.errors import VehicleError
from ompl_field.vehicles import VEHICLES

SETS = (8, 16, 32)


def test_move_set_8_is_the_lattice_headings():
    dr, dc, ux, uy, step = L.move_set(8)
    for a, b in ((dr, L.DR), (dc, L.DC), (ux, L.UX), (uy, L.UY), (step, L.STEP)):
        assert np.array_equal(a, b)
    for a in L.move_set(16):
        with pytest.raises(ValueError):
            a[0] = 0


@pytest.mark.parametrize("n", SETS)
def test_move_sets_are_the_primitive_moves_of_the_neighbourhood_by_angle(n):
    k = {8: 1, 16: 2, 32: 3}[n]
    dr, dc, ux, uy, step = L.move_set(n)
    offs = {(int(a), int(b)) for a, b in zip(dr, dc)}
    assert len(offs) == n == len(dr)
    assert offs == {(a, b) for a in range(-k, k + 1) for b in range(-k, k + 1)
                    if (a, b) != (0, 0) and math.gcd(a, b) == 1}
    ang = np.degrees(np.arctan2(uy, ux)) % 360.0
    assert ang[0] == 0.0 and np.all(np.diff(ang) > 0)  # counter-clockwise from east
    # the unit vector and length are those of the offsets (north up: dr = -1 goes north)
    assert np.allclose(ux * step, dc, atol=1e-14) and np.allclose(uy * step, -dr, atol=1e-14)
    assert np.allclose(np.hypot(ux, uy), 1.0, atol=1e-14)
    # the 8 paper moves sit at 0, n/8, 2n/8, ... with the lattice's values bit for bit
    p = L.paper_indices(n)
    for a, b in zip((dr, dc, ux, uy, step), L.move_set(8)):
        assert np.array_equal(a[p], b)


def test_the_32_set_adds_the_16_moves_of_angle_18_34_56_72_degrees_per_quadrant():
    dr, dc, ux, uy, _ = L.move_set(32)
    new = [i for i in range(32) if max(abs(int(dr[i])), abs(int(dc[i]))) == 3]
    assert len(new) == 16
    first_quadrant = sorted(round(math.degrees(math.atan2(uy[i], ux[i])), 2) for i in new if 0 < dc[i] and dr[i] < 0)
    assert first_quadrant == [18.43, 33.69, 56.31, 71.57]


def _tables(v, s, w, n):
    return v.allowed_turns(cell_size=s, path_width=w, moves=n)


@pytest.mark.parametrize("name", list(VEHICLES))
@pytest.mark.parametrize("s", [6.0, 30.0, 90.0])
def test_restriction_to_the_paper_headings_is_design_section_4(name, s):
    v = VEHICLES[name]
    t8 = v.allowed_turns(cell_size=s, path_width=6.0)
    assert np.array_equal(_tables(v, s, 6.0, 8), t8)
    assert np.array_equal(t8, L.allowed_turn_table(v.inner_ring_m, v.outer_ring_m, s, 6.0))
    for n in (16, 32):
        p = L.paper_indices(n)
        assert np.array_equal(_tables(v, s, 6.0, n)[np.ix_(p, p)], t8)


@pytest.mark.parametrize("n", SETS)
def test_paper_figures_at_six_metres(n):
    # the ring rule (docs/architecture.md), s = w = 6: 135 deg forbidden for all six vehicles; 90 deg short
    # (between straight moves) forbidden only for the foam fire truck and the large class
    p = L.paper_indices(n)
    for name, v in VEHICLES.items():
        t = _tables(v, 6.0, 6.0, n)[np.ix_(p, p)]
        assert not t[0, 3] and not t[1, 4] and not t[0, 4]
        assert t[1, 3]  # 90 deg long radius
        assert t[0, 2] == (name not in ("foam-fire-truck", "large"))


def test_angles_and_tangents_on_the_paper_headings_are_the_lattice_ones():
    for n in (16, 32):
        p = L.paper_indices(n)
        for a in range(8):
            for b in range(8):
                assert L.move_turn_angle_deg(n, p[a], p[b]) == L.turn_angle_deg(a, b)
                assert L.move_turn_tangent(n, p[a], p[b], 6.0) == L.turn_tangent(a, b, 6.0)


def _symmetries(n):
    """Index maps of the symmetries of the square lattice (they map the move set onto itself)."""
    q = n // 4
    idx = np.arange(n)
    rot = [(idx + j * q) % n for j in range(4)]
    refl = [(-idx + j * q) % n for j in range(4)]  # reflections about the axes and the diagonals
    return rot + refl


@pytest.mark.parametrize("n", SETS)
@pytest.mark.parametrize("name", ["medium", "large", "rover-evoque"])
@pytest.mark.parametrize("s", [2.0, 6.0, 30.0])
def test_table_invariants(n, name, s):
    t = _tables(VEHICLES[name], s, 6.0, n)
    dr, dc = L.move_set(n)[:2]
    for g in _symmetries(n):
        # g is a symmetry of the move set: same offsets up to the lattice's rotation/reflection
        assert {(abs(int(dr[i])), abs(int(dc[i]))) for i in range(n)} == \
            {(abs(int(dr[g[i]])), abs(int(dc[g[i]]))) for i in range(n)}
        assert all(math.isclose(L.move_turn_angle_deg(n, g[a], g[b]), L.move_turn_angle_deg(n, a, b), abs_tol=1e-9)
                   for a in range(n) for b in range(0, n, 3))
        assert np.array_equal(t[np.ix_(g, g)], t)
    assert np.array_equal(t, t.T)  # the rule is symmetric in the two moves
    idx = np.arange(n)
    assert t[idx, idx].all()  # straight on: always
    assert not t[idx, (idx + n // 2) % n].any()  # 180 deg: never


def test_rule_is_the_polyline_turn_rule_of_the_validators():
    # the lattice table says of two consecutive moves what TurnRule.violations (the
    # validators' and the benchmark's check of any polyline) says of them
    for name in ("medium", "large"):
        v = VEHICLES[name]
        for n in (16, 32):
            rule = L.TurnRule(v, 6.0, 6.0)
            t = _tables(v, 6.0, 6.0, n)
            dr, dc = L.move_set(n)[:2]
            for a in range(n):
                for b in range(n):
                    if (a - b) % n == n // 2:
                        continue  # a U-turn has no vertex geometry to check
                    xs = np.array([0.0, dc[a], dc[a] + dc[b]]) * 6.0
                    ys = -np.array([0.0, dr[a], dr[a] + dr[b]]) * 6.0
                    assert (rule.violations(xs, ys) == 0) == t[a, b], (n, a, b)


def test_larger_cells_forbid_only_u_turns():
    for v in VEHICLES.values():
        for n in (16, 32):
            for s in (30.0, 90.0):
                t = _tables(v, s, 6.0, n)
                idx = np.arange(n)
                u = np.zeros((n, n), dtype=bool)
                u[idx, (idx + n // 2) % n] = True
                assert np.array_equal(t, ~u)


def test_moves_must_be_a_move_set_size():
    with pytest.raises(VehicleError, match="8, 16, 32"):
        of.vehicle("medium").allowed_turns(6.0, 6.0, moves=24)
    with pytest.raises(ValueError):
        L.move_set(24)


@pytest.mark.parametrize("dr,dc,want", [
    (0, 1, [(0, 0), (0, 1)]),
    (-1, 1, [(0, 0), (-1, 1)]),
    (-1, 2, [(0, 0), (0, 1), (-1, 1), (-1, 2)]),
    (-1, 3, [(0, 0), (0, 1), (-1, 2), (-1, 3)]),            # through a corner at its midpoint
    (-2, 3, [(0, 0), (0, 1), (-1, 1), (-1, 2), (-2, 2), (-2, 3)]),
])
def test_crossed_cells(dr, dc, want):
    assert L.crossed_cells(dr, dc) == want
    # the reversed move crosses the same cells backwards
    back = [(r + dr, c + dc) for r, c in L.crossed_cells(-dr, -dc)]
    assert back[::-1] == want


def test_move_table_pieces_are_subdivide_s():
    for n in SETS:
        tab = L.move_table(n)
        for m in range(n):
            xs, _ = L.subdivide(np.array([0.0, float(tab.dc[m]) * 30.0]), np.array([0.0, -float(tab.dr[m]) * 30.0]), 30.0)
            assert len(xs) - 1 == tab.pieces[m]
            cells = [tuple(x) for x in tab.cross[m, :tab.n_cross[m]]]
            assert cells == L.crossed_cells(int(tab.dr[m]), int(tab.dc[m]))


def _forbidden(v, n, s=6.0, w=6.0):
    """{angle (2 decimals): sorted squared tangent lengths in cells} of the forbidden turns but U-turns."""
    t = _tables(v, s, w, n)
    step = L.move_set(n)[4]
    out: dict = {}
    for a in range(n):
        for b in range(n):
            phi = round(L.move_turn_angle_deg(n, a, b), 2)
            if not t[a, b] and phi < 180.0:
                out.setdefault(phi, set()).add(round(float(max(step[a], step[b])) ** 2))
    return {k: sorted(v) for k, v in sorted(out.items())}


MEDIUM_16 = {135.0: [2], 153.43: [5], 161.57: [5]}
LARGE_16 = {90.0: [1], 135.0: [2], 143.13: [5], 153.43: [5], 161.57: [5]}
MEDIUM_32 = {135.0: [2], 153.43: [5], 161.57: [5, 10], 164.74: [13], 168.69: [13], 171.87: [10], 172.87: [13]}
LARGE_32 = {90.0: [1], 135.0: [2], 143.13: [5], 153.43: [5, 10], 157.38: [13], 161.57: [5, 10], 164.74: [13],
            168.69: [13], 171.87: [10], 172.87: [13]}


@pytest.mark.parametrize("name", list(VEHICLES))
def test_readme_tables_of_forbidden_turns_at_six_metres(name):
    big = name in ("large", "foam-fire-truck")
    v = VEHICLES[name]
    assert _forbidden(v, 16) == (LARGE_16 if big else MEDIUM_16)
    assert _forbidden(v, 32) == (LARGE_32 if big else MEDIUM_32)


@pytest.mark.parametrize("name", list(VEHICLES))
def test_largest_turn_per_tangent_is_the_closed_form(name):
    # README: with t >= s sqrt(2) a turn is allowed iff phi <= 2 atan(t / max(r_v + w/4, R_v - 3w/4))
    v = VEHICLES[name]
    s = w = 6.0
    rho = max(v.inner_ring_m + w / 4, v.outer_ring_m - 3 * w / 4)
    for n in (16, 32):
        t = _tables(v, s, w, n)
        step = L.move_set(n)[4]
        for a in range(n):
            for b in range(n):
                tan_len = s * float(max(step[a], step[b]))
                phi = L.move_turn_angle_deg(n, a, b)
                if tan_len > s and phi < 179.0:
                    assert t[a, b] == (phi <= 2 * math.degrees(math.atan(tan_len / rho)))


@pytest.mark.parametrize("n", SETS)
def test_move_k_reversed_is_move_k_plus_half(n):
    dr, dc, ux, uy, step = L.move_set(n)
    back = (np.arange(n) + n // 2) % n
    assert np.array_equal(dr[back], -dr) and np.array_equal(dc[back], -dc) and np.array_equal(step[back], step)
    assert np.allclose(ux[back], -ux, atol=1e-15) and np.allclose(uy[back], -uy, atol=1e-15)


@pytest.mark.parametrize("n", SETS)
def test_move_of_offset_and_of_yaw(n):
    dr, dc, ux, uy, _ = L.move_set(n)
    for k in range(n):
        assert L.move_of_offset(int(dr[k]), int(dc[k]), n) == k
        yaw = L.wrap_yaw(math.atan2(uy[k], ux[k]))
        assert L.move_of_yaw(yaw, n) == k
        if n == 8:
            assert L.heading_index(yaw) == k
    assert L.move_of_yaw(math.radians(10.0), n) is None
    with pytest.raises(ValueError):
        L.move_of_offset(0, 2, n)


def test_the_move_set_registry_is_what_every_component_accepts(monkeypatch):
    # one registry (ompl_field.move_sets): the CLI's --moves choices, and every component
    # that takes a move-set size validates it there; its properties hold for every set
    import argparse

    from ompl_field import move_sets as MS
    from ompl_field.cli import plan as cli_plan
    from ompl_field.search import field_search

    sub = argparse.ArgumentParser().add_subparsers()
    cli_plan.add_parser(sub)
    (moves_action,) = [a for a in sub.choices["plan"]._actions if "--moves" in a.option_strings]
    assert tuple(moves_action.choices) == MS.MOVE_SET_SIZES
    for n, spec in MS.MOVE_SETS.items():
        dr, dc = L.move_set(n)[:2]
        assert len(dr) == n == 1 << spec.shift and max(abs(dr).max(), abs(dc).max()) == spec.radius
        assert spec.octile == (n == MS.PAPER_MOVES)
    f = of.datasets.synthetic_field(6, 6, cell_size=30.0, seed=1)
    phys = of.Physics(f, of.vehicle("medium"))
    want = "moves must be one of 8, 16, 32, got 24"
    with pytest.raises(ValueError, match=want):
        field_search(phys, (0, 0), [(5, 5)], moves=24)
    with pytest.raises(VehicleError, match=want):
        of.vehicle("medium").allowed_turns(6.0, 6.0, moves=24)
    # a registry of other sizes is what they all accept
    monkeypatch.setattr(MS, "MOVE_SET_SIZES", (8, 16))
    with pytest.raises(ValueError, match="moves must be one of 8, 16, got 32"):
        field_search(phys, (0, 0), [(5, 5)], moves=32)
    with pytest.raises(VehicleError, match="moves must be one of 8, 16, got 32"):
        of.vehicle("medium").allowed_turns(6.0, 6.0, moves=32)
