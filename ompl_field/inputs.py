"""Input files read at a bounded cost: regular files only, text files up to a size limit,
JSON/TOML/YAML nesting and YAML alias expansion bounded.

Every file the tool is given (rasters, targets, friction tables, vehicle profiles,
campaign files, points files, a CRS named by a file) is first checked with ``os.stat``:
a FIFO, a device, a socket or a directory is refused before it is opened, as reading
one could block forever (a FIFO) or never end (``/dev/zero``). Text files are read up to
:data:`MAX_TEXT_BYTES`, never more than that plus one byte.
"""

from __future__ import annotations

import os
import stat
import sys
from pathlib import Path
from typing import Any, Callable, Optional, Union

__all__ = ["MAX_TEXT_BYTES", "MAX_YAML_NODES", "InputLimitError", "special_kind", "check_regular_file",
           "read_bounded", "parse_json", "parse_toml", "load_yaml", "as_real", "is_path_like"]

#: Largest text input (targets, friction table, vehicle profile, campaign or points file)
#: in bytes: 4 MiB, hundreds of times what a real one holds.
MAX_TEXT_BYTES = 4 * 1024 * 1024

#: Most nodes a YAML document may hold once its aliases are expanded (each alias counts as
#: a copy of what it refers to): bounds the work of a YAML "alias bomb".
MAX_YAML_NODES = 100_000

PathLike = Union[str, "os.PathLike[str]"]
ErrorType = Callable[[str], Exception]


class InputLimitError(ValueError):
    """A text input nested too deeply, or a YAML document that expands past
    :data:`MAX_YAML_NODES`: a ValueError, so the callers' handlers of malformed text
    report it as such."""


def special_kind(mode: int) -> Optional[str]:
    """What a file of ``st_mode`` ``mode`` is when it is not a regular file (``"a FIFO"``,
    ``"a directory"``, ...), None for a regular file."""
    if stat.S_ISREG(mode):
        return None
    for test, kind in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return kind
    return "not a regular file"  # pragma: no cover - door files and the like


def check_regular_file(path: PathLike, what: str, error: ErrorType) -> None:
    """Raise ``error(message)`` when ``path`` exists and is not a regular file (after
    symbolic links); OSError from ``os.stat`` (a missing file) propagates."""
    kind = special_kind(os.stat(path).st_mode)
    if kind is not None:
        raise error(f"{path}: the {what} is {kind}, not a regular file")


def read_bounded(path: PathLike, what: str, error: ErrorType, limit: int = MAX_TEXT_BYTES) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them: ``error(message)``
    for a special file (checked before it is opened, and again on the open descriptor) or
    one larger than ``limit``; reads at most ``limit + 1`` bytes. OSError (a missing or
    unreadable file) propagates, for the caller's own message."""
    check_regular_file(path, what, error)
    # O_NONBLOCK: should a FIFO replace the file between the check and the open, the open
    # returns at once and fstat refuses it
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    try:
        kind = special_kind(os.fstat(fd).st_mode)
        if kind is not None:
            raise error(f"{path}: the {what} is {kind}, not a regular file")
        chunks = []
        left = limit + 1
        while left > 0:
            b = os.read(fd, min(left, 1 << 20))
            if not b:
                break
            chunks.append(b)
            left -= len(b)
    finally:
        os.close(fd)
    raw = b"".join(chunks)
    if len(raw) > limit:
        raise error(f"{path}: the {what} is larger than {_size(limit)}, the limit on text inputs")
    return raw


def _size(n: int) -> str:
    return f"{n / 2 ** 20:g} MiB" if n >= 2 ** 20 else f"{n} bytes"


def _too_deep(what: str) -> InputLimitError:
    return InputLimitError(f"{what} nested too deeply (more than about {sys.getrecursionlimit()} levels)")


def parse_json(text: Union[str, bytes]) -> Any:
    """``json.loads``, with nesting too deep for the parser an :class:`InputLimitError`
    (a ValueError, as malformed JSON) instead of a RecursionError."""
    import json

    try:
        return json.loads(text)
    except RecursionError:
        raise _too_deep("JSON") from None


def parse_toml(text: str) -> dict:
    """``tomllib.loads``, with nesting too deep for the parser an :class:`InputLimitError`."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib
    try:
        return tomllib.loads(text)
    except RecursionError:
        raise _too_deep("TOML") from None


def load_yaml(text: str, max_nodes: int = MAX_YAML_NODES) -> tuple[Any, dict]:
    """``(data, lines)`` of one YAML document read with PyYAML's safe loader: the data, and
    the line (1-based) of each key path (``("problems", "A-B", "start")``, list items by
    index). The document's node tree is walked once with its aliases expanded, counting
    the nodes: past ``max_nodes`` it is refused (:class:`InputLimitError`) before any
    object is built, so an alias bomb (or an alias inside itself) costs at most
    ``max_nodes`` steps. yaml.YAMLError for malformed YAML."""
    import yaml

    loader = yaml.SafeLoader(text)
    try:
        try:
            root = loader.get_single_node()
        except RecursionError:
            raise _too_deep("YAML") from None
        lines: dict = {}
        if root is not None:
            _walk_lines(yaml, root, lines, max_nodes)
            data = loader.construct_document(root)
        else:
            data = None
    finally:
        loader.dispose()
    return data, lines


def _walk_lines(yaml: Any, root: Any, out: dict, max_nodes: int) -> None:
    """The lines of every key path under ``root`` into ``out``; iterative (no recursion
    limit), aliases expanded, at most ``max_nodes`` nodes."""
    stack: list[tuple[Any, tuple]] = [(root, ())]
    seen = 0
    while stack:
        node, keys = stack.pop()
        seen += 1
        if seen > max_nodes:
            raise InputLimitError(f"YAML expands to more than {max_nodes} nodes (its aliases repeat what they "
                                  "refer to), the limit on YAML inputs")
        children = []
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                kk = keys + (getattr(k, "value", None),)
                out[kk] = k.start_mark.line + 1
                children.append((v, kk))
        elif isinstance(node, yaml.SequenceNode):
            for i, v in enumerate(node.value):
                out[keys + (i,)] = v.start_mark.line + 1
                children.append((v, keys + (i,)))
        stack.extend(reversed(children))  # in document order, as a recursive walk


def as_real(value: Any) -> Optional[float]:
    """``value`` as a float when it is a real number (Python or NumPy ints and floats,
    anything registered as ``numbers.Real``), None otherwise; a bool (``True`` as 1) is not
    a number here."""
    import numbers

    import numpy as np

    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.integer, np.floating)):
        return None
    return float(value)


def is_path_like(value: Any) -> bool:
    """Whether ``value`` is a str or path naming something that exists in the file system."""
    if not isinstance(value, (str, Path)) or (isinstance(value, str) and ("\n" in value or len(value) > 4096)):
        return False
    try:
        return os.path.lexists(value)
    except (OSError, ValueError):
        return False
