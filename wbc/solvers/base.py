"""The solve pipeline every method shares: roles, fallback, bounds, result assembly.

A :class:`SafetySolver` turns a :class:`~wbc.solvers.problem.SafetyProblem` into a
:class:`~wbc.solvers.problem.SafetyResult`. Subclasses implement :meth:`SafetySolver._solve`
(one attempt on the hard/soft split); this module applies the policy of
:mod:`wbc.solvers`: Eq. 47 without contact, the closed forms' uniform scaling into velocity
bounds, the QP checks and the ``kkt`` fallback, the stop, the residuals and the timing.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from time import perf_counter

import numpy as np

from wbc.linalg import DEFAULT_RCOND, damped_lstsq, matrix_rank
from wbc.solvers.damping import AdaptiveDamping, smallest_singular_value
from wbc.solvers.fast_kkt import FastKKT
from wbc.solvers.kkt import (
    ConstraintSplit,
    full_row_rank,
    solve_constrained_lsq,
    split_constraint,
)
from wbc.solvers.priority import Levels, largest_task_scale, lexicographic_solve, polish
from wbc.solvers.problem import SafetyProblem, SafetyResult

PRIORITIES = ("safety", "task")

#: A level counts as given way when it is missed by more than this (m/s or rad/s).
LEVEL_TOL = 1e-9

#: Default acceptance threshold of a QP solution on the hard constraint (∞-norm).
DEFAULT_CONSTRAINT_TOL = 1e-6


class Roles:
    """One solve's hard constraint ``C x = d`` and soft cost ``½‖A x − b‖² + ½ε‖x‖²``.

    Safety priority: ``C = S``, ``d = ṗ_c``, ``A = J``, ``b = ṗ_o``; task priority swaps them.
    The rank of ``C`` is decided lazily: a cheap Cholesky test (or a well-conditioned fast
    ``kkt`` solve, :meth:`mark_full_rank`) proves full row rank on the usual tick; only
    otherwise is the SVD :attr:`split` computed (its cost: benchmarks/README.md, code choices).
    """

    __slots__ = (
        "cost_rows",
        "cost_target",
        "constraint_rows",
        "constraint_target",
        "damping",
        "lower",
        "upper",
        "ineq_rows",
        "ineq_lower",
        "extra_damping",
        "_rcond",
        "_split",
        "_full_rank",
    )

    def __init__(
        self,
        cost_rows: np.ndarray,
        cost_target: np.ndarray,
        constraint_rows: np.ndarray,
        constraint_target: np.ndarray,
        damping: float,
        lower: np.ndarray | None,
        upper: np.ndarray | None,
        rcond: float = DEFAULT_RCOND,
        ineq_rows: np.ndarray | None = None,
        ineq_lower: np.ndarray | None = None,
    ) -> None:
        self.cost_rows, self.cost_target = cost_rows, cost_target
        self.constraint_rows, self.constraint_target = constraint_rows, constraint_target
        self.damping, self.lower, self.upper = damping, lower, upper
        # Inequality rows G x ≥ h (non-penetration), held above the hard constraint.
        n = cost_rows.shape[1]
        self.ineq_rows = np.zeros((0, n)) if ineq_rows is None else ineq_rows
        self.ineq_lower = np.zeros(0) if ineq_lower is None else ineq_lower
        # λ² of the adaptive damping (:mod:`.damping`), already included in ``damping``.
        self.extra_damping = 0.0
        self._rcond = rcond
        self._split: ConstraintSplit | None = None
        self._full_rank: bool | None = None

    @property
    def split(self) -> ConstraintSplit:
        """SVD split of ``C`` (computed on first use)."""
        if self._split is None:
            self._split = split_constraint(self.constraint_rows, self._rcond)
        return self._split

    def mark_full_rank(self) -> None:
        """A well-conditioned fast solve proved that ``C`` has full row rank."""
        self._full_rank = True

    @property
    def full_rank(self) -> bool:
        """``C`` provably has full row rank (cheap test first, SVD only if it is unsure)."""
        if self._full_rank is None:
            self._full_rank = full_row_rank(self.constraint_rows) or not self.split.rank_deficient
        return self._full_rank

    @property
    def rows(self) -> int:
        return self.constraint_rows.shape[0]

    @property
    def n_ineq(self) -> int:
        return self.ineq_rows.shape[0]

    @property
    def rank(self) -> int:
        return self.rows if self.full_rank else self.split.rank

    @property
    def rank_deficient(self) -> bool:
        return not self.full_rank

    def feasible_rhs(self, rhs: np.ndarray) -> np.ndarray:
        """The part of ``d`` that ``C x = d`` can meet (``d`` itself at full row rank)."""
        return rhs if self.full_rank else self.split.feasible_rhs(rhs)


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
    # The usual tick is inside: two comparisons decide it before any array is built.
    if (lower is None or (qdot >= lower).all()) and (upper is None or (qdot <= upper).all()):
        return qdot, 1.0, ""
    lo = np.full_like(qdot, -np.inf) if lower is None else lower
    hi = np.full_like(qdot, np.inf) if upper is None else upper
    if np.any(lo > 0.0) or np.any(hi < 0.0):
        return np.clip(qdot, lo, hi), 0.0, "bounds exclude zero velocity: command clipped"
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio_hi = np.where(qdot > hi, hi / qdot, 1.0)
        ratio_lo = np.where(qdot < lo, lo / qdot, 1.0)
    alpha = float(min(ratio_hi.min(), ratio_lo.min(), 1.0))
    # α = hi/q̇ can round α q̇ one ulp past hi: the projection makes it exact.
    scaled = project_into_bounds(alpha * qdot, lower, upper)
    return scaled, alpha, f"command scaled by {alpha:.6g} into the velocity bounds"


def project_into_bounds(
    qdot: np.ndarray, lower: np.ndarray | None, upper: np.ndarray | None
) -> np.ndarray:
    """``min(max(q̇, lower), upper)``: the nearest point of the box (a copy only if needed)."""
    if (lower is None or (qdot >= lower).all()) and (upper is None or (qdot <= upper).all()):
        return qdot
    out = qdot if lower is None else np.maximum(qdot, lower)
    return out if upper is None else np.minimum(out, upper)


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
        #: Adaptive damping near singularities of the task on the contact null space
        #: (:mod:`.damping`); ``make_solver(..., adaptive_damping=None)`` switches it off.
        self.adaptive_damping: AdaptiveDamping | None = None
        self._fast: dict[tuple[int, int, int], FastKKT] = {}

    def __repr__(self) -> str:
        return f"{type(self).__name__}(method={self.method!r}, priority={self.priority!r})"

    def reset(self) -> None:
        """Forget everything earlier ticks left behind (live solvers, warm starts, buffers).

        Afterwards the solver behaves exactly like a freshly built one with the same options.
        """
        self._fast.clear()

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
        task_scale = 1.0
        task_unoptimised = False
        bounded = lower is not None or upper is not None
        roles: Roles | None = None

        normal = problem.normal_rows is not None and problem.normal_rows.shape[0] > 0
        if not problem.contacts and not normal and (not self.is_qp or not bounded):
            eps = eps + self._extra_damping(problem.J, None)
            qdot = self.fast_solve(problem.J, problem.v_task, S, v_contact, eps)
            if qdot is None:
                qdot = damped_lstsq(problem.J, problem.v_task, eps, self.rcond)  # Eq. 47
            notes.append("no contact: Eq. 47, q̇ = J^I ṗ_o")
            if bounded:
                qdot, alpha, note = scale_into_bounds(qdot, lower, upper)
                status = "scaled" if alpha < 1.0 else status
                notes.append(note)
        else:
            roles = self._roles(problem, S, v_contact)
            roles.extra_damping = self._extra_damping(
                roles.cost_rows, roles.split.null_basis if roles.rows else None
            )
            roles.damping = eps = eps + roles.extra_damping
            attempt = self._attempt(problem, roles)
            qdot, iterations = attempt.qdot, attempt.iterations
            if attempt.message:
                notes.append(attempt.message)
            failure = self._check(attempt, roles) if self.is_qp else ""
            if failure:
                method, status, fallback = "kkt", "fallback", True
                notes.append(f"{self.method} failed ({failure}); kkt closed form used")
                qdot = self.fast_solve(
                    roles.cost_rows,
                    roles.cost_target,
                    roles.constraint_rows,
                    roles.constraint_target,
                    eps,
                )
                if qdot is None:
                    qdot = solve_constrained_lsq(
                        roles.cost_rows,
                        roles.cost_target,
                        roles.constraint_rows,
                        roles.constraint_target,
                        eps,
                        self.rcond,
                        roles.split,
                    )
                else:
                    roles.mark_full_rank()
            # A non-finite closed form is not repaired: it stops below (fault policy).
            if (bounded or normal) and np.all(np.isfinite(qdot)):
                levels = Levels.build(problem.n, lower, upper, *_rows(problem))
                if self.is_qp and not fallback:
                    qdot = self._polish(qdot, roles, levels)
                    if not normal:
                        # Within the limits bit for bit (a solver leaves ~1e-9 outside).
                        qdot = project_into_bounds(qdot, lower, upper)
                else:
                    qdot, task_scale, how, note = self._prioritise(
                        problem, roles, levels, qdot, kkt=fallback
                    )
                    notes.append(note)
                    if how.startswith("lexicographic"):
                        method = "lexicographic"
                        # Higher levels held, the task level not optimised: said so.
                        task_unoptimised = how == "lexicographic_partial"
                    elif how == "scaled" and not fallback:
                        status = "scaled"
            if roles.rank_deficient:
                notes.append(
                    f"hard constraint rank {roles.rank} < {roles.rows} rows: only its "
                    "feasible (least-squares) part can be met"
                )

        # One dot product tells a finite command (the elementwise test only when it is not).
        if not math.isfinite(float(qdot @ qdot)) and not np.all(np.isfinite(qdot)):
            qdot = np.zeros(problem.n)
            method, status, fallback = "stop", "stopped", True
            notes.append("no finite command: stopped (zero velocity)")

        rows = S.shape[0]
        if rows == 0:
            contact_rank, rank_deficient, full_contact = 0, False, True
        elif self.priority == "safety":
            contact_rank, rank_deficient = roles.rank, roles.rank_deficient
            full_contact = not rank_deficient
        else:
            full_contact = full_row_rank(S)
            contact_rank = rows if full_contact else matrix_rank(S, self.rcond)
            rank_deficient = roles.rank_deficient
        if rows:
            contact_error = (S @ qdot - v_contact).tolist()
            contact_residual = max(map(abs, contact_error))
        else:
            contact_residual = 0.0
        if full_contact:
            feasible_residual = contact_residual
        else:
            split = roles.split if self.priority == "safety" else split_constraint(S, self.rcond)
            feasible_residual = float(np.abs(S @ qdot - split.feasible_rhs(v_contact)).max())
        task_error = problem.J @ qdot - problem.v_task
        normal_violation = 0.0
        if normal:
            inward = problem.normal_lower - problem.normal_rows @ qdot
            normal_violation = max(0.0, float(inward.max()))
        bound_violation = 0.0
        if bounded:
            bound_violation = _bound_excess(qdot, lower, upper)
        hard_residual = contact_residual if self.priority == "safety" else 0.0
        if self.priority == "task" and roles is not None and roles.rows:
            hard_residual = float(np.abs(task_error).max())
        hard_name = "contact" if self.priority == "safety" else "task"
        soft_name = "task" if self.priority == "safety" else "contact"
        relaxed = ""
        if normal_violation > LEVEL_TOL:
            relaxed = "non_penetration"
        elif bound_violation > LEVEL_TOL:
            relaxed = "recovery"
        elif roles is not None and roles.rows and hard_residual > self.constraint_tol:
            relaxed = hard_name
        elif task_scale < 1.0:
            relaxed = soft_name
        if status != "stopped" and relaxed and relaxed != soft_name:
            status = f"{relaxed}_relaxed"
        elif status != "stopped" and task_unoptimised:
            status, relaxed = "task_unoptimised", relaxed or soft_name
        return SafetyResult(
            qdot=qdot,
            method=method,
            requested_method=self.method,
            status=status,
            contact_residual=float(contact_residual),
            task_residual=math.sqrt(float(task_error @ task_error)),
            contact_rank=contact_rank,
            rank_deficient=rank_deficient,
            iterations=iterations,
            solve_time=perf_counter() - start,
            fallback=fallback,
            message="; ".join(n for n in notes if n),
            feasible_contact_residual=float(feasible_residual),
            priority=self.priority,
            normal_violation=normal_violation,
            bound_violation=bound_violation,
            task_scale=task_scale,
            relaxed_level=relaxed,
        )

    def _extra_damping(self, A: np.ndarray, null_basis: np.ndarray | None) -> float:
        """``λ²(σ_min(A N))`` of the adaptive damping (0 when it is off)."""
        adaptive = self.adaptive_damping
        if adaptive is None or not adaptive.enabled:
            return 0.0
        return adaptive.extra(smallest_singular_value(A, null_basis))

    # ------------------------------------------------------------------ priority order
    def _polish(self, qdot: np.ndarray, roles: Roles, levels: Levels) -> np.ndarray:
        """A QP solution that misses a bound or row by its tolerance, made exact there."""
        if levels.met(qdot, 0.0):
            return qdot
        C, d = roles.constraint_rows, roles.constraint_target
        if C.shape[0] and roles.rank_deficient:
            C, d = roles.split.reduced(C, d)
        qdot = polish(qdot, C, d, levels.G, levels.h, levels.lower, levels.upper)
        return np.clip(qdot, levels.box_lower, levels.box_upper)

    def _prioritise(
        self, problem: SafetyProblem, roles: Roles, levels: Levels, qdot: np.ndarray, kkt: bool
    ) -> tuple[np.ndarray, float, str, str]:
        """A closed form's command made to hold the levels (:mod:`.priority`).

        Returns ``(q̇, α, how, note)`` with ``how`` one of ``"exact"`` (the closed form as it
        is), ``"scaled"`` (its task part scaled by ``α``) or ``"lexicographic"``.
        """
        if levels.met(qdot):
            return qdot, 1.0, "exact", ""
        x_hard, x_soft = self._parts(problem, roles, kkt)
        alpha = largest_task_scale(x_hard, x_soft, levels)
        # α = 0 stops the task entirely: the lexicographic solve may still move it.
        if alpha is not None and alpha > 0.0:
            # Clipped into the bounds: at the boundary α leaves rounding outside them.
            qdot = np.clip(x_hard + alpha * x_soft, levels.lower, levels.upper)
            return (
                qdot,
                alpha,
                "scaled",
                (f"soft part scaled by {alpha:.6g} into the bounds and rows; hard part kept"),
            )
        lex = lexicographic_solve(
            roles.cost_rows,
            roles.cost_target,
            roles.damping,
            roles.constraint_rows,
            roles.constraint_target,
            levels,
            self.rcond,
            self.constraint_tol,
        )
        note = "closed form and its scaled soft part miss the bounds/rows: lexicographic solve"
        how = "lexicographic" if lex.task_optimal else "lexicographic_partial"
        return lex.qdot, 1.0, how, "; ".join(m for m in (note, lex.message) if m)

    def _parts(
        self, problem: SafetyProblem, roles: Roles, kkt: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """The closed form's two linear parts: hard target alone, soft target alone."""
        A, b, C, d = (
            roles.cost_rows,
            roles.cost_target,
            roles.constraint_rows,
            roles.constraint_target,
        )
        hard_part = self._kkt(A, np.zeros_like(b), C, d, roles)
        return hard_part, self._kkt(A, b, C, np.zeros_like(d), roles)

    def _kkt(
        self, A: np.ndarray, b: np.ndarray, C: np.ndarray, d: np.ndarray, roles: Roles
    ) -> np.ndarray:
        x = self.fast_solve(A, b, C, d, roles.damping)
        if x is None:
            return solve_constrained_lsq(A, b, C, d, roles.damping, self.rcond, roles.split)
        return x

    def fast_solve(
        self, A: np.ndarray, b: np.ndarray, C: np.ndarray, d: np.ndarray, damping: float
    ) -> np.ndarray | None:
        """The ``kkt`` minimiser by one LAPACK solve (:mod:`.fast_kkt`), ``None`` if declined.

        Stateless apart from the buffers (the answer never depends on earlier ticks), so a
        QP's ``kkt`` fallback is bit-identical to the ``kkt`` method on the same problem.
        """
        key = (A.shape[0], C.shape[0], A.shape[1])
        fast = self._fast.get(key)
        if fast is None:
            fast = self._fast[key] = FastKKT(*key)
        return fast.solve(A, b, C, d, damping)

    def _roles(self, problem: SafetyProblem, S: np.ndarray, v_contact: np.ndarray) -> Roles:
        if self.priority == "safety":
            hard, target, soft, soft_target = S, v_contact, problem.J, problem.v_task
        else:
            hard, target, soft, soft_target = problem.J, problem.v_task, S, v_contact
        return Roles(
            soft,
            soft_target,
            hard,
            target,
            problem.regularization,
            problem.qdot_lower,
            problem.qdot_upper,
            self.rcond,
            problem.normal_rows,
            problem.normal_lower,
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
            residual = np.abs(C @ x - roles.feasible_rhs(d)).max()
            if residual > self.constraint_tol:
                return f"hard-constraint residual {residual:.3g} > {self.constraint_tol:.3g}"
        if roles.lower is not None and np.any(x < roles.lower - self.constraint_tol):
            return "velocity lower bound violated"
        if roles.upper is not None and np.any(x > roles.upper + self.constraint_tol):
            return "velocity upper bound violated"
        if roles.n_ineq and np.any(roles.ineq_rows @ x < roles.ineq_lower - self.constraint_tol):
            return "non-penetration row violated"
        return ""


def _rows(problem: SafetyProblem) -> tuple[np.ndarray | None, np.ndarray | None]:
    return problem.normal_rows, problem.normal_lower


def _bound_excess(x: np.ndarray, lower: np.ndarray | None, upper: np.ndarray | None) -> float:
    """Largest excess of ``x`` over its bounds (0 inside)."""
    excess = 0.0
    if lower is not None:
        excess = max(excess, float((lower - x).max()))
    if upper is not None:
        excess = max(excess, float((x - upper).max()))
    return excess
