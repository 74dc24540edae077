"""The planner registry: every planner a study can run, by name (ompl-field's and the
geometric planners the ompl wheel binds), the defaults, the planners that run in the PRM
proxy experiment (:mod:`ompl_field.benchmark.proxy`), and the factory that makes one."""

from __future__ import annotations

from typing import Optional, Sequence, Union

import ompl.base as ob

from ..errors import FieldError
from ..planner import PAPER_BASELINES, EnergyAStar
from .configs import REFINED, accepted_params, parse_config, set_field_params, set_ompl_params, split_configs
from .names import ALIASES, FIELD_PLANNERS, OMPL_PLANNERS, canonical_planner, planner_names

__all__ = ["OMPL_PLANNERS", "FIELD_PLANNERS", "PROXY_PLANNERS", "DEFAULT_PLANNERS", "PLAN_PLANNERS", "ALIASES",
           "planner_names", "canonical_planner", "planner_rows", "check_planners", "make_planner", "base_planner"]

#: Planners that run in the proxy experiment (see :mod:`ompl_field.benchmark.proxy`), with the reason.
PROXY_PLANNERS = {n: "PRM's solution thread deadlocks with Python objectives on the ompl 2.0.1 wheel; "
                     "planned with OMPL's path-length objective and scored for energy afterwards"
                  for n in ("PRM", "PRMstar") if n in OMPL_PLANNERS}
#: What ``bench`` runs by default: EnergyAStar as the pure lattice planner and refined as
#: ``plan`` refines it (:data:`ompl_field.benchmark.configs.REFINED`), each under its own
#: name, beside OMPL's asymptotically optimal planners.
DEFAULT_PLANNERS = ("EnergyAStar", REFINED, "RRTstar", "InformedRRTstar", "BITstar", "FMT", "PRMstar")


#: The planners ``plan`` (and ``demo``) run: the lattice planners, which return the optimum
#: of their objective on the lattice; ``bench`` runs every planner of :func:`planner_names`.
PLAN_PLANNERS = FIELD_PLANNERS


def planner_rows() -> list:
    """What ``ompl-field planners`` lists: name, aliases, source, the commands that run it,
    the parameters a configuration ``NAME[param=value,...]`` may set, note."""
    rows = []
    for n in planner_names():
        rows.append({"name": n, "aliases": [a for a, c in ALIASES.items() if c == n],
                     "source": "ompl-field" if n in FIELD_PLANNERS else "ompl",
                     "commands": ["plan", "bench"] if n in PLAN_PLANNERS else ["bench"],
                     "params": accepted_params(n), "note": PROXY_PLANNERS.get(n, "")})
    return rows


def check_planners(names: Union[str, Sequence[str]]) -> list:
    """Validated, de-duplicated planner configurations (``NAME`` or ``NAME[param=value,...]``,
    see :mod:`ompl_field.benchmark.configs`; a comma-separated string or a list), as
    their canonical names."""
    if isinstance(names, str):
        names = split_configs(names)
    names = list(dict.fromkeys(str(n).strip() for n in names if str(n).strip()))
    if not names:
        raise FieldError("no planners given; choose from " + ", ".join(planner_names()))
    bad = [n.split("[", 1)[0].strip() for n in names if parse_config_planner(n) is None]
    if bad:
        raise FieldError(f"unknown planner{'s' if len(bad) > 1 else ''} {', '.join(map(repr, bad))}; "
                         f"valid: {', '.join(planner_names())}")
    # a known planner with a bad parameter or value: parse_config's message names it
    return list(dict.fromkeys(parse_config(n).name for n in names))


def parse_config_planner(text: str) -> Optional[str]:
    """The canonical planner name of configuration ``text``, None when it names none."""
    try:
        return canonical_planner(str(text).split("[", 1)[0].strip())
    except FieldError:
        return None


def base_planner(config: str) -> str:
    """The planner a configuration name runs (``RRTstar`` of ``RRTstar[range=2000]``)."""
    return parse_config(config).planner


def make_planner(name: str, si: ob.SpaceInformation) -> ob.Planner:
    """The planner of configuration ``name``, its parameters set, named ``name``."""
    cfg = parse_config(name)
    # ompl-field's planners build their lattice inside every timed run (no caches), as
    # OMPL's planners build their roadmaps and trees
    if cfg.planner == "EnergyAStar" or cfg.planner in PAPER_BASELINES:
        planner = EnergyAStar(si, PAPER_BASELINES.get(cfg.planner), name=cfg.name, reuse_lattice=False)
        set_field_params(planner, cfg)
        return planner
    p = OMPL_PLANNERS[cfg.planner](si)
    set_ompl_params(p, cfg)
    if cfg.params:
        p.setName(cfg.name)
    return p
