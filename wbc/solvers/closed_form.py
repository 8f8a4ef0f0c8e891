"""The two closed-form methods: ``kkt`` (exact QP solution) and ``paper`` (Eqs. 32–43).

Both have no iterations and cannot fail numerically on validated input. With velocity
bounds or non-penetration rows they keep their exact form where it meets them, else solve
the priority levels lexicographically; where only the speed rows are missed, the task part
is scaled
(:meth:`wbc.solvers.base.SafetySolver._prioritise`, ``docs/safety_model.md``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from wbc.solvers.base import Attempt, HardSoftProblem, SafetySolver
from wbc.solvers.paper import paper_safety_qdot, paper_task_qdot
from wbc.solvers.problem import SafetyProblem


class KKTSolver(SafetySolver):
    """Exact closed form of ``min ½‖J q̇ − ṗ_o‖² + ½ε‖q̇‖² s.t. S q̇ = ṗ_c``.

    One LAPACK solve of the KKT system when it is well conditioned (the direct path of
    :mod:`.kkt`), else its SVD null-space projection, which decides ranks.
    """

    method = "kkt"

    def _solve(self, problem: SafetyProblem, hard_soft: HardSoftProblem) -> Attempt:
        return Attempt(self._kkt_closed_form(hard_soft))


class PaperSolver(SafetySolver):
    """The paper's Eqs. 32–43 with ``J_c^I`` in Eq. 32 (stacked for several contacts)."""

    method = "paper"

    def _solve(self, problem: SafetyProblem, hard_soft: HardSoftProblem) -> Attempt:
        return Attempt(self._paper(problem, hard_soft.extra_damping))

    def _paper(self, problem: SafetyProblem, task_damping: float) -> np.ndarray:
        if self.priority == "safety":
            return paper_safety_qdot(problem, self.rcond, task_damping)
        return paper_task_qdot(problem, self.rcond, task_damping)

    def _parts(
        self, problem: SafetyProblem, hard_soft: HardSoftProblem, kkt: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """Eqs. 32–43 are linear in ``(ṗ_c, ṗ_o)``: evaluated with one target zeroed."""
        if kkt:
            return super()._parts(problem, hard_soft, kkt)
        J, eps = problem.J, problem.regularization
        still = tuple(replace(c, v_contact=np.zeros_like(c.v_contact)) for c in problem.contacts)
        zero_task = np.zeros_like(problem.v_task)
        contact_only = SafetyProblem(J, zero_task, regularization=eps, contacts=problem.contacts)
        task_only = SafetyProblem(J, problem.v_task, regularization=eps, contacts=still)
        extra = hard_soft.extra_damping
        contact_part, task_part = self._paper(contact_only, extra), self._paper(task_only, extra)
        if self.priority == "safety":
            return contact_part, task_part
        return task_part, contact_part
