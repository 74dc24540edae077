"""The ompl-field Processing plugin: QGIS imports this folder as a top-level package and
calls :func:`classFactory`.

QGIS's Python finds the ompl-field package through ``PYTHONPATH`` (see the README's
"In QGIS"); the folders named there are added here as site directories too, so that the
``.pth`` files in them run (an editable install is one). Nothing of QGIS or ompl-field is
imported until QGIS asks for the plugin.
"""

from __future__ import annotations

import os
import site
from typing import Any


def _add_site_dirs() -> None:
    """Each PYTHONPATH entry as a site directory: its ``.pth`` files processed (Python runs
    them only for site-packages, not for PYTHONPATH)."""
    for entry in os.environ.get("PYTHONPATH", "").split(os.pathsep):
        if entry and os.path.isdir(entry):
            site.addsitedir(entry)


def classFactory(iface: Any) -> Any:  # noqa: N802 (the name QGIS calls)
    """The plugin object QGIS keeps while the plugin is enabled."""
    _add_site_dirs()
    from .plugin import OmplFieldPlugin

    return OmplFieldPlugin(iface)
