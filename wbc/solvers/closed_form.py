"""The two closed-form methods: ``kkt`` (exact QP solution) and ``paper`` (Eqs. 32–43).

Both have no iterations and cannot fail numerically on validated input; with velocity
bounds they scale the whole command uniformly into the bounds (status ``"scaled"``, see
:func:`wbc.solvers.base.scale_into_bounds`), which a closed form can do and a QP improves on.
"""

from __future__ import annotations

from wbc.solvers.base import Attempt, Roles, SafetySolver
from wbc.solvers.kkt import solve_constrained_lsq
from wbc.solvers.paper import paper_safety_qdot, paper_task_qdot
from wbc.solvers.problem import SafetyProblem


class KKTSolver(SafetySolver):
    """Exact closed form of ``min ½‖J q̇ − ṗ_o‖² + ½ε‖q̇‖² s.t. S q̇ = ṗ_c``.

    One LAPACK solve of the KKT system when it is well conditioned (:mod:`.fast_kkt`), else
    the SVD null-space projection of :mod:`.kkt`, which decides ranks.
    """

    method = "kkt"

    def _solve(self, problem: SafetyProblem, roles: Roles) -> Attempt:
        qdot = self.fast_solve(
            roles.cost_rows,
            roles.cost_target,
            roles.constraint_rows,
            roles.constraint_target,
            roles.damping,
        )
        if qdot is not None:  # well conditioned: C has full row rank, same minimiser
            roles.mark_full_rank()
            return Attempt(qdot)
        qdot = solve_constrained_lsq(  # the SVD path decides the ranks
            roles.cost_rows,
            roles.cost_target,
            roles.constraint_rows,
            roles.constraint_target,
            roles.damping,
            self.rcond,
            roles.split,
        )
        return Attempt(qdot)


class PaperSolver(SafetySolver):
    """The paper's Eqs. 32–43 with ``J_c^I`` in Eq. 32 (stacked for several contacts)."""

    method = "paper"

    def _solve(self, problem: SafetyProblem, roles: Roles) -> Attempt:
        if self.priority == "safety":
            return Attempt(paper_safety_qdot(problem, self.rcond))
        return Attempt(paper_task_qdot(problem, self.rcond))
