"""ProxSuite (ProxQP, dense backend), kept alive across ticks: init once, then update.

ProxQP solves ``min ½xᵀHx + gᵀx s.t. A x = b, l ≤ C x ≤ u``. Here ``A = C_hard``, ``b = d``
and ``C = [G; I]``: the non-penetration rows ``G x ≥ h`` (``l = h``, no upper side) and, when
the problem has velocity bounds, the identity with the bounds. One dense ``QP`` object
lives per structure ``(n, n_eq, bounded, n_ineq)``; every tick is
``update(H, g, A, b, C, l, u)`` and
a solve warm-started from the previous result (``WARM_START_WITH_PREVIOUS_RESULT``, set
explicitly: it is not ProxSuite's default).

docs/equivalences.md §6: with a small regularisation (``H = JᵀJ + 1e-6 I``) ProxQP at default
settings reports ``PROXQP_DUAL_INFEASIBLE`` after one iteration; with ``eps_dual_inf`` and
``eps_primal_inf`` tightened it solves. The defaults here tighten them and ``eps_abs``, and
the status is always checked: anything but ``PROXQP_SOLVED`` is a failure.
"""

from __future__ import annotations

from time import perf_counter
from typing import Any

import numpy as np
from proxsuite import proxqp

from wbc.errors import SolverError
from wbc.solvers.base import Attempt, HardSoftProblem
from wbc.solvers.qp import (
    QP_INFINITY,
    LiveQPSolver,
    QPWorkspace,
    Structure,
)

#: ProxQP's ``max_iter`` per chunk between two looks at the clock (it caps the outer
#: iterations). Every feasible controller tick measured converged within one chunk (≤ 13
#: iterations); a chunk of an infeasible tick costs ~1 ms on the Panda and ~15 ms on Talos
#: (benchmarks/README.md, worst case).
CHUNK_ITERATIONS = 10
#: ProxQP's ``max_iter_in`` within a chunk: the inner (primal-dual Newton) iterations of one
#: outer iteration. ``max_iter`` alone does not bound a chunk: at ProxQP's default of 1500
#: per outer iteration one chunk of a nearly degenerate speed-row QP on the planar arm ran
#: 7538 inner iterations, many times the 2 ms budget, before the clock was read again. With
#: this cap a chunk is at most ``CHUNK_ITERATIONS · CHUNK_INNER_ITERATIONS`` inner
#: iterations. A feasible tick needs ≤ 13 in all, so the cap binds only on the slow solves.
CHUNK_INNER_ITERATIONS = 50

#: Settings for a safety equality; user options override them.
PROXSUITE_DEFAULTS: dict[str, object] = {
    "eps_abs": 1e-9,
    "eps_rel": 0.0,
    "eps_primal_inf": 1e-12,
    "eps_dual_inf": 1e-12,
    "max_iter": 10000,
    "verbose": False,
    "initial_guess": proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT,
}


class _LiveProxQP:
    """One dense ProxQP instance and its data buffers."""

    def __init__(
        self,
        structure: tuple[int, int, bool, int],
        settings: dict[str, object],
        time_budget: float | None = None,
    ) -> None:
        n, n_eq, bounded, n_ineq = structure
        self.work = QPWorkspace(n, n_eq, bounded, n_ineq)
        n_in = n_ineq + (n if bounded else 0)
        self.C: np.ndarray | None = None
        if n_in:
            C = self.C = np.zeros((n_in, n))
            if bounded:
                C[n_ineq:] = np.eye(n)
        self.l = np.zeros(n_in)
        self.u = np.full(n_in, QP_INFINITY)
        self._settings = settings
        self._max_iter = int(settings["max_iter"])  # type: ignore[call-overload]
        self._budget = time_budget
        self._fresh_qp()

    def _fresh_qp(self) -> None:
        n, n_eq, bounded, n_ineq = self.work.structure
        self.qp = proxqp.dense.QP(n, n_eq, n_ineq + (n if bounded else 0))
        for name, value in self._settings.items():
            setattr(self.qp.settings, name, value)
        if self._budget is not None:
            self.qp.settings.max_iter = min(CHUNK_ITERATIONS, self._max_iter)
            self.qp.settings.max_iter_in = min(
                CHUNK_INNER_ITERATIONS, int(self.qp.settings.max_iter_in)
            )
        self.initialised = False

    def solve(self, hard_soft: HardSoftProblem) -> Attempt:
        work = self.work
        work.fill(hard_soft)
        has_eq = work.b.size > 0
        A, b = (work.A, work.b) if has_eq else (None, None)
        C, l, u = self.C, None, None
        if C is not None:
            n_ineq = work.h.size
            if n_ineq:
                C[:n_ineq] = work.G
                self.l[:n_ineq] = work.h
            if work.structure[2]:
                self.l[n_ineq:] = work.lower
                self.u[n_ineq:] = work.upper
            l, u = self.l, self.u
        if not self.initialised:
            self.qp.init(work.H, work.g, A, b, C, l, u)
            self.initialised = True
        else:
            self.qp.update(work.H, work.g, A, b, C, l, u)
        start = perf_counter()
        self.qp.solve()
        info = self.qp.results.info
        iterations, chunks = int(info.iter), 1
        # Within the budget, an unconverged chunk continues from where it stopped (warm start
        # from the previous result); the clock is read only here, between chunks.
        while (
            self._budget is not None
            and info.status == proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED
            and iterations < self._max_iter
            and perf_counter() - start < self._budget
        ):
            self.qp.solve()
            info = self.qp.results.info
            iterations, chunks = iterations + int(info.iter), chunks + 1
        ok = info.status == proxqp.QPSolverOutput.PROXQP_SOLVED
        if ok:
            message = ""
        elif (
            self._budget is not None
            and iterations < self._max_iter
            and info.status == proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED
        ):
            message = (
                f"ProxSuite stopped by its time budget ({1e3 * self._budget:g} ms) "
                f"after {chunks} chunk(s), {iterations} iterations"
            )
        else:
            message = f"ProxSuite status {info.status.name} after {iterations} iterations"
        attempt = Attempt(np.array(self.qp.results.x, dtype=float), ok, iterations, message)
        if not ok:
            # Never warm-start from a failed solve: after an infeasible tick (e.g. a huge
            # contact velocity against the bounds) its iterates and duals are far off, and the
            # next, feasible tick was seen to take 10⁷ inner iterations (~30 s) from them.
            self._fresh_qp()
        return attempt


class ProxSuiteSolver(LiveQPSolver):
    """Safety-priority QP with a live dense ProxQP solver per structure.

    Args:
        priority, rcond, constraint_tol: see :class:`~wbc.solvers.base.SafetySolver`.
        time_budget: wall-clock budget of one solve in seconds (default
            :data:`~wbc.solvers.qp.DEFAULT_TIME_BUDGET`), ``None`` for none; past it the
            solve stops at the next chunk of :data:`CHUNK_ITERATIONS` outer iterations, each
            of at most :data:`CHUNK_INNER_ITERATIONS` inner ones, and the tick falls back.
        **settings: ProxQP settings (attributes of ``qp.settings``) overriding
            :data:`PROXSUITE_DEFAULTS`, e.g. ``max_iter=1``; unknown names raise ``ValueError``.
    """

    method = "proxsuite"

    DEFAULTS = PROXSUITE_DEFAULTS

    def _validate(self, settings: dict[str, Any]) -> None:
        probe = proxqp.dense.QP(1, 0, 0)
        for name, value in settings.items():
            if not hasattr(probe.settings, name):
                raise SolverError(f"unknown ProxSuite setting {name!r}")
            try:
                setattr(probe.settings, name, value)
            except TypeError as err:
                raise SolverError(f"invalid ProxSuite setting {name}={value!r}: {err}") from None

    def _new_live(self, structure: Structure) -> _LiveProxQP:
        return _LiveProxQP(structure, self.settings, self.time_budget)
