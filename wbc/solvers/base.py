"""The solve pipeline every method shares: roles, fallback, bounds, result assembly.

A :class:`SafetySolver` turns a :class:`~wbc.solvers.problem.SafetyProblem` into a
:class:`~wbc.solvers.problem.SafetyResult`. Subclasses implement :meth:`SafetySolver._solve`
(one attempt on the hard/soft split); this module applies the policy of
:mod:`wbc.solvers`: Eq. 47 without contact, the closed forms' uniform scaling into velocity
bounds, the QP checks and the ``kkt`` fallback, the stop, the residuals and the timing.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from time import perf_counter

import numpy as np

from wbc.linalg import DEFAULT_RCOND, damped_lstsq, matrix_rank
from wbc.solvers.kkt import ConstraintSplit, solve_constrained_lsq, split_constraint
from wbc.solvers.problem import SafetyProblem, SafetyResult

PRIORITIES = ("safety", "task")

#: Default acceptance threshold of a QP solution on the hard constraint (∞-norm).
DEFAULT_CONSTRAINT_TOL = 1e-6


@dataclass(frozen=True)
class Roles:
    """One solve's hard constraint ``C x = d`` and soft cost ``½‖A x − b‖² + ½ε‖x‖²``.

    Safety priority: ``C = S``, ``d = ṗ_c``, ``A = J``, ``b = ṗ_o``; task priority swaps them.
    """

    cost_rows: np.ndarray
    cost_target: np.ndarray
    constraint_rows: np.ndarray
    constraint_target: np.ndarray
    damping: float
    split: ConstraintSplit
    lower: np.ndarray | None
    upper: np.ndarray | None


@dataclass(frozen=True)
class Attempt:
    """What one method's own solve produced (before the pipeline's checks)."""

    qdot: np.ndarray
    converged: bool = True
    iterations: int | None = None
    message: str = ""


def scale_into_bounds(
    qdot: np.ndarray, lower: np.ndarray | None, upper: np.ndarray | None
) -> tuple[np.ndarray, float, str]:
    """Uniform scaling ``α q̇``, ``α ∈ [0, 1]`` as large as the bounds allow.

    Scaling the whole command keeps its direction, hence the direction of both the contact
    and the EE velocities (``S (α q̇) = α ṗ_c``): the reaction slows down but does not turn.
    If the bounds exclude zero (no ``α`` works) the command is clipped instead.
    """
    lo = np.full_like(qdot, -np.inf) if lower is None else lower
    hi = np.full_like(qdot, np.inf) if upper is None else upper
    if np.all(qdot >= lo) and np.all(qdot <= hi):
        return qdot, 1.0, ""
    if np.any(lo > 0.0) or np.any(hi < 0.0):
        return np.clip(qdot, lo, hi), 0.0, "bounds exclude zero velocity: command clipped"
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio_hi = np.where(qdot > hi, hi / qdot, 1.0)
        ratio_lo = np.where(qdot < lo, lo / qdot, 1.0)
    alpha = float(min(ratio_hi.min(), ratio_lo.min(), 1.0))
    return alpha * qdot, alpha, f"command scaled by {alpha:.6g} into the velocity bounds"


class SafetySolver(ABC):
    """Solve the safety-priority (or task-priority) problem; hold it across ticks.

    Args:
        priority: ``"safety"`` (contact hard, Eq. 40 / the QP) or ``"task"`` (EE task hard).
        rcond: relative singular-value threshold for ranks and robust inverses.
        constraint_tol: QP methods only: largest accepted ``‖C q̇ − d‖∞`` on the feasible part
            of the hard constraint (and bound violation); above it the ``kkt`` fallback runs.
    """

    #: Name of the method (``"kkt"``, ``"paper"``, ``"osqp"``, ...).
    method: str = ""
    #: QP methods enforce bounds as constraints; closed forms scale into them.
    is_qp: bool = False

    def __init__(
        self,
        *,
        priority: str = "safety",
        rcond: float = DEFAULT_RCOND,
        constraint_tol: float = DEFAULT_CONSTRAINT_TOL,
    ) -> None:
        if priority not in PRIORITIES:
            raise ValueError(f"priority must be one of {PRIORITIES}, got {priority!r}")
        if not (np.isfinite(rcond) and 0.0 < rcond < 1.0):
            raise ValueError(f"rcond must lie in (0, 1), got {rcond}")
        if not (np.isfinite(constraint_tol) and constraint_tol > 0.0):
            raise ValueError(f"constraint_tol must be a positive number, got {constraint_tol}")
        self.priority = priority
        self.rcond = float(rcond)
        self.constraint_tol = float(constraint_tol)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(method={self.method!r}, priority={self.priority!r})"

    @abstractmethod
    def _solve(self, problem: SafetyProblem, roles: Roles) -> Attempt:
        """One attempt of this method (contact present, or bounds for a QP method)."""

    # ------------------------------------------------------------------ pipeline
    def solve(self, problem: SafetyProblem) -> SafetyResult:
        """Solve one tick; never returns a non-finite ``qdot`` (see :mod:`wbc.solvers`)."""
        if not isinstance(problem, SafetyProblem):
            raise ValueError(f"expected a SafetyProblem, got {type(problem).__name__}")
        start = perf_counter()
        S, v_contact = problem.contact_matrix()
        eps = problem.regularization
        lower, upper = problem.qdot_lower, problem.qdot_upper
        method, status, fallback, iterations, notes = self.method, "solved", False, None, []

        if not problem.has_contact and (not self.is_qp or not problem.has_bounds):
            qdot = damped_lstsq(problem.J, problem.v_task, eps, self.rcond)  # Eq. 47
            notes.append("no contact: Eq. 47, q̇ = J^I ṗ_o")
            split = split_constraint(S, self.rcond)
            if problem.has_bounds:
                qdot, alpha, note = scale_into_bounds(qdot, lower, upper)
                status = "scaled" if alpha < 1.0 else status
                notes.append(note)
        else:
            roles = self._roles(problem, S, v_contact)
            split = roles.split
            attempt = self._attempt(problem, roles)
            qdot, iterations = attempt.qdot, attempt.iterations
            if attempt.message:
                notes.append(attempt.message)
            failure = self._check(attempt, roles) if self.is_qp else ""
            if failure:
                method, status, fallback = "kkt", "fallback", True
                notes.append(f"{self.method} failed ({failure}); kkt closed form used")
                qdot = solve_constrained_lsq(
                    roles.cost_rows, roles.cost_target, roles.constraint_rows,
                    roles.constraint_target, eps, self.rcond, roles.split,
                )
            if problem.has_bounds and (not self.is_qp or fallback):
                qdot, alpha, note = scale_into_bounds(qdot, lower, upper)
                if alpha < 1.0 and not fallback:
                    status = "scaled"
                notes.append(note)
            if split.rank_deficient:
                notes.append(
                    f"hard constraint rank {split.rank} < {split.rows} rows: only its "
                    "feasible (least-squares) part can be met"
                )

        if not np.all(np.isfinite(qdot)):
            qdot = np.zeros(problem.n)
            method, status, fallback = "stop", "stopped", True
            notes.append("no finite command: stopped (zero velocity)")

        contact_rank = split.rank if self.priority == "safety" else matrix_rank(S, self.rcond)
        if self.priority == "safety" or not problem.has_contact:
            feasible_rhs = split.feasible_rhs(v_contact) if S.shape[0] else v_contact
        else:
            feasible_rhs = split_constraint(S, self.rcond).feasible_rhs(v_contact)
        contact_error = S @ qdot - v_contact
        return SafetyResult(
            qdot=qdot,
            method=method,
            requested_method=self.method,
            status=status,
            contact_residual=float(np.abs(contact_error).max(initial=0.0)),
            task_residual=float(np.linalg.norm(problem.J @ qdot - problem.v_task)),
            contact_rank=contact_rank,
            rank_deficient=split.rank_deficient,
            iterations=iterations,
            solve_time=perf_counter() - start,
            fallback=fallback,
            message="; ".join(n for n in notes if n),
            feasible_contact_residual=float(np.abs(S @ qdot - feasible_rhs).max(initial=0.0)),
            priority=self.priority,
        )

    def _roles(self, problem: SafetyProblem, S: np.ndarray, v_contact: np.ndarray) -> Roles:
        if self.priority == "safety":
            hard, target, soft, soft_target = S, v_contact, problem.J, problem.v_task
        else:
            hard, target, soft, soft_target = problem.J, problem.v_task, S, v_contact
        return Roles(
            cost_rows=soft,
            cost_target=soft_target,
            constraint_rows=hard,
            constraint_target=target,
            damping=problem.regularization,
            split=split_constraint(hard, self.rcond),
            lower=problem.qdot_lower,
            upper=problem.qdot_upper,
        )

    def _attempt(self, problem: SafetyProblem, roles: Roles) -> Attempt:
        if not self.is_qp:
            return self._solve(problem, roles)
        try:
            return self._solve(problem, roles)
        except Exception as err:  # noqa: BLE001
            # Any error of a solver library (setup, factorisation, status) is a QP failure:
            # the policy is to report it and fall back, never to let the tick crash.
            return Attempt(np.full(problem.n, np.nan), converged=False, message=f"error: {err}")

    def _check(self, attempt: Attempt, roles: Roles) -> str:
        """Why a QP attempt is not acceptable ("" if it is)."""
        x = attempt.qdot
        if not attempt.converged:
            return attempt.message or "not converged"
        if x.shape != (roles.cost_rows.shape[1],) or not np.all(np.isfinite(x)):
            return "non-finite solution"
        C, d = roles.constraint_rows, roles.constraint_target
        if C.shape[0]:
            residual = np.abs(C @ x - roles.split.feasible_rhs(d)).max()
            if residual > self.constraint_tol:
                return f"hard-constraint residual {residual:.3g} > {self.constraint_tol:.3g}"
        if roles.lower is not None and np.any(x < roles.lower - self.constraint_tol):
            return "velocity lower bound violated"
        if roles.upper is not None and np.any(x > roles.upper + self.constraint_tol):
            return "velocity upper bound violated"
        return ""
