"""Accuracy beside speed: what each row's joint velocities achieve, tick by tick.

For tick ``k`` with contact rows ``S = Vᵀ J*`` and right-hand side ``ṗ_c`` (Eq. 21):

* contact residual ``‖S q̇ − ṗ_c‖∞`` — recomputed here from the problem, not taken from the
  solver's own report;
* task residual ``‖J q̇ − ṗ_o‖₂`` — the EE deviation the safety-priority solve minimises;
* relative gap to ``kkt`` ``‖q̇ − q̇_kkt‖₂ / ‖q̇_kkt‖₂`` — meaningful as an equivalence check
  only where the minimiser is unique (``[J; S]`` of full column rank, docs/equivalences.md §1).

Each figure is reported as its worst case (max) over the ticks.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from wbc.errors import InvalidInputError
from wbc.solvers.problem import SafetyProblem

#: Floor for ``‖q̇_kkt‖`` so that a zero reference does not divide by zero.
_REFERENCE_FLOOR = 1e-12


def contact_residuals(problems: Sequence[SafetyProblem], qdot: np.ndarray) -> np.ndarray:
    """``‖S q̇ − ṗ_c‖∞`` per tick (0 where a problem has no contact)."""
    out = np.zeros(len(problems))
    for k, problem in enumerate(problems):
        S, v_contact = problem.contact_matrix()
        if S.shape[0]:
            out[k] = float(np.max(np.abs(S @ qdot[k] - v_contact)))
    return out


def task_residuals(problems: Sequence[SafetyProblem], qdot: np.ndarray) -> np.ndarray:
    """``‖J q̇ − ṗ_o‖₂`` per tick."""
    return np.array(
        [float(np.linalg.norm(p.J @ qdot[k] - p.v_task)) for k, p in enumerate(problems)]
    )


def relative_gaps(qdot: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``‖q̇ − q̇_ref‖₂ / ‖q̇_ref‖₂`` per tick (rows of T × n arrays)."""
    scale = np.maximum(np.linalg.norm(reference, axis=1), _REFERENCE_FLOOR)
    return np.linalg.norm(qdot - reference, axis=1) / scale


def accuracy_summary(
    problems: Sequence[SafetyProblem],
    qdot: np.ndarray,
    reference: np.ndarray | None,
    enforces_contact: bool = True,
) -> dict[str, Any]:
    """Worst-case accuracy figures of one row over all ticks.

    Args:
        problems: the problem of each tick.
        qdot: T × n joint velocities the row produced.
        reference: T × n ``kkt`` velocities on the same ticks, or ``None`` for no comparison.
        enforces_contact: ``False`` for a peer that has no contact constraint; its contact
            residual is then reported as ``None`` (not a figure of merit for that job).
    """
    if not np.all(np.isfinite(qdot)):
        raise InvalidInputError("a benchmark row produced a non-finite joint velocity")
    contact = float(np.max(contact_residuals(problems, qdot))) if enforces_contact else None
    gaps = relative_gaps(qdot, reference) if reference is not None else None
    return {
        "contact_residual": contact,
        "task_residual": float(np.max(task_residuals(problems, qdot))),
        "rel_gap_to_kkt": float(np.max(gaps)) if gaps is not None else None,
        "rel_gap_to_kkt_median": float(np.median(gaps)) if gaps is not None else None,
    }
