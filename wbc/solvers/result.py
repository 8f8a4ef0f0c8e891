"""The result of one solve: its residuals, ranks and status, from the final command.

Computed where the :class:`SafetyResult` is built (as qpsolvers'
``Solution`` does), from the command the pipeline of :mod:`wbc.solvers.base` settled on and
the :class:`Run` record its stages filled: which method answered, whether it fell back or
stopped, the task scale. The status names the highest priority level that gave way
(``docs/safety_model.md``): non-penetration, then the joint recovery bounds, then the hard
constraint, then the soft one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from time import perf_counter
from typing import TYPE_CHECKING

import numpy as np

from wbc.linalg import matrix_rank
from wbc.solvers.hard_soft import HardSoftProblem
from wbc.solvers.kkt import full_row_rank, split_constraint
from wbc.solvers.problem import SafetyProblem

if TYPE_CHECKING:
    from wbc.solvers.base import SafetySolver


@dataclass(frozen=True)
class SafetyResult:
    """What a solve returns. ``qdot`` is always finite (see ``fallback`` / ``status``).

    Attributes:
        qdot: joint velocity command (n).
        method: the method that produced ``qdot`` (after any fallback).
        requested_method: the method asked for.
        status: ``"solved"``, ``"fallback"`` (the requested solver failed and ``kkt`` was used),
            ``"scaled"`` (Eq. 47 scaled into the velocity bounds without contact or row, or a
            closed form's task part scaled where it misses only the speed rows),
            ``"contact_relaxed"`` / ``"recovery_relaxed"`` / ``"non_penetration_relaxed"``
            (that level of the priority order gave way, see ``relaxed_level``),
            ``"task_unoptimised"`` (the higher levels held, the lexicographic task level
            stopped at its iteration cap) or ``"stopped"`` (no safe command existed;
            ``qdot`` is zero).
        contact_residual: ``‖S q̇ − ṗ_c‖∞`` (0 without contact).
        task_residual: ``‖J q̇ − ṗ_o‖₂``, the EE deviation.
        contact_rank: numerical rank of the stacked contact rows ``S``.
        rank_deficient: the hard constraint's rows (``S`` for safety priority, ``J`` for task
            priority) have fewer independent rows than entries; only the feasible
            (least-squares) part of the constraint can be met.
        iterations: solver iterations, when the solver reports them.
        solve_time: wall time of the solve (s).
        fallback: a fallback was used (``kkt`` after a QP failure, or a stop).
        message: what happened, for logs.
        feasible_contact_residual: ``‖S q̇ − P ṗ_c‖∞`` with ``P`` the projection onto
            ``range(S)``: the residual on the part of the constraint that can be met (equal to
            ``contact_residual`` when ``S`` has full row rank).
        priority: ``"safety"`` (contact hard, EE task soft) or ``"task"`` (the reverse).
        normal_violation: ``max(0, max_i(h_i − G_i q̇))`` (m/s): how far the command goes
            into an obstacle beyond what ``normal_lower`` allows (0 without normal rows).
        bound_violation: largest excess of ``q̇`` over ``qdot_lower``/``qdot_upper`` (rad/s);
            non-zero only where a position-limit recovery bound gave way to (b).
        task_scale: the factor ``α ∈ [0, 1]`` of a ``"scaled"`` command (1 otherwise).
        relaxed_level: the highest level of the priority order that gave way: ``""`` (none),
            ``"task"`` (a ``"scaled"`` command), ``"contact"`` (the equality missed by more than
            the tolerance), ``"recovery"`` (a position-limit recovery bound), or
            ``"non_penetration"`` (see ``docs/safety_model.md``).
        speed_violation: ``max(0, max_i(h_s,i − G_s,i q̇))`` against the given speed rows
            (m/s; 0 without them): non-zero only where a row gave way to the reaction.
        speed_relaxed: how many speed rows gave way to the reaction (level (c′)).
        qp_missed: the QP backend failed on a QP with speed rows (e.g. its time budget) and
            the exact active-set method answered instead (:mod:`wbc.solvers.speed_level`):
            the command is the same as if it had not.
        exact_finish: how a QP answer without speed rows was finished to the exact
            minimiser (:mod:`wbc.solvers.exact_finish`): ``"active set"`` (the backend's),
            ``"active-set method"``, ``"failed"`` (the backend's answer used as it came), or
            ``""`` (no QP answer finished this way: a closed form, a fallback, speed rows).
    """

    qdot: np.ndarray
    method: str
    requested_method: str
    status: str
    contact_residual: float
    task_residual: float
    contact_rank: int
    rank_deficient: bool
    iterations: int | None
    solve_time: float
    fallback: bool
    message: str = ""
    feasible_contact_residual: float = 0.0
    priority: str = "safety"
    normal_violation: float = 0.0
    bound_violation: float = 0.0
    task_scale: float = 1.0
    relaxed_level: str = ""
    speed_violation: float = 0.0
    speed_relaxed: int = 0
    qp_missed: bool = False
    exact_finish: str = ""


#: A level counts as given way when it is missed by more than this (m/s or rad/s).
LEVEL_TOL = 1e-9


@dataclass
class Run:
    """What the stages of one :meth:`SafetySolver.solve` decided, for its result."""

    method: str
    status: str = "solved"
    fallback: bool = False
    iterations: int | None = None
    notes: list[str] = field(default_factory=list)
    task_scale: float = 1.0
    task_unoptimised: bool = False
    speed_relaxed: int = 0
    qp_missed: bool = False
    exact_finish: str = ""


def finite_or_stop(qdot: np.ndarray, n: int, run: Run) -> np.ndarray:
    """The command, or a stop (zero velocity) if it is not finite (the fault policy)."""
    # One dot product tells a finite command (the elementwise test only when it is not).
    if not math.isfinite(float(qdot @ qdot)) and not np.all(np.isfinite(qdot)):
        run.method, run.status, run.fallback = "stop", "stopped", True
        run.notes.append("no finite command: stopped (zero velocity)")
        return np.zeros(n)
    return qdot


def _bound_excess(x: np.ndarray, lower: np.ndarray | None, upper: np.ndarray | None) -> float:
    """Largest excess of ``x`` over its bounds (0 inside)."""
    excess = 0.0
    if lower is not None:
        excess = max(excess, float((lower - x).max()))
    if upper is not None:
        excess = max(excess, float((x - upper).max()))
    return excess


def build_result(
    solver: SafetySolver,
    problem: SafetyProblem,
    S: np.ndarray,
    v_contact: np.ndarray,
    qdot: np.ndarray,
    hard_soft: HardSoftProblem | None,
    run: Run,
    start: float,
) -> SafetyResult:
    """The result with its residuals, ranks and status, computed from the final ``q̇``."""
    contact_rank, rank_deficient, full_contact = _contact_rank(solver, S, hard_soft)
    contact_residual = max(map(abs, (S @ qdot - v_contact).tolist())) if S.shape[0] else 0.0
    if full_contact:
        feasible_residual = contact_residual
    else:
        # Safety priority: S is the hard constraint, whose split the solve made.
        split = (
            hard_soft.split
            if solver.priority == "safety" and hard_soft is not None
            else split_constraint(S, solver.rcond)
        )
        feasible_residual = float(np.abs(S @ qdot - split.feasible_rhs(v_contact)).max())
    task_error = problem.J @ qdot - problem.v_task
    normal_violation = 0.0
    if problem.normal_rows is not None and problem.normal_rows.shape[0] > 0:
        inward = problem.normal_lower - problem.normal_rows @ qdot
        normal_violation = max(0.0, float(inward.max()))
    bound_violation = _bound_excess(qdot, problem.qdot_lower, problem.qdot_upper)
    speed_violation = 0.0
    if problem.speed_rows is not None and problem.speed_rows.shape[0] > 0:
        over = problem.speed_lower - problem.speed_rows @ qdot
        speed_violation = max(0.0, float(over.max()))
    hard_rows = hard_soft is not None and hard_soft.rows > 0
    if solver.priority == "safety":
        hard_residual = contact_residual
    else:
        hard_residual = float(np.abs(task_error).max()) if hard_rows else 0.0
    status, relaxed = _status(
        solver,
        run,
        normal_violation,
        bound_violation,
        hard_rows and hard_residual > solver.constraint_tol,
    )
    return SafetyResult(
        qdot=qdot,
        method=run.method,
        requested_method=solver.method,
        status=status,
        contact_residual=float(contact_residual),
        task_residual=math.sqrt(float(task_error @ task_error)),
        contact_rank=contact_rank,
        rank_deficient=rank_deficient,
        iterations=run.iterations,
        solve_time=perf_counter() - start,
        fallback=run.fallback,
        message="; ".join(n for n in run.notes if n),
        feasible_contact_residual=float(feasible_residual),
        priority=solver.priority,
        normal_violation=normal_violation,
        bound_violation=bound_violation,
        task_scale=run.task_scale,
        relaxed_level=relaxed,
        speed_violation=speed_violation,
        speed_relaxed=run.speed_relaxed,
        qp_missed=run.qp_missed,
        exact_finish=run.exact_finish,
    )


def _contact_rank(
    solver: SafetySolver, S: np.ndarray, hard_soft: HardSoftProblem | None
) -> tuple[int, bool, bool]:
    """``(rank of S, hard constraint rank-deficient, S of full row rank)``."""
    rows = S.shape[0]
    if rows == 0 or hard_soft is None:
        return 0, False, True
    if solver.priority == "safety":
        return hard_soft.rank, hard_soft.rank_deficient, not hard_soft.rank_deficient
    full_contact = full_row_rank(S)
    contact_rank = rows if full_contact else matrix_rank(S, solver.rcond)
    return contact_rank, hard_soft.rank_deficient, full_contact


def _status(
    solver: SafetySolver,
    run: Run,
    normal_violation: float,
    bound_violation: float,
    hard_missed: bool,
) -> tuple[str, str]:
    """The status and the level given way, highest first (``""``: none)."""
    hard_name = "contact" if solver.priority == "safety" else "task"
    soft_name = "task" if solver.priority == "safety" else "contact"
    relaxed = ""
    if normal_violation > LEVEL_TOL:
        relaxed = "non_penetration"
    elif bound_violation > LEVEL_TOL:
        relaxed = "recovery"
    elif hard_missed:
        relaxed = hard_name
    elif run.task_scale < 1.0:
        relaxed = soft_name
    status = run.status
    if status != "stopped" and relaxed and relaxed != soft_name:
        status = f"{relaxed}_relaxed"
    elif status != "stopped" and run.task_unoptimised:
        status, relaxed = "task_unoptimised", relaxed or soft_name
    return status, relaxed
