"""``ompl-field qgis-plugin-path``: where the QGIS Processing plugin is, and what QGIS's
Python needs on its path to import this package.

The plugin (``ompl_field/qgis/ompl_field_processing``: ``metadata.txt`` with
``hasProcessingProvider=yes``) is a folder of the package's data, not a subpackage
(``ompl_field/qgis`` has no ``__init__``): its modules import ``qgis`` and run only in
QGIS's Python, as the top-level package QGIS imports a plugin as.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import EXIT_OK

__all__ = ["PLUGIN_NAME", "plugin_path", "add_parser", "run"]

#: The plugin's folder name, which is also its name for ``qgis_process plugins enable``.
PLUGIN_NAME = "ompl_field_processing"


def plugin_path() -> Path:
    """The plugin folder to copy or link into a QGIS profile's ``python/plugins``."""
    return Path(__file__).resolve().parents[1] / "qgis" / PLUGIN_NAME


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("qgis-plugin-path", help="print the QGIS Processing plugin's folder (to copy or link into "
                                                "a QGIS profile's python/plugins)")
    p.add_argument("--pythonpath", action="store_true",
                   help="print instead the site-packages folder of this installation, for QGIS's PYTHONPATH "
                        "(QGIS's Python must be the same Python version as this installation's)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import sysconfig

    print(sysconfig.get_paths()["purelib"] if args.pythonpath else plugin_path())
    return EXIT_OK
