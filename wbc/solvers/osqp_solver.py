"""OSQP, kept alive across ticks: set up once per structure, then ``update`` + warm start.

OSQP solves ``min ½xᵀPx + qᵀx s.t. l ≤ Ax ≤ u``. Here ``P = H`` (upper triangle, dense
pattern), ``A = [C; G; I]`` with ``l = u = d`` on the hard-constraint rows ``C``, ``l = h``,
``u = ∞`` on the non-penetration rows ``G`` and the velocity bounds on the identity rows (each
block present only when the problem has it). The CSC sparsity patterns are fixed per
structure ``(n, n_eq, bounded, n_ineq)`` so that every tick is an
``update(q, l, u, Px, Ax)`` of the live solver, warm-started from its previous primal/dual
solution; a structure change (contact onset, rank loss) gets its own live solver. A failed
warm solve is retried once from a cold setup before it counts as a failure.

OSQP's default tolerances (1e-3) are far too loose for an equality that carries safety
(docs/equivalences.md §6): the defaults here are ``eps_abs = eps_rel = 1e-7`` with polishing on, and
a tight ``eps_dual_inf`` (a nearly singular ``H`` is otherwise reported dual infeasible). Any status
other than ``OSQP_SOLVED`` counts as a failure (the pipeline then falls back to ``kkt``).
"""

from __future__ import annotations

from time import perf_counter
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sp

from wbc.errors import SolverError
from wbc.solvers.base import Attempt, HardSoftProblem
from wbc.solvers.qp import (
    QP_INFINITY,
    LiveQPSolver,
    QPWorkspace,
    Structure,
)
from wbc.solvers.quiet import stdout_silenced

#: Settings for a safety equality; user options override them.
OSQP_DEFAULTS: dict[str, object] = {
    # With polishing the active-set refinement gives a near-exact solution; 1e-9 instead made
    # OSQP hit its iteration limit on near-singular task-priority problems.
    "eps_abs": 1e-7,
    "eps_rel": 1e-7,
    # H = JᵀJ + εI is nearly singular for a redundant arm: without this OSQP mistakes the
    # flat directions for unboundedness and reports "dual infeasible".
    "eps_dual_inf": 1e-12,
    "polishing": True,
    "max_iter": 20000,
    "warm_starting": True,
    "verbose": False,
}


#: Iterations per chunk between two looks at the clock (a multiple of OSQP's check interval).
CHUNK_ITERATIONS = 200


class _LiveOSQP:
    """One OSQP instance with fixed CSC patterns and its data buffers."""

    def __init__(
        self,
        structure: tuple[int, int, bool, int],
        settings: dict[str, object],
        time_budget: float | None = None,
    ) -> None:
        n, n_eq, bounded, n_ineq = structure
        self.work = QPWorkspace(n, n_eq, bounded, n_ineq)
        n_rows_c = n_eq + n_ineq  # dense rows: the equality, then the inequalities
        rows, cols = np.triu_indices(n)
        order = np.lexsort((rows, cols))  # CSC: column by column, rows ascending
        self._P_index = rows[order] * n + cols[order]
        self.Px = np.zeros(self._P_index.size)
        self.P_indices = rows[order].astype(np.int64)
        self.P_indptr = np.concatenate([[0], np.cumsum(np.arange(1, n + 1))]).astype(np.int64)
        per_column = n_rows_c + (1 if bounded else 0)
        self.Ax = np.zeros(n * per_column)
        self._Ax_columns = self.Ax.reshape(n, per_column)  # a view: one row per CSC column
        if bounded:
            self._Ax_columns[:, n_rows_c] = 1.0
        col_rows = (
            [np.arange(n_rows_c)] * n
            if not bounded
            else [np.append(np.arange(n_rows_c), n_rows_c + j) for j in range(n)]
        )
        self.A_indices = np.concatenate(col_rows).astype(np.int64) if n else np.zeros(0, int)
        # Not arange(0, ·, per_column): a rank-0 constraint without bounds has no rows at all.
        self.A_indptr = np.arange(n + 1, dtype=np.int64) * per_column
        self.n_rows = n_rows_c + (n if bounded else 0)
        self.l = np.zeros(self.n_rows)
        self.u = np.zeros(self.n_rows)
        self.u[n_eq:n_rows_c] = QP_INFINITY  # G x ≥ h: no upper side
        self._max_iter = int(settings["max_iter"])  # type: ignore[call-overload]
        self._budget = time_budget
        self.settings = settings
        if time_budget is not None:
            self.settings = {**settings, "max_iter": min(CHUNK_ITERATIONS, self._max_iter)}
        self.solver: osqp.OSQP | None = None

    def load(self, hard_soft: HardSoftProblem) -> None:
        self.work.fill(hard_soft)
        self.load_work()

    def load_work(self) -> None:
        """The workspace's arrays (filled by :meth:`load`, or by the compiled tick,
        ``wbc/controller/compiled_qp.py``) into OSQP's ``Px``, ``Ax``, ``l`` and ``u``."""
        work = self.work
        np.take(work.H.reshape(-1), self._P_index, out=self.Px)
        n_eq, n_rows_c = work.b.size, work.b.size + work.h.size
        self._Ax_columns[:, :n_eq] = work.A.T
        self.l[:n_eq] = work.b
        self.u[:n_eq] = work.b
        if n_rows_c > n_eq:
            self._Ax_columns[:, n_eq:n_rows_c] = work.G.T
            self.l[n_eq:n_rows_c] = work.h
        if work.structure[2]:
            self.l[n_rows_c:] = work.lower
            self.u[n_rows_c:] = work.upper

    def solve(self, hard_soft: HardSoftProblem) -> Attempt:
        """Load this tick's problem and run it."""
        self.load(hard_soft)
        return self.run()

    def run(self) -> Attempt:
        self._start = perf_counter()
        attempt = self._run_once()
        if not attempt.converged and self.warm and not self._out_of_time():
            # A warm start from a very different previous tick can mislead OSQP (seen as
            # "non convex" or an iteration limit near singular configurations): one cold
            # re-setup before the failure is reported.
            self.solver = None
            cold = self._run_once()
            iterations = (attempt.iterations or 0) + (cold.iterations or 0)
            return Attempt(cold.qdot, cold.converged, iterations, cold.message)
        return attempt

    @property
    def warm(self) -> bool:
        return self.solver is not None

    def _run_once(self) -> Attempt:
        n = self.work.H.shape[0]
        if self.solver is None:
            P = sp.csc_matrix((self.Px.copy(), self.P_indices, self.P_indptr), shape=(n, n))
            A = sp.csc_matrix(
                (self.Ax.copy(), self.A_indices, self.A_indptr), shape=(self.n_rows, n)
            )
            self.solver = osqp.OSQP()
            with stdout_silenced():
                self.solver.setup(P, self.work.g, A, self.l, self.u, **self.settings)
        else:
            # Same patterns: only the values change; OSQP keeps its last iterate as warm start.
            self.solver.update(q=self.work.g, l=self.l, u=self.u, Px=self.Px, Ax=self.Ax)
        # OSQP prints its polishing notes to sys.stdout even with verbose=False.
        with stdout_silenced():
            result = self.solver.solve(raise_error=False)
        iterations, chunks = int(result.info.iter), 1
        # Within the budget an unconverged chunk continues from its last iterate (OSQP warm
        # starts from it); the clock is read only here, between chunks.
        while (
            self._budget is not None
            and result.info.status_val == osqp.SolverStatus.OSQP_MAX_ITER_REACHED
            and iterations < self._max_iter
            and not self._out_of_time()
        ):
            with stdout_silenced():
                result = self.solver.solve(raise_error=False)
            iterations, chunks = iterations + int(result.info.iter), chunks + 1
        info = result.info
        ok = info.status_val == osqp.SolverStatus.OSQP_SOLVED
        if ok:
            message = ""
        elif (
            info.status_val == osqp.SolverStatus.OSQP_MAX_ITER_REACHED
            and iterations < self._max_iter
        ):
            budget_ms = 1e3 * (self._budget or 0.0)
            message = (
                f"OSQP stopped by its time budget ({budget_ms:g} ms) after {chunks} "
                f"chunk(s), {iterations} iterations"
            )
        else:
            message = f"OSQP status {info.status!r} after {iterations} iterations"
        return Attempt(np.array(result.x, dtype=float), ok, iterations, message)

    def _out_of_time(self) -> bool:
        return self._budget is not None and perf_counter() - self._start >= self._budget


class OSQPSolver(LiveQPSolver):
    """Safety-priority QP with a live OSQP solver per structure.

    Args:
        priority, rcond, constraint_tol: see :class:`~wbc.solvers.base.SafetySolver`.
        time_budget: wall-clock budget of one solve in seconds (default
            :data:`~wbc.solvers.qp.DEFAULT_TIME_BUDGET`), ``None`` for none; past it the
            solve stops at the next chunk of :data:`CHUNK_ITERATIONS` and the tick falls back.
        **settings: OSQP settings overriding :data:`OSQP_DEFAULTS` (e.g. ``max_iter=1``,
            ``time_limit=1e-6``); unknown names raise ``ValueError``.
    """

    method = "osqp"

    DEFAULTS = OSQP_DEFAULTS

    def _validate(self, settings: dict[str, Any]) -> None:
        _validate_settings(settings)

    def _new_live(self, structure: Structure) -> _LiveOSQP:
        return _LiveOSQP(structure, self.settings, self.time_budget)


def _validate_settings(settings: dict[str, object]) -> None:
    """Reject unknown OSQP settings now, not at the first contact."""
    probe = osqp.OSQP()
    try:
        probe.setup(
            sp.csc_matrix(np.eye(1)),
            np.zeros(1),
            sp.csc_matrix(np.eye(1)),
            -np.ones(1),
            np.ones(1),
            **settings,
        )
    except (ValueError, TypeError) as err:
        raise SolverError(f"invalid OSQP settings: {err}") from None
