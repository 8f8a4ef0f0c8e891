"""The ``kkt`` direct path of every closed-form solve, by the compiled core.

:meth:`wbc.solvers.SafetySolver.fast_solve` is the subclass hook that every closed-form solve
of the pipeline tries first (Eq. 47, the ``kkt`` method and the QP methods' fallback, the
closed forms' two parts); the SVD null-space path runs only where it declines. Here it is the
core's ``fast_solve`` (``src/wbc_core/kkt.cpp``: the same range-space Cholesky or KKT LU, the
same :data:`~wbc.solvers.kkt.FAST_RCOND` guard). Ranks and the null-space path stay Python's,
so every decision the result reports is made by the same code.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wbc.compiled.loader import load_core
from wbc.solvers import SafetySolver


def compiled_fast_solve(
    self: SafetySolver, A: np.ndarray, b: np.ndarray, C: np.ndarray, d: np.ndarray, damping: float
) -> np.ndarray | None:
    """:meth:`SafetySolver.fast_solve` by ``_wbc_core.fast_solve`` (``None`` if declined)."""
    core: Any = load_core()
    x, _path = core.fast_solve(A, b, C.reshape(-1, A.shape[1]), d, damping)
    return None if x is None else np.asarray(x)


#: wbc solver class → its ``Compiled<Method>`` subclass (built once per class).
_classes: dict[type, type] = {}


def is_compiled(solver: SafetySolver) -> bool:
    """True if ``solver``'s ``fast_solve`` hook is the core's."""
    return type(solver) in _classes.values()


def use_compiled_fast_solve(solver: SafetySolver) -> SafetySolver:
    """``solver`` itself, its ``fast_solve`` now the core's (``RuntimeError`` without it).

    Its class becomes ``Compiled<Method>``, a subclass of its own class that overrides only
    the hook: ``method``, ``priority``, options and state are kept.
    """
    if load_core() is None:
        raise RuntimeError("the compiled core _wbc_core is not built (docs/compiled_core.md)")
    if is_compiled(solver):
        return solver
    cls = type(solver)
    compiled = _classes.get(cls)
    if compiled is None:
        namespace = {"fast_solve": compiled_fast_solve, "__doc__": cls.__doc__}
        compiled = _classes[cls] = type(f"Compiled{cls.__name__}", (cls,), namespace)
    solver.__class__ = compiled
    return solver
