"""The safety-priority solve (Section 4.2.2, Eq. 40) in closed form and as a QP.

Problem (:class:`SafetyProblem`): ``min ½‖J q̇ − ṗ_o‖² + ½ε‖q̇‖²  s.t.  S q̇ = ṗ_c`` with
``S = Vᵀ J*`` the stacked contact rows. Methods (:func:`make_solver`,
:func:`solve_safety_priority`):

* ``"paper"`` — Eqs. 32–43 with the singularity-robust ``J_c^I`` in Eq. 32 (:mod:`.paper`);
* ``"kkt"`` — the exact closed form of the QP by null-space projection (:mod:`.kkt`);
* ``"osqp"``, ``"proxsuite"`` — the QP with a live solver per structure (update + warm start);
* ``"qpsolvers:<backend>"`` — a fresh ``qpsolvers`` call per tick, for comparison.

Option ``priority="task"`` swaps the roles (EE task hard, contact soft) for every method.

Policy (every method, every tick):

1. **No contact**: Eq. 47, ``q̇ = J^I ṗ_o`` with the singularity-robust inverse
   ``J^I = (JᵀJ + εI)⁻¹Jᵀ``. (A QP method with velocity bounds still solves its QP, with the
   bounds as the only constraints.)
2. **Rank-deficient hard constraint** (numerical rank of ``S`` below its row count): every
   method meets the feasible (least-squares) part ``U_r U_rᵀ ṗ_c`` — the QP methods receive
   the equivalent full-row-rank constraint — and the result says ``rank_deficient=True``;
   ``feasible_contact_residual`` measures the part that can be met, ``contact_residual`` the
   whole.
3. **Priority order** (``docs/safety_model.md``): (a) the velocity box, (b) the
   non-penetration rows ``G q̇ ≥ h`` (``SafetyProblem.normal_rows``/``normal_lower``),
   (a′) a bound that excludes zero (position-limit recovery), (c) the hard equality, (d) the
   cost. QP methods hold (a), (a′), (b) as inequality rows beside the equality (and polish a
   solution onto the rows it touches; a QP the hard constraint alone shows infeasible is not
   run); ``paper``/``kkt`` keep their exact form where it meets them, else solve the levels
   lexicographically (``method="lexicographic"``, :mod:`.lexicographic`). Without contact and
   rows the closed forms scale Eq. 47 uniformly into the bounds (clip if they exclude zero).
   ``SafetyResult.relaxed_level`` names the highest level that gave way; ``status`` is
   ``"<level>_relaxed"`` for (b), (a′), (c) — never ``"solved"`` when the equality was missed.
4. **Adaptive damping** near singularities of the task on the contact null space
   (:mod:`.damping`; ``adaptive_damping=None`` for a constant ``ε``).
5. **QP failure** — a non-``SOLVED`` status (iteration or time limit, infeasible, e.g. bounds
   jointly infeasible with the contact equality), an exception, a non-finite ``x``, or a
   solution whose hard-constraint residual, bound or row violation exceeds
   ``constraint_tol`` — is reported (``fallback=True``, ``message`` says why,
   ``requested_method`` kept) and the ``kkt`` closed form, with the fallbacks of 3, provides
   ``q̇`` (``status="fallback"`` when every level was then met).
6. **Stop**: if even that is not finite, ``status="stopped"`` and ``q̇ = 0``.

A :class:`SafetyResult` therefore never carries a NaN command.
"""

from wbc.solvers.base import SafetySolver, scale_into_bounds
from wbc.solvers.problem import SafetyProblem
from wbc.solvers.result import SafetyResult
from wbc.solvers.solve import METHODS, make_solver, solve_safety_priority

__all__ = [
    "METHODS",
    "SafetyProblem",
    "SafetyResult",
    "SafetySolver",
    "make_solver",
    "scale_into_bounds",
    "solve_safety_priority",
]
