"""Third-party messages on the command line: GDAL's and PROJ's own lines (through GDAL's
default error handler), rasterio's and Dask's log records and Python warnings
(rasterio's ``NotGeoreferencedWarning``) are not printed beside the command's line. They
are kept and folded into the error line when the command fails, or with ``-v`` shown as
they come (``ompl-field: rasterio._env: ...``).

GDAL's handler writes to ``$CPL_LOG`` when it is set: the command line sets it to the null
device (unless ``-v``, or the user set it); the errors GDAL reports that way reach the
command as rasterio's exceptions, whose messages the command's own line names.
"""

from __future__ import annotations

import logging
import os
import warnings
from typing import Any, Optional

__all__ = ["capture_third_party", "folded"]

#: At most this many kept messages are folded into an error line, each cut to this length.
MAX_FOLDED, MAX_CHARS = 3, 200

_kept: list = []


class _Keep(logging.Filter):
    """On the handler: records of loggers outside ``ompl_field`` are kept, not printed."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.name == "ompl_field" or record.name.startswith("ompl_field."):
            return True
        _keep(f"{record.name.split('.')[0]}: {record.getMessage()}")
        return False


def _keep(text: str) -> None:
    text = " ".join(text.split())
    if text and text not in _kept:
        _kept.append(text)


def _show_warning(message: Any, category: Any, filename: str, lineno: int, file: Any = None,
                  line: Optional[str] = None) -> None:
    _keep(f"{getattr(category, '__name__', 'Warning')}: {message}")


#: Set beside ``CPL_LOG`` when the command line set it (not the user): ``-v`` then unsets it,
#: also in a later command of the same process or a child that inherited the environment.
_OURS = "OMPL_FIELD_CPL_LOG_SET"


def capture_third_party(verbose: bool) -> None:
    """Keep third-party messages (see the module docstring); with ``verbose`` they are shown."""
    if verbose:
        if os.environ.get(_OURS) == "1":  # an earlier command of this process (main() in a script) set it
            os.environ.pop("CPL_LOG", None)
            os.environ.pop(_OURS, None)
        logging.captureWarnings(True)  # as log lines, "py.warnings: ..."
        return
    if "CPL_LOG" not in os.environ:
        os.environ["CPL_LOG"] = os.devnull
        os.environ[_OURS] = "1"
    warnings.showwarning = _show_warning
    for h in logging.getLogger().handlers:
        if not any(isinstance(f, _Keep) for f in h.filters):
            h.addFilter(_Keep())


def folded() -> str:
    """The kept messages as a suffix of an error line ("" when there are none)."""
    if not _kept:
        return ""
    parts = [t if len(t) <= MAX_CHARS else t[:MAX_CHARS - 3] + "..." for t in _kept[-MAX_FOLDED:]]
    return f" [{'; '.join(parts)}]"
