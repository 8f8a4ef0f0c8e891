"""The solve pipeline every method shares: the split, fallback, levels, result assembly.

A :class:`SafetySolver` turns a :class:`~wbc.solvers.problem.SafetyProblem` into a
:class:`~wbc.solvers.result.SafetyResult`. Subclasses implement :meth:`SafetySolver._solve`
(one attempt on the hard/soft split); this module applies the policy of
:mod:`wbc.solvers`: Eq. 47 without contact, the closed forms' uniform scaling into velocity
bounds, the QP checks and the ``kkt`` fallback, the stop, the residuals and the timing.
"""

from __future__ import annotations

from abc import abstractmethod
from time import perf_counter
from typing import Any

import numpy as np

from wbc.linalg import DEFAULT_RCOND, damped_lstsq
from wbc.solvers.damping import AdaptiveDamping, smallest_singular_value
from wbc.solvers.exact_finish import finish_exact_qp
from wbc.solvers.hard_soft import Attempt, HardSoftProblem, scale_into_bounds
from wbc.solvers.kkt import FastKKT, solve_constrained_lsq
from wbc.solvers.priority_order import PriorityOrder
from wbc.solvers.problem import SafetyProblem
from wbc.solvers.result import LEVEL_TOL, Run, SafetyResult, build_result, finite_or_stop
from wbc.solvers.speed_level import finish_speed_qp

PRIORITIES = ("safety", "task")

#: Default acceptance threshold of a QP solution on the hard constraint (∞-norm).
DEFAULT_CONSTRAINT_TOL = 1e-6

#: The arguments every method takes, declared once: by :class:`SafetySolver`'s constructor.
#: A method with keyword options of its own takes these among them and passes them on with
#: :func:`pop_shared_arguments`.
SHARED_ARGUMENTS = ("priority", "rcond", "constraint_tol")


def pop_shared_arguments(options: dict[str, Any]) -> dict[str, Any]:
    """Take :data:`SHARED_ARGUMENTS` out of ``options`` (in place), for ``SafetySolver``."""
    return {name: options.pop(name) for name in SHARED_ARGUMENTS if name in options}


class SafetySolver(PriorityOrder):
    """Solve the safety-priority (or task-priority) problem; hold it across ticks.

    Args:
        priority: ``"safety"`` (contact hard, Eq. 40 / the QP) or ``"task"`` (EE task hard).
        rcond: relative singular-value threshold for ranks and robust inverses.
        constraint_tol: QP methods only: largest accepted ``‖C q̇ − d‖∞`` on the feasible part
            of the hard constraint (and bound violation); above it the ``kkt`` fallback runs.

    Subclass hooks (a subclass of a wbc method can be given to
    ``UnifiedController(..., solver=...)``): ``_solve``, the method's one attempt on the
    hard/soft split; and :meth:`fast_solve`, which every closed-form solve of the pipeline
    (Eq. 47, the ``kkt`` method and its fallback, the closed forms' two parts) tries first,
    the null-space path running only when it returns ``None``.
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
    def _solve(self, problem: SafetyProblem, hard_soft: HardSoftProblem) -> Attempt:
        """One attempt of this method (contact present, or bounds for a QP method)."""

    # ------------------------------------------------------------------ pipeline
    def solve(self, problem: SafetyProblem) -> SafetyResult:
        """Solve one tick; never returns a non-finite ``qdot`` (see :mod:`wbc.solvers`).

        The stages: Eq. 47 when nothing constrains the command, else this method's attempt
        on the hard/soft split (with the ``kkt`` fallback and the priority levels); a stop
        if no finite command came out; the residuals, ranks and status of the result.
        """
        if not isinstance(problem, SafetyProblem):
            raise ValueError(f"expected a SafetyProblem, got {type(problem).__name__}")
        start = perf_counter()
        S, v_contact = problem.contact_matrix()
        run = Run(self.method)
        bounded = problem.qdot_lower is not None or problem.qdot_upper is not None
        normal = problem.normal_rows is not None and problem.normal_rows.shape[0] > 0
        speed = problem.has_speed_rows
        hard_soft: HardSoftProblem | None = None
        if not problem.contacts and not normal and not speed and (not self.is_qp or not bounded):
            qdot = self._unconstrained(problem, S, v_contact, bounded, run)
        else:
            lowered = self._qp_speed_lower(problem, run) if speed and self.is_qp else None
            hard_soft = self._hard_soft(problem, S, v_contact, lowered)
            qdot = self._constrained(problem, hard_soft, bounded, normal or speed, run)
        qdot = finite_or_stop(qdot, problem.n, run)
        return build_result(self, problem, S, v_contact, qdot, hard_soft, run, start)

    def _qp_speed_lower(self, problem: SafetyProblem, run: Run) -> tuple[np.ndarray, np.ndarray]:
        """The speed rows' ``h_s`` for a QP, lowered to the reaction's own where it misses
        them, and the reaction's command (where :mod:`.speed_level` starts).

        The QP holds every inequality row as hard as the contact equality, so rows that the
        reaction alone (this solve with ``ṗ_o = 0``, without the speed rows) misses would make
        the equality give way. Lowered to ``G_s x_reaction`` there, they only keep the task from
        adding to the miss (level (c′) of :mod:`.priority`), and the QP stays feasible at
        ``x_reaction``.
        """
        if self.priority != "safety":
            raise ValueError("speed rows are held below the contact equality: safety priority only")
        reaction = self.solve(problem.replaced(np.zeros(problem.m), drop_speed_rows=True))
        assert problem.speed_rows is not None and problem.speed_lower is not None
        reached = problem.speed_rows @ reaction.qdot
        if (reached >= problem.speed_lower).all():
            return problem.speed_lower, reaction.qdot
        run.speed_relaxed = int(np.count_nonzero(reached < problem.speed_lower - LEVEL_TOL))
        if run.speed_relaxed:
            run.notes.append(
                f"{run.speed_relaxed} speed row(s) lowered to the reaction's own speed (kept)"
            )
        return np.minimum(problem.speed_lower, reached), reaction.qdot

    def _unconstrained(
        self,
        problem: SafetyProblem,
        S: np.ndarray,
        v_contact: np.ndarray,
        bounded: bool,
        run: Run,
    ) -> np.ndarray:
        """No contact, no row: Eq. 47 ``q̇ = J^I ṗ_o``, scaled into the bounds if any."""
        eps = problem.regularization + self._extra_damping(problem.J, None)
        qdot = self.fast_solve(problem.J, problem.v_task, S, v_contact, eps)
        if qdot is None:
            qdot = damped_lstsq(problem.J, problem.v_task, eps, self.rcond)  # Eq. 47
        run.notes.append("no contact: Eq. 47, q̇ = J^I ṗ_o")
        if bounded:
            qdot, alpha, note = scale_into_bounds(qdot, problem.qdot_lower, problem.qdot_upper)
            run.status = "scaled" if alpha < 1.0 else run.status
            run.notes.append(note)
        return qdot

    def _constrained(
        self,
        problem: SafetyProblem,
        hard_soft: HardSoftProblem,
        bounded: bool,
        normal: bool,
        run: Run,
    ) -> np.ndarray:
        """This method's attempt; the ``kkt`` fallback if a QP failed; the priority levels.

        A QP that :func:`fixed_row_conflict` shows infeasible is not attempted (a solver
        would only find that out by iterating into its time budget): the levels are solved
        in order at once.
        """
        known = None
        if self.is_qp and (bounded or normal):
            known = self._known_infeasible(problem, hard_soft, run)
        if known is not None:
            qdot = known
        else:
            qdot = self._attempt_and_hold(problem, hard_soft, bounded, normal, run)
        if hard_soft.rank_deficient:
            run.notes.append(
                f"hard constraint rank {hard_soft.rank} < {hard_soft.rows} rows: only its "
                "feasible (least-squares) part can be met"
            )
        return qdot

    def _attempt_and_hold(
        self,
        problem: SafetyProblem,
        hard_soft: HardSoftProblem,
        bounded: bool,
        normal: bool,
        run: Run,
    ) -> np.ndarray:
        """This method's attempt, its ``kkt`` fallback, then the levels held."""
        attempt = self._attempt(problem, hard_soft)
        qdot, run.iterations = attempt.qdot, attempt.iterations
        if attempt.message:
            run.notes.append(attempt.message)
        failure = self._check(attempt, hard_soft) if self.is_qp else ""
        if self.is_qp and hard_soft.speed_start is not None:  # nearly degenerate: .speed_level
            qdot, failure = finish_speed_qp(hard_soft, qdot, failure, self.method, run)
        elif self.is_qp and not failure:  # flat along the null space: .exact_finish
            qdot = finish_exact_qp(hard_soft, qdot, self.constraint_tol, run)
        if failure:
            run.method, run.status, run.fallback = "kkt", "fallback", True
            run.notes.append(f"{self.method} failed ({failure}); kkt closed form used")
            qdot = self._kkt_closed_form(hard_soft)
        # A non-finite closed form is not repaired: it stops below (fault policy).
        if (bounded or normal) and np.all(np.isfinite(qdot)):
            qdot = self._hold_levels(problem, hard_soft, qdot, normal, run)
        return qdot

    def _kkt_closed_form(self, hard_soft: HardSoftProblem) -> np.ndarray:
        """The ``kkt`` method's solve: the direct path, else the null-space path (ranks).

        Also the QP methods' fallback, on the same split: bit-identical to ``kkt``.
        """
        A, b = hard_soft.cost_rows, hard_soft.cost_target
        C, d = hard_soft.constraint_rows, hard_soft.constraint_target
        qdot = self.fast_solve(A, b, C, d, hard_soft.damping)
        if qdot is None:
            return solve_constrained_lsq(A, b, C, d, hard_soft.damping, self.rcond, hard_soft.split)
        hard_soft.mark_full_rank()
        return qdot

    def _extra_damping(self, A: np.ndarray, null_basis: np.ndarray | None) -> float:
        """``λ²(σ_min(A N))`` of the adaptive damping (0 when it is off)."""
        adaptive = self.adaptive_damping
        if adaptive is None or not adaptive.enabled:
            return 0.0
        return adaptive.extra(smallest_singular_value(A, null_basis))

    def fast_solve(
        self, A: np.ndarray, b: np.ndarray, C: np.ndarray, d: np.ndarray, damping: float
    ) -> np.ndarray | None:
        """The ``kkt`` minimiser by one LAPACK solve (:class:`.kkt.FastKKT`), ``None`` if declined.

        Stateless apart from the buffers (the answer never depends on earlier ticks), so a
        QP's ``kkt`` fallback is bit-identical to the ``kkt`` method on the same problem.
        """
        key = (A.shape[0], C.shape[0], A.shape[1])
        fast = self._fast.get(key)
        if fast is None:
            fast = self._fast[key] = FastKKT(*key)
        return fast.solve(A, b, C, d, damping)

    def _hard_soft(
        self,
        problem: SafetyProblem,
        S: np.ndarray,
        v_contact: np.ndarray,
        lowered: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> HardSoftProblem:
        """The problem's hard constraint and soft cost for this priority, adaptive damping in."""
        if self.priority == "safety":
            hard, target, soft, soft_target = S, v_contact, problem.J, problem.v_task
        else:
            hard, target, soft, soft_target = problem.J, problem.v_task, S, v_contact
        hard_soft = HardSoftProblem(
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
            problem.speed_rows,
            problem.speed_lower if lowered is None else lowered[0],
        )
        hard_soft.speed_start = None if lowered is None else lowered[1]  # the reaction alone
        hard_soft.extra_damping = self._extra_damping(
            hard_soft.cost_rows, hard_soft.split.null_basis if hard_soft.rows else None
        )
        hard_soft.damping = problem.regularization + hard_soft.extra_damping
        return hard_soft

    def _attempt(self, problem: SafetyProblem, hard_soft: HardSoftProblem) -> Attempt:
        if not self.is_qp:
            return self._solve(problem, hard_soft)
        try:
            return self._solve(problem, hard_soft)
        except Exception as err:  # noqa: BLE001
            # Any error of a solver library (setup, factorisation, status) is a QP failure:
            # the policy is to report it and fall back, never to let the tick crash.
            return Attempt(np.full(problem.n, np.nan), converged=False, message=f"error: {err}")

    def _check(self, attempt: Attempt, hard_soft: HardSoftProblem) -> str:
        """Why a QP attempt is not acceptable ("" if it is)."""
        x = attempt.qdot
        if not attempt.converged:
            return attempt.message or "not converged"
        if x.shape != (hard_soft.cost_rows.shape[1],) or not np.all(np.isfinite(x)):
            return "non-finite solution"
        C, d = hard_soft.constraint_rows, hard_soft.constraint_target
        if C.shape[0]:
            residual = np.abs(C @ x - hard_soft.feasible_rhs(d)).max()
            if residual > self.constraint_tol:
                return f"hard-constraint residual {residual:.3g} > {self.constraint_tol:.3g}"
        if hard_soft.lower is not None and np.any(x < hard_soft.lower - self.constraint_tol):
            return "velocity lower bound violated"
        if hard_soft.upper is not None and np.any(x > hard_soft.upper + self.constraint_tol):
            return "velocity upper bound violated"
        if hard_soft.n_ineq and np.any(
            hard_soft.ineq_rows @ x < hard_soft.ineq_lower - self.constraint_tol
        ):
            return "non-penetration row violated"
        if hard_soft.n_speed and np.any(
            hard_soft.speed_rows @ x < hard_soft.speed_lower - self.constraint_tol
        ):
            return "speed row violated"
        return ""
