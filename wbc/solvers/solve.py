"""Entry points: :func:`make_solver` (hold it across ticks) and :func:`solve_safety_priority`.

Methods: ``"kkt"``, ``"paper"``, ``"osqp"``, ``"proxsuite"`` and ``"qpsolvers:<backend>"``.
Common options: ``priority`` (``"safety"``/``"task"``), ``rcond``, ``constraint_tol``,
``adaptive_damping`` (a :class:`~wbc.solvers.damping.AdaptiveDamping`, or ``None`` for a
constant ``ε``); the QP
methods pass any other option to their solver (e.g. ``max_iter=1``, ``time_limit=1e-6``).
"""

from __future__ import annotations

import importlib
from collections import OrderedDict
from collections.abc import Callable, Hashable

from wbc._optional import MissingDependencyError, missing_message
from wbc.errors import InvalidInputError, SolverError
from wbc.solvers.base import SafetySolver
from wbc.solvers.damping import AdaptiveDamping
from wbc.solvers.problem import SafetyProblem
from wbc.solvers.result import SafetyResult

METHODS = ("kkt", "paper", "osqp", "proxsuite", "qpsolvers:<backend>")

#: Method → (module, class). Imported on first use, so that the QP backends (the ``qp`` extra)
#: stay optional: ``kkt`` and ``paper`` need only NumPy and SciPy.
_SOLVER_CLASSES: dict[str, tuple[str, str]] = {
    "kkt": ("wbc.solvers.closed_form", "KKTSolver"),
    "paper": ("wbc.solvers.closed_form", "PaperSolver"),
    "osqp": ("wbc.solvers.osqp_solver", "OSQPSolver"),
    "proxsuite": ("wbc.solvers.proxsuite_solver", "ProxSuiteSolver"),
    "qpsolvers": ("wbc.solvers.qpsolvers_solver", "QpsolversSolver"),
}


def solver_class(method: str) -> Callable[..., SafetySolver]:
    """The solver class behind ``method`` (``"qpsolvers"`` for every ``qpsolvers:<backend>``).

    Raises:
        ValueError: unknown method, or its optional backend is not installed (the message
            names the extra to install).
    """
    if method not in _SOLVER_CLASSES:
        raise SolverError(f"unknown method {method!r}; choose from {METHODS}")
    module_name, class_name = _SOLVER_CLASSES[method]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as err:
        top = (err.name or "?").split(".")[0]
        raise SolverError(missing_message(top, f"method {method!r}")) from None
    except MissingDependencyError as err:
        raise SolverError(str(err)) from None
    return getattr(module, class_name)


#: How many solvers the function form keeps alive (least recently used are dropped).
CACHE_SIZE = 32
_cache: OrderedDict[Hashable, SafetySolver] = OrderedDict()


def make_solver(method: str = "kkt", **options: object) -> SafetySolver:
    """A solver object for ``method``; call ``.solve(problem)`` every tick.

    Raises:
        ValueError: unknown method, unknown or invalid option, backend not installed.
    """
    if not isinstance(method, str):
        raise SolverError(f"method must be a string, got {type(method).__name__}")
    options = dict(options)
    adaptive = options.pop("adaptive_damping", None)
    if adaptive is not None and not isinstance(adaptive, AdaptiveDamping):
        raise SolverError("adaptive_damping must be an AdaptiveDamping or None")
    try:
        if method.startswith("qpsolvers:"):
            backend = method.split(":", 1)[1]
            solver: SafetySolver = solver_class("qpsolvers")(backend, **options)
        elif method == "qpsolvers":
            raise SolverError(f"unknown method {method!r}; choose from {METHODS}")
        else:
            solver = solver_class(method)(**options)
    except TypeError as err:
        raise SolverError(f"invalid options for method {method!r}: {err}") from None
    solver.adaptive_damping = adaptive
    return solver


def solve_safety_priority(
    problem: SafetyProblem, method: str = "kkt", **options: object
) -> SafetyResult:
    """Solve one tick with ``method`` (see :mod:`wbc.solvers` for the failure policy).

    The solver is cached per ``(method, options, dimensions)``, so repeated calls reuse a
    live QP solver (update + warm start) exactly like a held :func:`make_solver` object.
    """
    if not isinstance(problem, SafetyProblem):
        raise InvalidInputError(f"expected a SafetyProblem, got {type(problem).__name__}")
    key = (method, _freeze(options), problem.m, problem.n)
    solver = _cache.get(key)
    if solver is None:
        solver = _cache[key] = make_solver(method, **options)
        if len(_cache) > CACHE_SIZE:
            _cache.popitem(last=False)
    else:
        _cache.move_to_end(key)
    return solver.solve(problem)


def _freeze(options: dict[str, object]) -> Hashable:
    items = []
    for name, value in sorted(options.items()):
        try:
            hash(value)
            items.append((name, value))
        except TypeError:
            items.append((name, repr(value)))
    return tuple(items)


def cached_solver_count() -> int:
    """How many solvers :func:`solve_safety_priority` keeps alive (at most :data:`CACHE_SIZE`)."""
    return len(_cache)
