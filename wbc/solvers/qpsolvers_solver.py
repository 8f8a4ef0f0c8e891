"""Any ``qpsolvers`` backend, called fresh each tick (the comparison baseline).

``method="qpsolvers:<backend>"`` (``proxqp``, ``osqp``, ``daqp``, ``quadprog``, ``clarabel``,
``piqp``, or any other installed backend) builds a :class:`qpsolvers.Problem` from the shared
:class:`~wbc.solvers.qp.QPWorkspace` and calls :func:`qpsolvers.solve_problem` — no state is
kept, which is what makes it a fair "fresh call" reference for the live OSQP/ProxSuite
solvers. Tight tolerances are passed where the backend accepts them
(:data:`BACKEND_DEFAULTS`); user options override them. ``found = False``, an exception or a
non-finite ``x`` is a failure (the pipeline falls back to ``kkt``).
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import qpsolvers
import scipy.sparse as sp

from wbc.errors import SolverError
from wbc.solvers.base import Attempt, HardSoftProblem, SafetySolver, pop_shared_arguments
from wbc.solvers.problem import SafetyProblem
from wbc.solvers.qp import QPWorkspace, qp_structure

#: Per-backend tolerances tight enough for a safety equality (active-set solvers are exact).
BACKEND_DEFAULTS: dict[str, dict[str, object]] = {
    "osqp": {
        "eps_abs": 1e-7,
        "eps_rel": 1e-7,
        "eps_dual_inf": 1e-12,
        "polishing": True,
        "max_iter": 20000,
    },
    "proxqp": {"eps_abs": 1e-9, "eps_rel": 0.0, "max_iter": 10000, "backend": "dense"},
    "piqp": {"eps_abs": 1e-9, "eps_rel": 1e-9},
    # At 1e-10 Clarabel stops "AlmostSolved" on non-unique minimisers.
    "clarabel": {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9},
    "daqp": {},
    "quadprog": {},
}

#: Backends that want CSC matrices (qpsolvers would convert, with a warning).
_SPARSE_BACKENDS = frozenset({"osqp", "clarabel", "scs", "ecos", "highs", "qpalm", "kvxopt"})


class QpsolversSolver(SafetySolver):
    """Fresh ``qpsolvers.solve_problem`` call per tick with one backend.

    Args:
        backend: a name from ``qpsolvers.available_solvers``.
        priority, rcond, constraint_tol: see :class:`~wbc.solvers.base.SafetySolver`.
        **options: backend options overriding :data:`BACKEND_DEFAULTS`.

    Raises:
        ValueError: the backend is not installed.
    """

    is_qp = True

    def __init__(self, backend: str, **options: Any) -> None:
        super().__init__(**pop_shared_arguments(options))
        if backend not in qpsolvers.available_solvers:
            raise SolverError(
                f"qpsolvers backend {backend!r} is not available; installed: "
                f"{sorted(qpsolvers.available_solvers)}"
            )
        self.backend = backend
        self.method = f"qpsolvers:{backend}"
        self.options: dict[str, Any] = {**BACKEND_DEFAULTS.get(backend, {}), **options}
        self._work: dict[tuple[int, int, bool, int], QPWorkspace] = {}

    def _solve(self, problem: SafetyProblem, hard_soft: HardSoftProblem) -> Attempt:
        structure = qp_structure(hard_soft)
        work = self._work.get(structure)
        if work is None:
            work = self._work[structure] = QPWorkspace(*structure)
        work.fill(hard_soft)
        P: np.ndarray | sp.csc_matrix = work.H
        A: np.ndarray | sp.csc_matrix | None = work.A if work.b.size else None
        if self.backend in _SPARSE_BACKENDS:
            P = sp.csc_matrix(work.H)
            A = sp.csc_matrix(work.A) if A is not None else None
        bounded = structure[2]
        # qpsolvers takes G x ≤ h: the non-penetration rows G x ≥ h enter negated.
        G: np.ndarray | sp.csc_matrix | None = -work.G if work.h.size else None
        if G is not None and self.backend in _SPARSE_BACKENDS:
            G = sp.csc_matrix(G)
        qp = qpsolvers.Problem(
            P,
            work.g,
            G=G,
            h=-work.h if G is not None else None,
            A=A,
            b=work.b if A is not None else None,
            lb=work.lower if bounded else None,
            ub=work.upper if bounded else None,
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # conversion notices; failures are checked below
            solution = qpsolvers.solve_problem(qp, solver=self.backend, **self.options)
        if not solution.found or solution.x is None:
            return Attempt(np.full(problem.n, np.nan), False, None, f"{self.backend}: not found")
        return Attempt(np.asarray(solution.x, dtype=float), True, _iterations(solution))


def _iterations(solution: qpsolvers.Solution) -> int | None:
    """Iteration count from the backend's extras, when it reports one."""
    extras = solution.extras or {}
    info = extras.get("info")
    for name in ("iter", "iterations"):
        if info is not None and hasattr(info, name):
            return int(getattr(info, name))
    if "iterations" in extras:
        its = extras["iterations"]
        return int(its[0] if np.ndim(its) else its)
    return None
