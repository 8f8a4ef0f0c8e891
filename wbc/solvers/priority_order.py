"""The priority order held on a method's command: bounds and rows above the hard constraint.

:class:`PriorityOrder` is the part of :class:`~wbc.solvers.base.SafetySolver` that makes the
command of a method's attempt hold the levels of :mod:`wbc.solvers` (docs/safety_model.md):
a QP's solution is polished onto the bounds and rows it touches; a closed form's command is
kept where it meets them, else the levels are solved in order (:mod:`.priority`). What it
needs from the solver is declared on the class.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from wbc.solvers.hard_soft import (
    HardSoftProblem,
    project_into_bounds,
)
from wbc.solvers.kkt import (
    solve_constrained_lsq,
)
from wbc.solvers.lexicographic import lexicographic_solve, polish
from wbc.solvers.priority import (
    Levels,
    fixed_row_conflict,
    largest_task_scale,
)
from wbc.solvers.problem import SafetyProblem
from wbc.solvers.result import LEVEL_TOL, Run


class PriorityOrder(ABC):
    """The levels held above the hard constraint: the base of ``SafetySolver`` that holds them."""

    #: Name of the method (as in the solver's result).
    method: str
    #: Relative singular-value threshold for ranks and robust inverses.
    rcond: float
    #: Largest accepted violation of a level or of the hard constraint.
    constraint_tol: float
    #: QP methods hold the levels as constraints; closed forms make their command hold them.
    is_qp: bool

    @abstractmethod
    def fast_solve(
        self, A: np.ndarray, b: np.ndarray, C: np.ndarray, d: np.ndarray, damping: float
    ) -> np.ndarray | None:
        """The ``kkt`` minimiser by one LAPACK solve, ``None`` if declined."""

    def _known_infeasible(
        self, problem: SafetyProblem, hard_soft: HardSoftProblem, run: Run
    ) -> np.ndarray | None:
        """The lexicographic command if the hard constraint fixes a row beyond its bound."""
        levels = Levels.build(
            problem.n,
            problem.qdot_lower,
            problem.qdot_upper,
            problem.normal_rows,
            problem.normal_lower,
        )
        C, d = hard_soft.constraint_rows, hard_soft.constraint_target
        if not fixed_row_conflict(C, d, hard_soft.split, levels, self.constraint_tol):
            return None
        levels = Levels.build(
            problem.n,
            problem.qdot_lower,
            problem.qdot_upper,
            problem.normal_rows,
            problem.normal_lower,
            hard_soft.speed_rows,
            hard_soft.speed_lower,
        )
        qdot, how, note = self._lexicographic(hard_soft, levels)
        run.method, run.status, run.fallback = "lexicographic", "fallback", True
        run.task_unoptimised = how == "lexicographic_partial"
        run.notes.append(
            f"the hard constraint fixes a bound or row beyond it, so the QP is infeasible "
            f"({self.method} not run): {note}"
        )
        return qdot

    def _hold_levels(
        self,
        problem: SafetyProblem,
        hard_soft: HardSoftProblem,
        qdot: np.ndarray,
        normal: bool,
        run: Run,
    ) -> np.ndarray:
        """The bounds and rows held above the hard constraint (:mod:`.priority`)."""
        lower, upper = problem.qdot_lower, problem.qdot_upper
        levels = Levels.build(
            problem.n,
            lower,
            upper,
            problem.normal_rows,
            problem.normal_lower,
            hard_soft.speed_rows,
            hard_soft.speed_lower,
        )
        if self.is_qp and not run.fallback:
            qdot = self._polish(qdot, hard_soft, levels)
            if not normal:
                # Within the limits bit for bit (a solver leaves ~1e-9 outside).
                qdot = project_into_bounds(qdot, lower, upper)
            return qdot
        qdot, run.task_scale, how, note = self._prioritise(
            problem, hard_soft, levels, qdot, kkt=run.fallback
        )
        run.notes.append(note)
        if levels.hs.size and not run.speed_relaxed:
            # Closed forms: the speed rows the reaction part misses (kept, task not added).
            run.speed_relaxed = int(np.count_nonzero(levels.Gs @ qdot < levels.hs - LEVEL_TOL))
        if how.startswith("lexicographic"):
            run.method = "lexicographic"
            # Higher levels held, the task level not optimised: said so.
            run.task_unoptimised = how == "lexicographic_partial"
        elif how == "scaled" and not run.fallback:
            run.status = "scaled"
        return qdot

    def _polish(self, qdot: np.ndarray, hard_soft: HardSoftProblem, levels: Levels) -> np.ndarray:
        """A QP solution that misses a bound or row by its tolerance, made exact there."""
        if levels.met(qdot, 0.0):
            return qdot
        C, d = hard_soft.constraint_rows, hard_soft.constraint_target
        if C.shape[0] and hard_soft.rank_deficient:
            C, d = hard_soft.split.reduced(C, d)
        qdot = polish(qdot, C, d, levels.G, levels.h, levels.lower, levels.upper)
        return np.clip(qdot, levels.box_lower, levels.box_upper)

    def _prioritise(
        self,
        problem: SafetyProblem,
        hard_soft: HardSoftProblem,
        levels: Levels,
        qdot: np.ndarray,
        kkt: bool,
    ) -> tuple[np.ndarray, float, str, str]:
        """A closed form's command made to hold the levels (:mod:`.priority`).

        Returns ``(q̇, α, how, note)`` with ``how`` one of ``"exact"`` (the closed form as it
        is), ``"scaled"`` (its task part scaled by ``α``: only where the speed rows alone are
        missed) or ``"lexicographic"``.
        """
        if levels.met(qdot) and levels.speed_met(qdot):
            return qdot, 1.0, "exact", ""
        if not levels.met(qdot):
            # (a), (a′) or (b) missed: straight to the lexicographic solve. A task-scaled
            # form in between stopped the task as α → 0 where the lexicographic solve it
            # then switched to did not: a step in the command (paper × Panda stall, 1.46
            # rad/s). For kkt the exact form *is* the lexicographic solve while no
            # inequality binds, so the command is continuous where one starts to bind.
            lex_qdot, how, note = self._lexicographic(hard_soft, levels)
            return lex_qdot, 1.0, how, f"closed form misses the bounds/rows: {note}"
        # Only the speed rows (c′) are missed: they slow the task part (docs/iso15066.md).
        x_hard, x_soft = self._parts(problem, hard_soft, kkt)
        alpha = largest_task_scale(x_hard, x_soft, levels)
        if alpha == 1.0 and levels.met(qdot):
            return qdot, 1.0, "exact", ""  # the speed rows missed are the reaction's own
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
        note = "closed form and its scaled soft part miss the bounds/rows: lexicographic solve"
        qdot, how, message = self._lexicographic(hard_soft, levels, note)
        return qdot, 1.0, how, message

    def _lexicographic(
        self, hard_soft: HardSoftProblem, levels: Levels, note: str = "lexicographic solve"
    ) -> tuple[np.ndarray, str, str]:
        """:func:`lexicographic_solve` of the split: ``(q̇, how, message)``, ``note`` first."""
        lex = lexicographic_solve(
            hard_soft.cost_rows,
            hard_soft.cost_target,
            hard_soft.damping,
            hard_soft.constraint_rows,
            hard_soft.constraint_target,
            levels,
            self.rcond,
            self.constraint_tol,
        )
        how = "lexicographic" if lex.task_optimal else "lexicographic_partial"
        return lex.qdot, how, "; ".join(m for m in (note, lex.message) if m)

    def _parts(
        self, problem: SafetyProblem, hard_soft: HardSoftProblem, kkt: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """The closed form's two linear parts: hard target alone, soft target alone."""
        A, b, C, d = (
            hard_soft.cost_rows,
            hard_soft.cost_target,
            hard_soft.constraint_rows,
            hard_soft.constraint_target,
        )
        hard_part = self._kkt(A, np.zeros_like(b), C, d, hard_soft)
        return hard_part, self._kkt(A, b, C, np.zeros_like(d), hard_soft)

    def _kkt(
        self, A: np.ndarray, b: np.ndarray, C: np.ndarray, d: np.ndarray, hard_soft: HardSoftProblem
    ) -> np.ndarray:
        x = self.fast_solve(A, b, C, d, hard_soft.damping)
        if x is None:
            return solve_constrained_lsq(A, b, C, d, hard_soft.damping, self.rcond, hard_soft.split)
        return x
