"""The ``kkt`` closed-form solve, compiled and as its Python reference.

Both compute what :class:`wbc.solvers.KKTSolver` does on one hard/soft split
(:class:`wbc.solvers.hard_soft.HardSoftProblem`): the adaptive damping
``ε = ε₀ + λ²(σ_min(A N))`` (:mod:`wbc.solvers.damping`), then the direct path of
:class:`wbc.solvers.kkt.FastKKT` (range-space Cholesky if ``m + K ≤ n``, else the KKT system's
LU, each declined below a reciprocal condition estimate of :data:`~wbc.solvers.kkt.FAST_RCOND`),
else the SVD null-space path :func:`wbc.solvers.kkt.solve_constrained_lsq` (Eq. 40 on
``q̇ = q̇₀ + N z``). :func:`reference_solve` is built from those very functions, so it *is*
the Python tick's computation; :func:`compiled_solve` is ``src/wbc_core/kkt.cpp``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.compiled.loader import load_core
from wbc.linalg import DEFAULT_RCOND
from wbc.solvers.damping import AdaptiveDamping, smallest_singular_value
from wbc.solvers.hard_soft import HardSoftProblem
from wbc.solvers.kkt import FastKKT, solve_constrained_lsq

#: The solve's path, by the core's code (``KKTPath`` in src/wbc_core/kkt.hpp).
PATHS = ("direct-range", "direct-kkt", "null-space")


@dataclass(frozen=True)
class KKTProblem:
    """``min ½‖A x − b‖² + ½ε‖x‖²`` over the least-squares solutions of ``C x = d``.

    ``A`` (m × n) and ``b`` are the soft rows, ``C`` (K × n) and ``d`` the hard ones; ``ε`` is
    ``regularization`` plus the ``adaptive`` damping's ``λ²`` (``None``: none); ``rcond`` the
    relative rank threshold of the null-space path.
    """

    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    d: np.ndarray
    regularization: float
    rcond: float = DEFAULT_RCOND
    adaptive: AdaptiveDamping | None = None


@dataclass(frozen=True)
class KKTSolve:
    """One solve: the minimiser, the path that produced it, ``rank C``, and ``λ²``."""

    qdot: np.ndarray
    path: str
    rank: int
    extra_damping: float


def reference_solve(problem: KKTProblem) -> KKTSolve:
    """The Python tick's solve (``SafetySolver._hard_soft`` then ``_kkt_closed_form``)."""
    A, b, C, d = problem.A, problem.b, problem.C, problem.d
    regularization, rcond, adaptive = problem.regularization, problem.rcond, problem.adaptive
    split = HardSoftProblem(A, b, C, d, regularization, None, None, rcond)
    extra = 0.0
    if adaptive is not None and adaptive.enabled:
        null_basis = split.split.null_basis if split.rows else None
        extra = adaptive.extra(smallest_singular_value(A, null_basis))
    damping = regularization + extra
    fast = FastKKT(A.shape[0], C.shape[0], A.shape[1])
    qdot = fast.solve(A, b, C, d, damping)
    if qdot is not None:
        path = "direct-range" if fast.range_form else "direct-kkt"
        return KKTSolve(qdot, path, C.shape[0], extra)
    qdot = solve_constrained_lsq(A, b, C, d, damping, rcond, split.split)
    return KKTSolve(qdot, "null-space", split.split.rank, extra)


def compiled_solve(problem: KKTProblem) -> KKTSolve:
    """:func:`reference_solve` by the compiled core; ``RuntimeError`` if it is not built."""
    core = load_core()
    if core is None:
        raise RuntimeError("the compiled core _wbc_core is not built (docs/compiled_core.md)")
    adaptive, A = problem.adaptive, np.atleast_2d(problem.A)
    threshold, max_damping = (
        (0.0, 0.0) if adaptive is None else (adaptive.threshold, adaptive.max_damping)
    )
    C = np.reshape(problem.C, (-1, A.shape[1]))
    qdot, path, rank, extra = core.hard_soft_solve(
        A, problem.b, C, problem.d, problem.regularization, problem.rcond, threshold, max_damping
    )
    return KKTSolve(np.asarray(qdot), PATHS[path], int(rank), float(extra))
