"""Every QP with inequalities, finished exactly: the backend's answer only names the active set.

The QP of a QP method (:mod:`wbc.solvers.qp`),

    min ½‖A q̇ − b‖² + ½μ‖q̇‖²   s.t.   E q̇ = e,   G q̇ ≥ h   (velocity bounds as rows of G),

has a unique minimiser (``μ ≥ ε > 0``), but its cost is flat to ~``ε`` (1e-9) along the
task's null space, so a backend that stops at its tolerance (OSQP 1e-7, ProxSuite 1e-9) may
stop anywhere on a face of near-optimal commands. Measured on the Panda's iso15066
rehearsal (docs/iso15066.md): from the same state ProxSuite's and OSQP's commands at tick 1
differed by 5e-4 rad/s, and the closed-loop paths parted. :func:`finish_exact_qp` makes the
answer the minimiser itself, the same for every backend:

1. **on the backend's active set** (:func:`minimiser_on_active_set`): the rows the answer
   touches held as equalities with ``E q̇ = e``, one least-squares solve; kept if it meets
   every row (to :data:`FEASIBLE_TOL`) and its multipliers are non-negative: then it is the
   KKT point, i.e. the minimiser;
2. **else, by the exact active-set method** (:mod:`wbc.solvers.active_set`) from the
   backend's answer moved onto ``E q̇ = e`` and into the velocity bounds, with the same
   multiplier tolerance as step 1 (:data:`MULTIPLIER_TOL_MU`);
3. **else** (the method did not converge, or its point misses a row by more than the
   pipeline's constraint tolerance) the backend's answer stays, as before this module, and
   the result says so (``SafetyResult.exact_finish == "failed"``).

Safety is never traded for exactness: a finished command replaces the backend's only if it
meets the bounds, the non-penetration rows and the contact equality at least as well as
the pipeline's checks require of the backend's, and the priority levels are held on it
afterwards as on any QP answer. A failed backend is not finished here (no feasible start
is known): it keeps its ``kkt`` fallback. QPs with speed rows have their own finish with a
known feasible start (:mod:`wbc.solvers.speed_level`).
"""

from __future__ import annotations

import numpy as np

from wbc.solvers.active_set import (
    equality_minimiser,
    inequality_multipliers,
    inequality_rows,
    solve_least_squares,
)
from wbc.solvers.hard_soft import HardSoftProblem, project_into_bounds
from wbc.solvers.result import Run

#: A row this close to its bound at the backend's answer is taken into its active set.
GUESS_TOL = 1e-6
#: The active-set guess is kept only if it meets every row to this (m/s, rad/s).
FEASIBLE_TOL = 1e-10
#: The guess's multipliers count as non-negative above ``−(MULTIPLIER_TOL_MU · μ (1 + ‖x‖∞)
#: + MULTIPLIER_ROUNDING · (1 + ‖∇f‖∞))``. Along the task's null space the cost's curvature is
#: only ``μ`` (1e-9), so a row held wrongly in the active set has a multiplier of order
#: ``μ ‖x‖``, ~1e-10: a tolerance relative to ``‖∇f‖`` alone (1e-9 before) accepted such sets,
#: and ProxSuite's and OSQP's answers, touching different rows, were "finished" 0.28 rad/s
#: apart (a random 7-joint QP, tests/unit/solvers/test_exact_finish.py). The rounding term
#: stays far above the multipliers' rounding error (~1e-15 here).
MULTIPLIER_TOL_MU = 1e-6
MULTIPLIER_ROUNDING = 1e-13

Rows = tuple[np.ndarray, np.ndarray, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def exact_qp_rows(hard_soft: HardSoftProblem) -> Rows:
    """``A, b, μ, E, e, G, h`` of the QP: ``E`` of full row rank (reduced if needed), and
    ``G q̇ ≥ h`` the non-penetration rows, the speed rows and the finite velocity bounds."""
    A, b, mu = hard_soft.cost_rows, hard_soft.cost_target, hard_soft.damping
    E, e = hard_soft.constraint_rows, hard_soft.constraint_target
    if E.shape[0] and hard_soft.rank_deficient:
        E, e = hard_soft.split.reduced(E, e)
    n = A.shape[1]
    lower = np.full(n, -np.inf) if hard_soft.lower is None else hard_soft.lower
    upper = np.full(n, np.inf) if hard_soft.upper is None else hard_soft.upper
    G, h = inequality_rows(
        np.vstack([hard_soft.ineq_rows, hard_soft.speed_rows]),
        np.concatenate([hard_soft.ineq_lower, hard_soft.speed_lower]),
        lower,
        upper,
    )
    return A, b, mu, E, e, G, h


def minimiser_on_active_set(
    A: np.ndarray,
    b: np.ndarray,
    mu: float,
    E: np.ndarray,
    e: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    x: np.ndarray,
) -> np.ndarray | None:
    """The minimiser with the rows ``x`` touches held as equalities, if it is the KKT point."""
    active = np.flatnonzero(G @ x - h <= GUESS_TOL * (1.0 + np.abs(h)))
    K = np.vstack([E, G[active]])
    guess = equality_minimiser(A, b, mu, K, np.concatenate([e, h[active]]))
    if guess is None:
        return None  # dependent active rows: let the active-set method choose among them
    if G.shape[0] and float((G @ guess - h).min()) < -FEASIBLE_TOL:
        return None
    if active.size:
        multipliers, scale = inequality_multipliers(A, b, mu, E, G[active], guess)
        size = 1.0 + float(np.abs(guess).max())
        if float(multipliers.min()) < -(
            MULTIPLIER_TOL_MU * mu * size + MULTIPLIER_ROUNDING * scale
        ):
            return None
    return guess


def finish_exact_qp(
    hard_soft: HardSoftProblem, qdot: np.ndarray, tolerance: float, run: Run
) -> np.ndarray:
    """The exact minimiser of an accepted QP answer ``qdot`` without speed rows (module
    docstring), else ``qdot`` itself, reported. ``tolerance`` is the pipeline's
    ``constraint_tol``: what the backend's answer was accepted at."""
    A, b, mu, E, e, G, h = exact_qp_rows(hard_soft)
    guess = minimiser_on_active_set(A, b, mu, E, e, G, h, qdot)
    if guess is not None:
        run.exact_finish = "active set"
        return guess
    start = project_into_bounds(_onto_equality(E, e, qdot), hard_soft.lower, hard_soft.upper)
    result = solve_least_squares(
        A,
        b,
        mu,
        E,
        e,
        G,
        h,
        start,
        multiplier_tol_mu=MULTIPLIER_TOL_MU,
        multiplier_tol=MULTIPLIER_ROUNDING,
    )
    if result.converged and _meets(E, e, G, h, result.x, tolerance):
        run.exact_finish = "active-set method"
        return result.x
    run.exact_finish = "failed"
    run.notes.append("exact finish failed: the backend's answer is used as it came")
    return qdot


def _onto_equality(E: np.ndarray, e: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The nearest point of ``E x = e`` (``E`` of full row rank): the least-norm correction."""
    if not E.shape[0]:
        return x
    return x + np.linalg.lstsq(E, e - E @ x, rcond=None)[0]


def _meets(
    E: np.ndarray, e: np.ndarray, G: np.ndarray, h: np.ndarray, x: np.ndarray, tol: float
) -> bool:
    """``x`` is finite and meets ``E x = e`` and ``G x ≥ h`` to ``tol``."""
    if not np.all(np.isfinite(x)):
        return False
    if E.shape[0] and float(np.abs(E @ x - e).max()) > tol:
        return False
    return not (G.shape[0] and float((G @ x - h).min()) < -tol)
