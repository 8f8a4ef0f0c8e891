"""Entry points: :func:`make_solver` (hold it across ticks) and :func:`solve_safety_priority`.

Methods: ``"kkt"``, ``"paper"``, ``"osqp"``, ``"proxsuite"`` and ``"qpsolvers:<backend>"``.
Common options: ``priority`` (``"safety"``/``"task"``), ``rcond``, ``constraint_tol``; the QP
methods pass any other option to their solver (e.g. ``max_iter=1``, ``time_limit=1e-6``).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Hashable

from wbc.solvers.base import SafetySolver
from wbc.solvers.closed_form import KKTSolver, PaperSolver
from wbc.solvers.osqp_solver import OSQPSolver
from wbc.solvers.problem import SafetyProblem, SafetyResult
from wbc.solvers.proxsuite_solver import ProxSuiteSolver
from wbc.solvers.qpsolvers_solver import QpsolversSolver

METHODS = ("kkt", "paper", "osqp", "proxsuite", "qpsolvers:<backend>")

_SOLVER_CLASSES: dict[str, type[SafetySolver]] = {
    "kkt": KKTSolver,
    "paper": PaperSolver,
    "osqp": OSQPSolver,
    "proxsuite": ProxSuiteSolver,
}

#: How many solvers the function form keeps alive (least recently used are dropped).
CACHE_SIZE = 32
_cache: OrderedDict[Hashable, SafetySolver] = OrderedDict()


def make_solver(method: str = "kkt", **options: object) -> SafetySolver:
    """A solver object for ``method``; call ``.solve(problem)`` every tick.

    Raises:
        ValueError: unknown method, unknown or invalid option, backend not installed.
    """
    if not isinstance(method, str):
        raise ValueError(f"method must be a string, got {type(method).__name__}")
    try:
        if method.startswith("qpsolvers:"):
            return QpsolversSolver(method.split(":", 1)[1], **options)  # type: ignore[arg-type]
        if method not in _SOLVER_CLASSES:
            raise ValueError(f"unknown method {method!r}; choose from {METHODS}")
        return _SOLVER_CLASSES[method](**options)  # type: ignore[arg-type]
    except TypeError as err:
        raise ValueError(f"invalid options for method {method!r}: {err}") from None


def solve_safety_priority(
    problem: SafetyProblem, method: str = "kkt", **options: object
) -> SafetyResult:
    """Solve one tick with ``method`` (see :mod:`wbc.solvers` for the failure policy).

    The solver is cached per ``(method, options, dimensions)``, so repeated calls reuse a
    live QP solver (update + warm start) exactly like a held :func:`make_solver` object.
    """
    if not isinstance(problem, SafetyProblem):
        raise ValueError(f"expected a SafetyProblem, got {type(problem).__name__}")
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
