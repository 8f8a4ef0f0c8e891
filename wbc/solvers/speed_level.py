"""The QP with speed rows, finished exactly: the same command whatever the backend did.

A QP method holds the ISO/TS 15066 speed rows (level (c′), :mod:`wbc.solvers.priority`) in
its QP. That QP is nearly degenerate: with the default ``ε = 1e-9`` the cost
``½‖J q̇ − ṗ_o‖² + ½ε‖q̇‖²`` is flat to ~1e-9 along the task's null space, so a solver
whose dual residual is 1e-9 may stop anywhere on a face of near-optimal commands, and the
rows couple that face to the task. Measured on the planar4 rows QPs of ``wbc reproduce
iso15066`` (docs/iso15066.md): ProxSuite's ``SOLVED`` points lay 0.24–0.50 rad/s from the
minimiser (its proximal step contracts that direction by only ``ε/(ε + ρ)`` per
iteration, and one solve took 1.1·10⁶ inner iterations); OSQP's lay 2.4 rad/s from it (its
polishing failed). The command, and so the joint path, then depended on the backend, on the
warm start and, through the 2 ms budget, on the machine's load.

The minimiser itself is unique (``ε > 0``), and :func:`finish_speed_level` computes it:

1. **on the backend's active set**: the rows the QP's answer touches, held as equalities
   with ``C q̇ = d``, one least-squares solve; kept if it meets every row and its
   multipliers are non-negative (then it is the KKT point, the exact minimiser);
2. **else, by the exact active-set method** (:mod:`wbc.solvers.active_set`) started from
   the reaction alone (``ṗ_o = 0``): the solve the speed rows were lowered to, so it meets
   every row. This is also what answers when the backend failed (its time budget, a status):
   no ``kkt`` fallback, no dependence on the clock.

Either way the answer is the QP's minimiser, to rounding: the same for ProxSuite and OSQP.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.solvers.active_set import (
    equality_minimiser,
    inequality_multipliers,
    inequality_rows,
    solve_least_squares,
)
from wbc.solvers.hard_soft import HardSoftProblem
from wbc.solvers.result import Run

#: A row this close to its bound at the backend's answer is taken into its active set.
GUESS_TOL = 1e-6
#: The active-set guess is kept only if it meets every row to this (m/s, rad/s).
FEASIBLE_TOL = 1e-10
#: The guess's multipliers count as non-negative above ``−MULTIPLIER_TOL · (1 + ‖∇f‖∞)``:
#: looser than the active-set method's own (1e-11), as the guess's rows come from a
#: backend's tolerance, and a rejected guess only costs the exact method's run.
MULTIPLIER_TOL = 1e-9


@dataclass(frozen=True)
class FinishedSpeedLevel:
    qdot: np.ndarray
    route: str  # "active set of the QP" or "active-set method from the reaction"
    converged: bool


def finish_speed_level(
    hard_soft: HardSoftProblem, qp_answer: np.ndarray | None, start: np.ndarray
) -> FinishedSpeedLevel:
    """The exact minimiser of the QP with speed rows (module docstring).

    Args:
        hard_soft: the solve's split, with its speed rows already lowered to ``start``.
        qp_answer: the backend's accepted answer, ``None`` when it failed.
        start: the reaction alone, a point that meets every level of the QP.
    """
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
    if qp_answer is not None:
        guess = _on_active_set(A, b, mu, E, e, G, h, qp_answer)
        if guess is not None:
            return FinishedSpeedLevel(guess, "active set of the QP", True)
    result = solve_least_squares(A, b, mu, E, e, G, h, start)
    return FinishedSpeedLevel(result.x, "active-set method from the reaction", result.converged)


def finish_speed_qp(
    hard_soft: HardSoftProblem, qdot: np.ndarray, failure: str, method: str, run: Run
) -> tuple[np.ndarray, str]:
    """The pipeline's step after a QP attempt with speed rows: the exact minimiser, and the
    failure left to handle (``""`` once the minimiser is found, whatever the backend did)."""
    assert hard_soft.speed_start is not None
    finished = finish_speed_level(hard_soft, None if failure else qdot, hard_soft.speed_start)
    if not finished.converged:
        return qdot, failure
    run.notes.append(f"speed rows: exact minimiser ({finished.route})")
    if failure:
        run.qp_missed = True
        run.notes.append(f"{method} failed ({failure}); not needed")
    return finished.qdot, ""


def _on_active_set(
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
        if float(multipliers.min()) < -MULTIPLIER_TOL * scale:
            return None
    return guess
