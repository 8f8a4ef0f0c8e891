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

from wbc.solvers.active_set import solve_least_squares
from wbc.solvers.exact_finish import exact_qp_rows, minimiser_on_active_set
from wbc.solvers.hard_soft import HardSoftProblem
from wbc.solvers.result import Run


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
    A, b, mu, E, e, G, h = exact_qp_rows(hard_soft)
    if qp_answer is not None:
        guess = minimiser_on_active_set(A, b, mu, E, e, G, h, qp_answer)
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
