"""The QP every QP method solves, in preallocated dense arrays.

    min_x  ½ xᵀ H x + gᵀ x   s.t.   A x = b,   G x ≥ h,   lower ≤ x ≤ upper,

with ``H = JᵀJ + εI`` and ``g = −Jᵀ ṗ_o`` (the EE deviation ``½‖J q̇ − ṗ_o‖² + ½ε‖q̇‖²`` up to
a constant), ``A = S``, ``b = ṗ_c`` (the contact rows, docs/departures.md §8) and ``G``, ``h``
the non-penetration rows (``docs/safety_model.md``) stacked with the speed rows (relaxed
beforehand where the reaction alone misses them, so that they never outrank ``A x = b``).
Task priority swaps the roles of the cost and the equality. A rank-deficient hard constraint
is replaced by its equivalent full-row-rank form ``U_rᵀ C x = U_rᵀ d``
(:meth:`~wbc.solvers.kkt.ConstraintSplit.reduced`): the same least-squares solution set, so
a QP solver meets the feasible part of the constraint instead of reporting it infeasible,
and no solver sees linearly dependent equality rows.

**Time budget.** OSQP and ProxSuite iterate in chunks of a fixed number of iterations; the
clock is read only between chunks, so a tick that converges within its first chunk (every
feasible tick measured: ≤ 13 ProxSuite, ≤ 75 OSQP iterations) never depends on timing, and
one that does not stops at the first chunk boundary past its budget (reported, ``kkt``
fallback). The worst case is thus about the budget plus one chunk.

A :class:`QPWorkspace` is allocated once per structure ``(n, n_eq, bounded, n_ineq)`` and
refilled in
place every tick, so that a live solver only receives ``update`` calls.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, ClassVar, Protocol

import numpy as np

from wbc.errors import SolverError
from wbc.solvers.base import SafetySolver, pop_shared_arguments
from wbc.solvers.hard_soft import Attempt, HardSoftProblem
from wbc.solvers.problem import SafetyProblem

#: Finite stand-in for an infinite bound (OSQP and ProxSuite treat it as unbounded).
QP_INFINITY = 1e20

#: Default wall-clock budget of one QP solve (s): past it the tick falls back to ``kkt``
#: (reported). Two periods at 1 kHz; a feasible tick needs ~0.1 ms (benchmarks/README.md).
DEFAULT_TIME_BUDGET = 2e-3


def check_time_budget(budget: object) -> float | None:
    """A positive finite number of seconds, or ``None`` (no budget); ``ValueError`` else."""
    if budget is None:
        return None
    try:
        value = float(budget)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise SolverError(
            f"time_budget must be a number of seconds or None, got {budget!r}"
        ) from None
    if not (math.isfinite(value) and value > 0.0):
        raise SolverError(f"time_budget must be > 0 seconds (or None), got {budget!r}")
    return value


def qp_structure(hard_soft: HardSoftProblem) -> tuple[int, int, bool, int]:
    """``(n, n_eq, bounded, n_ineq)``: what fixes the shapes (and sparsity) of the QP."""
    n = hard_soft.cost_rows.shape[1]
    n_eq = hard_soft.rank
    bounded = hard_soft.lower is not None or hard_soft.upper is not None
    return n, n_eq, bounded, hard_soft.n_ineq + hard_soft.n_speed


class QPWorkspace:
    """Dense ``H, g, A, b, G, h, lower, upper`` for one structure, refilled in place."""

    def __init__(self, n: int, n_eq: int, bounded: bool, n_ineq: int = 0) -> None:
        self.structure = (n, n_eq, bounded, n_ineq)
        self.H = np.zeros((n, n))
        self.g = np.zeros(n)
        self.A = np.zeros((n_eq, n))
        self.b = np.zeros(n_eq)
        self.G = np.zeros((n_ineq, n))
        self.h = np.zeros(n_ineq)
        self.lower = np.full(n if bounded else 0, -QP_INFINITY)
        self.upper = np.full(n if bounded else 0, QP_INFINITY)
        self._diagonal = self.H.reshape(-1)[:: n + 1]  # a view: ε goes on it

    def fill(self, hard_soft: HardSoftProblem) -> None:
        """Write this tick's QP into the arrays (no reallocation of the QP data)."""
        A_cost, b_cost = hard_soft.cost_rows, hard_soft.cost_target
        np.matmul(A_cost.T, A_cost, out=self.H)
        self._diagonal += hard_soft.damping
        np.matmul(A_cost.T, b_cost, out=self.g)
        np.negative(self.g, out=self.g)
        C, d = hard_soft.constraint_rows, hard_soft.constraint_target
        if hard_soft.rank_deficient:
            C, d = hard_soft.split.reduced(C, d)
        self.A[...] = C
        self.b[...] = d
        if self.h.size:
            self.G[...], self.h[...] = hard_soft.qp_inequalities()
        if self.structure[2]:
            self._set_bound(self.lower, hard_soft.lower, -QP_INFINITY)
            self._set_bound(self.upper, hard_soft.upper, QP_INFINITY)

    @staticmethod
    def _set_bound(out: np.ndarray, bound: np.ndarray | None, infinity: float) -> None:
        if bound is None:
            out.fill(infinity)
        else:
            np.clip(bound, -QP_INFINITY, QP_INFINITY, out=out)


#: ``(n, n_eq, bounded, n_ineq)`` of :func:`qp_structure`.
Structure = tuple[int, int, bool, int]


class LiveQP(Protocol):
    """One live solver of a QP method, for one :func:`qp_structure` (warm starts, buffers)."""

    def solve(self, hard_soft: HardSoftProblem) -> Attempt: ...


class LiveQPSolver(SafetySolver):
    """A QP method that keeps one live solver per QP structure: the arguments they share.

    Args:
        priority, rcond, constraint_tol: see :class:`~wbc.solvers.base.SafetySolver`.
        time_budget: wall-clock budget of one solve in seconds (default
            :data:`DEFAULT_TIME_BUDGET`), ``None`` for none; past it the solve stops at its
            next chunk of iterations and the tick falls back to ``kkt``.
        **settings: the backend's settings overriding the method's :attr:`DEFAULTS`; unknown
            or invalid ones raise at construction (:meth:`_validate`), not at the first contact.
    """

    is_qp = True
    #: The method's own settings for a safety equality; user options override them.
    DEFAULTS: ClassVar[dict[str, object]] = {}

    def __init__(self, *, time_budget: float | None = DEFAULT_TIME_BUDGET, **settings: Any) -> None:
        super().__init__(**pop_shared_arguments(settings))
        self.time_budget = check_time_budget(time_budget)
        self.settings: dict[str, Any] = {**self.DEFAULTS, **settings}
        self._validate(self.settings)
        self._live: dict[Structure, LiveQP] = {}

    @abstractmethod
    def _validate(self, settings: dict[str, Any]) -> None:
        """Raise if a setting is unknown or invalid for the backend."""

    @abstractmethod
    def _new_live(self, structure: Structure) -> LiveQP:
        """A live solver for one QP structure."""

    def reset(self) -> None:
        """Drop every live solver: the next tick of each structure starts cold, as when new."""
        super().reset()
        self._live.clear()

    def _solve(self, problem: SafetyProblem, hard_soft: HardSoftProblem) -> Attempt:
        structure = qp_structure(hard_soft)
        live = self._live.get(structure)
        if live is None:
            live = self._live[structure] = self._new_live(structure)
        return live.solve(hard_soft)

    @property
    def live_solvers(self) -> Mapping[Structure, object]:
        """The live solvers by QP structure (read-only view)."""
        return MappingProxyType(self._live)
