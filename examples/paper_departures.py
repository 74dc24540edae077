"""Where ompl-field departs from the paper, each departure measured (README, "Departures
from the paper"): on EnergyAStar's routes A -> B, D -> F and F -> H of the demo, for the
medium and the large vehicle.

- energy: ours ``V m g max(0, mu d + dz)`` (eq. 6-8 times the 3-D length) against the
  literal eq. 4, ``Cost`` times the planar distance, ``V m g d (mu cos(a) + sin(a))``
  (the ratio is ``1 / cos(a)`` per move), and against a reading that recovers energy
  downhill (no clamp at 0);
- the masses: the bound the paper's Table 4 puts on the vehicle's mass under this model;
- ``mu`` of "without landcover" (Table 4b): the median of Table 1, 0.5; the paper's
  search for (b) with 0.4, 0.5 and 0.9, each route scored by the full model;
- the standing-slope check: moves it alone refuses, and the routes' energy without it;
- diagonal moves between two impassable cells: how many the lattice allows (none since
  the corner-cutting rule), and the routes' energy without them.

Prints one JSON object per measurement.

    python examples/paper_departures.py [--cell-size 90]
"""

from __future__ import annotations

import math

import numpy as np

from _common import demo, emit, parser
import ompl_field as of
from ompl_field._paper_search import paper_search
from ompl_field.lattice import DC, DR, heading_of_offset
from ompl_field.physics import Physics, v_theta
from ompl_field.search import lattice_search

PAIRS = [("A", "B"), ("D", "F"), ("F", "H")]
G = 9.80665
#: Table 4 of the paper (medium vehicle, A -> B): length, soil and bush lengths (m), energy (J).
TABLE4 = {"a": (3397.3, 811.4, 2292.7, 4.25e7), "b": (3513.1, 843.1, 2424.3, 4.21e7),
          "c": (4464.8, 2030.6, 2134.7, 3.15e7)}


class WithoutStance(Physics):
    """The physics without the standing-slope check (the hook the lattice build and the
    start's headings call; passability and the move's own slopes stay)."""

    def _state_ok_cells(self, row, col, ux, uy):
        return np.ones(np.broadcast(row, col, ux).shape, dtype=bool)


def search(phys, cost, a, b, table):
    lat = phys.lattice("energy")
    res = lattice_search(cost, a, [b], cell_size=phys.field.cell_size, z=phys.field.z_filled, allowed=table,
                         h_a=lat.h_a, h_b=lat.h_b, start_allowed=phys.start_headings(a))
    return res.costs[0], res.paths[0]


def squeezes(field, cost):
    """(8, rows, cols) bool: allowed diagonal moves whose two side cells are both impassable."""
    P = field.passable
    rows, cols = P.shape
    rr, cc = np.mgrid[0:rows, 0:cols]
    out = np.zeros(cost.shape, dtype=bool)
    for k in (1, 3, 5, 7):
        r1, c1 = rr + DR[k], cc + DC[k]
        inside = (r1 >= 0) & (r1 < rows) & (c1 >= 0) & (c1 < cols)
        r1, c1 = np.clip(r1, 0, rows - 1), np.clip(c1, 0, cols - 1)
        out[k] = inside & ~P[r1, cc] & ~P[rr, c1] & np.isfinite(cost[k])
    return out


def main():
    args = parser(__doc__, "departures").parse_args()
    field, pts = demo(args.cell_size)
    cells = {n: field.world_to_cell(*p) for n, p in pts.items()}
    emit({"departure": "mass", "note": "E >= m g (sum mu_i d_i + z_B - z_A); unlisted classes at mu >= 0.1",
          **{f"table4{row}_max_kg_if_B_not_below_A": e / (G * (0.4 * soil + 0.9 * bush + 0.1 * (n - soil - bush)))
             for row, (n, soil, bush, e) in TABLE4.items()},
          "default_medium_kg": of.vehicle("medium").mass_kg})
    emit({"departure": "energy-3d-length", "ratio_vs_literal_eq4_at_deg": {
        str(a): 1.0 / math.cos(math.radians(a)) for a in (10, 25, 30, 45)}})
    for vname in ("medium", "large"):
        veh = of.vehicle(vname)
        phys = Physics(field, veh)
        table = veh.allowed_turns(field.cell_size, 6.0)
        cost = phys.lattice("energy").cost
        free = WithoutStance(field, veh)._build_lattice("energy", True, None).cost
        sq = squeezes(field, cost)
        no_sq = np.where(sq, np.inf, cost)
        stance_only = int((np.isfinite(free) & ~np.isfinite(cost)).sum())
        for a, b in PAIRS:
            e, (r, c, _) = search(phys, cost, cells[a], cells[b], table)
            xs, ys = field.cell_to_world(r, c)
            p = phys.pieces(xs, ys)
            al = np.radians(p.alpha_deg)
            v = v_theta(p.theta_deg) * phys.weight
            literal = float(np.sum(v * np.maximum(0.0, p.d * (p.mu * np.cos(al) + np.sin(al)))))
            recovered = float(np.sum(v * (p.mu * p.d + p.dz)))
            e_free, _ = search(WithoutStance(field, veh), free, cells[a], cells[b], table)
            e_sq, _ = search(phys, no_sq, cells[a], cells[b], table)
            emit({"departure": "per-route", "vehicle": vname, "pair": a + b, "energy_j": e,
                  "vs_literal_eq4_pct": 100 * (e / literal - 1),
                  "vs_recovering_downhill_pct": 100 * (e / recovered - 1),
                  "clamped_length_share_pct": 100 * float(p.d[p.mu * p.d + p.dz < 0].sum() / p.d.sum()),
                  "standing_check_costs_pct": 100 * (e / e_free - 1),
                  "squeezes_on_route": int(sum(sq[k, i, j] for k, i, j in zip(_heads(r, c), r[:-1], c[:-1]))),
                  "without_squeezes_pct": 100 * (e_sq / e - 1)})
        emit({"departure": "lattice", "vehicle": vname, "cell_size_m": field.cell_size,
              "moves": int(np.isfinite(cost).sum()), "refused_by_standing_check_only": stance_only,
              "diagonal_squeezes_allowed": int(sq.sum())})
    # mu of "without landcover": the paper's search for Table 4b with three coefficients
    veh = of.vehicle("medium")
    full = Physics(field, veh)
    table = veh.allowed_turns(field.cell_size, 6.0)
    for mu in (0.4, 0.5, 0.9):
        ph = Physics(field, veh, uniform_mu=mu)
        res = paper_search(ph.lattice("energy-no-landcover").cost, cells["A"], cells["B"], cell_size=field.cell_size,
                           allowed=table, heuristic="paper", start_allowed=ph.start_headings(cells["A"]))
        r, c, _ = res.paths[0]
        xs, ys = field.cell_to_world(r, c)
        emit({"departure": "uniform-mu", "mu": mu, "pair": "AB", "energy_j": full.cost(xs, ys, "energy"),
              "length_m": float(full.pieces(xs, ys).d.sum())})


def _heads(r, c):
    return [heading_of_offset(r1 - r0, c1 - c0) for r0, c0, r1, c1 in zip(r[:-1], c[:-1], r[1:], c[1:])]


if __name__ == "__main__":
    main()
