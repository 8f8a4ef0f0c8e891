"""Finding the compiled core: imported once, a missing core warned about once.

``pip install .`` (or ``-e .``) builds it; a checkout used through ``PYTHONPATH`` alone has
none, and everything keeps working on the Python reference.
"""

from __future__ import annotations

import importlib
import warnings
from types import ModuleType

#: Name of the extension module (top level, beside ``wbc``).
CORE_MODULE = "_wbc_core"

_cache: dict[str, ModuleType | None] = {}
_warned: set[str] = set()


class CoreMissingWarning(UserWarning):
    """A caller asked for the compiled core and it is not built."""


def load_core() -> ModuleType | None:
    """The ``_wbc_core`` module, or ``None`` if it is not built (imported once)."""
    if CORE_MODULE not in _cache:
        try:
            _cache[CORE_MODULE] = importlib.import_module(CORE_MODULE)
        except ImportError:
            _cache[CORE_MODULE] = None
    return _cache[CORE_MODULE]


def core_available() -> bool:
    """True if the compiled core can be imported."""
    return load_core() is not None


def require_core(purpose: str) -> ModuleType | None:
    """The core for ``purpose``; ``None`` with one warning (per purpose) if it is missing.

    The caller then runs the Python reference: a missing core is never an error, because the
    reference computes the same thing (the differential tests of ``tests/unit/compiled``).
    """
    core = load_core()
    if core is None and purpose not in _warned:
        _warned.add(purpose)
        warnings.warn(
            f"{purpose}: the compiled core {CORE_MODULE!r} is not built, using the Python "
            "reference (build it with `pip install .`, docs/compiled_core.md)",
            CoreMissingWarning,
            stacklevel=2,
        )
    return core
