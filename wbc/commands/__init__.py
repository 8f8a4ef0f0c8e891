"""Sub-commands of the ``wbc`` CLI; each module defines ``register(subparsers)``.

Shared here: :func:`plain` (docstrings as plain-text help) and the output-path checks that
every command runs *before* it starts work, so that a bad ``--out`` fails in a second with
one line instead of after a whole simulation, and leaves nothing half-written.
"""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

from wbc.errors import InvalidInputError

_ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")  # :func:`wbc.load_robot` -> wbc.load_robot


def plain(text: str | None) -> str:
    """A reST docstring as plain text for ``--help``: roles and double backquotes removed."""
    text = _ROLE.sub(lambda m: m.group(1), text or "")
    return text.replace("``", "").strip()


def _writable_ancestor(path: Path, what: str, shown: Path | None = None) -> None:
    """``ValueError`` unless ``path``'s first existing ancestor is a folder we can write in."""
    # abspath folds "missing/.." lexically, as the later mkdir/open will see it.
    probe, path = Path(os.path.abspath(path)), shown or path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise InvalidInputError(f"{what} {path}: {probe} is a file, not a folder")
    try:  # a real probe (os.access says yes to root even on a read-only mount)
        with tempfile.TemporaryFile(dir=probe):
            pass
    except OSError as err:
        raise InvalidInputError(
            f"{what} {path}: cannot write in {probe} ({err.strerror})"
        ) from None


def check_output_dir(path: str | Path, what: str = "output folder") -> Path:
    """Check that ``path`` is (or can be created as) a writable folder; create nothing."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InvalidInputError(f"{what} {path} is a file, not a folder")
    _writable_ancestor(path, what)
    return path


def check_output_file(
    path: str | Path, what: str = "output file", suffixes: tuple[str, ...] = ()
) -> Path:
    """Check that ``path`` can be written as a file (its folder may not exist yet)."""
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise InvalidInputError(f"{what} {path} must end in {' or '.join(suffixes)}")
    if path.is_dir():
        raise InvalidInputError(f"{what} {path} is a folder, not a file")
    _writable_ancestor(path.parent, what, shown=path)
    return path
