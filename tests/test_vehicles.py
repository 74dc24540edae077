"""Vehicles: Tables 2-3 and the turning rule's consequences (docs/architecture.md, "The turning model")."""

import math

import numpy as np
import pytest

import ompl_field as of
from ompl_field.vehicles import path_rings, rings_from_production

SIX = ["baic-warrior", "range-rover", "rover-evoque", "antiriot-water-tank-truck", "fire-sprinkler",
       "foam-fire-truck"]


@pytest.mark.parametrize("name,rmin,rin,rout", [
    ("baic-warrior", 5.280, 2.793, 4.881),  # Table 3, column 1
    ("range-rover", 5.280, 2.443, 5.138),
    ("rover-evoque", 4.760, 2.146, 4.604),
    ("antiriot-water-tank-truck", 6.026, 2.415, 6.300),
    ("fire-sprinkler", 5.663, 2.121, 6.101),
    ("foam-fire-truck", 6.952, 3.415, 6.908),
])
def test_table3(name, rmin, rin, rout):
    v = of.vehicle(name)
    assert (v.min_turning_radius_m, v.inner_ring_m, v.outer_ring_m) == (rmin, rin, rout)


@pytest.mark.parametrize("cls,asc,desc", [("medium", 45, 50), ("large", 25, 30)])  # Table 2
def test_table2_and_cross_slope(cls, asc, desc):
    v = of.vehicle(cls)
    assert (v.max_ascent_deg, v.max_descent_deg, v.max_cross_slope_deg) == (asc, desc, 30)
    for m in v.members:
        assert of.vehicle(m).max_ascent_deg == asc


def test_paper_path_radii():
    # section 2.3.3 at s = w = 6: 90 deg short 6 m, long sqrt(72), 135 deg 12 - sqrt(72)
    s = 6.0
    assert path_rings(90, s, 6)[0] + 3 == pytest.approx(6.0)
    assert path_rings(90, s * math.sqrt(2), 6)[0] + 3 == pytest.approx(math.sqrt(72))
    rin, rout = path_rings(135, s * math.sqrt(2), 6)
    assert rin + 1.5 == pytest.approx(12 - math.sqrt(72)) and rout - 4.5 == pytest.approx(12 - math.sqrt(72))


def _turns(name):
    return of.vehicle(name).allowed_turns(cell_size=6.0, path_width=6.0)


@pytest.mark.parametrize("name", SIX + ["medium", "large"])
def test_135_and_180_forbidden_straight_and_45_allowed(name):
    t = _turns(name)
    assert t.shape == (8, 8) and t.dtype == bool
    for a in range(8):
        assert t[a, a]
        assert t[a, (a + 1) % 8] and t[a, (a - 1) % 8]  # 45 deg
        assert not t[a, (a + 3) % 8] and not t[a, (a + 5) % 8]  # 135 deg
        assert not t[a, (a + 4) % 8]  # 180 deg
        if a % 2 == 1:
            assert t[a, (a + 2) % 8]  # 90 deg long radius (diagonal to diagonal)


@pytest.mark.parametrize("name", SIX)
def test_90_short_only_foam_fire_truck(name):
    t = _turns(name)
    short90 = [t[a, (a + 2) % 8] for a in range(0, 8, 2)]
    assert all(short90) == (name != "foam-fire-truck")
    assert not any(short90) == (name == "foam-fire-truck")


U_ONLY = np.array([[(b - a) % 8 != 4 for b in range(8)] for a in range(8)])


@pytest.mark.parametrize("name,threshold", [
    ("large", 8.39), ("foam-fire-truck", 8.39),  # the large class takes the foam fire truck's inner ring
    ("medium", 7.33), ("baic-warrior", 7.33),
    ("range-rover", 6.73), ("antiriot-water-tank-truck", 6.68), ("rover-evoque", 6.22), ("fire-sprinkler", 6.18),
])
def test_turning_binds_below_these_cell_sizes(name, threshold):
    # with a 6 m path the rule forbids only U-turns from these cell sizes on (README, "Where the
    # turning rule binds"): the 135-degree turn's inner ring s (2 - sqrt 2) - w/4 reaches the
    # vehicle's inner ring last, so s* = (r_v + w/4) / (2 - sqrt 2); nothing at 30 m or 90 m
    v = of.vehicle(name)
    exact = (v.inner_ring_m + 6.0 / 4.0) / (2.0 - math.sqrt(2.0))
    assert exact == pytest.approx(threshold, abs=0.005)
    assert (v.allowed_turns(exact * (1 + 1e-9), 6.0) == U_ONLY).all()
    assert not (v.allowed_turns(exact * (1 - 1e-9), 6.0) == U_ONLY).all()
    for s in (exact * 1.5, 30.0, 90.0, 300.0):
        assert (v.allowed_turns(s, 6.0) == U_ONLY).all()


def test_class_tables():
    med, large = _turns("medium"), _turns("large")
    assert med[0, 2] and not large[0, 2]  # large class takes the foam fire truck's rings
    assert of.vehicle("large").inner_ring_m == 3.415 and of.vehicle("medium").outer_ring_m == 5.138
    assert np.array_equal(large, _turns("foam-fire-truck"))


def test_rings_from_production_hand_computed():
    # r = sqrt(5.28^2 - 2.8^2) - (1.8 + 1.5)/2 ; R = sqrt((2.8+0.8)^2 + (r+1.8)^2)
    r = math.sqrt(5.28 ** 2 - 2.8 ** 2) - 1.65
    R = math.sqrt(3.6 ** 2 + (r + 1.8) ** 2)
    rv, Rv = rings_from_production(5.28, 2.8, 1.8, 1.5, 0.8, x=0.3, y=0.2)
    assert rv == pytest.approx(r - 0.2) and Rv == pytest.approx(R + 0.3)


@pytest.mark.parametrize("kw,msg", [
    (dict(mass_kg=-5), "mass_kg must be a positive number, got -5"),
    (dict(max_ascent_deg=95), "max_ascent_deg must be in (0, 90), got 95"),
    (dict(max_descent_deg=0), "max_descent_deg must be in (0, 90), got 0"),
    (dict(max_cross_slope_deg=90), "max_cross_slope_deg must be in (0, 90), got 90"),
])
def test_impossible_vehicle_numbers(kw, msg):
    base = of.vehicle("medium").as_dict()
    base.pop("members")
    base.update(kw)
    with pytest.raises(of.VehicleError) as ei:
        of.Vehicle(**base)
    assert str(ei.value) == msg


def test_unknown_vehicle_lists_choices():
    with pytest.raises(of.VehicleError, match="unknown vehicle 'tank'; choose one of medium, large"):
        of.vehicle("tank")


def test_profile_file_with_production_parameters(tmp_path):
    p = tmp_path / "jeep.toml"
    p.write_text('name = "jeep"\nmax_ascent_deg = 35\nmax_descent_deg = 40\nmass_kg = 1800\n'
                 'r1 = 5.28\nL = 2.8\nb = 1.8\nn = 1.5\nd = 0.8\n')
    v = of.vehicle(str(p))
    assert v.name == "jeep" and v.min_turning_radius_m == 5.28
    assert v.inner_ring_m == pytest.approx(rings_from_production(5.28, 2.8, 1.8, 1.5, 0.8)[0])
    bad = tmp_path / "bad.json"
    bad.write_text('{"name": "x", "max_ascent_deg": 120, "max_descent_deg": 40, "mass_kg": 1, '
                   '"inner_ring_m": 1, "outer_ring_m": 2, "min_turning_radius_m": 3}')
    with pytest.raises(of.VehicleError, match=r"bad.json: max_ascent_deg must be in \(0, 90\), got 120"):
        of.vehicle(str(bad))
