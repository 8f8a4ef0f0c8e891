"""One solve's problem in priority form, one method's attempt, and the velocity box.

:class:`HardSoftProblem` is what every method solves: the hard constraint ``C x = d`` and the
soft cost ``½‖A x − b‖² + ½ε‖x‖²`` (safety priority: ``C = S``, ``A = J``; task priority
swaps them), with the bounds and the non-penetration rows held above both
(``docs/safety_model.md``) and the speed rows between the two. :class:`Attempt` is what a
method's own solve returns, before the pipeline of :mod:`wbc.solvers.base` checks it. The
closed forms meet velocity bounds by :func:`scale_into_bounds` (the whole command, so that
its direction is kept).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.linalg import DEFAULT_RCOND
from wbc.solvers.kkt import ConstraintSplit, full_row_rank, split_constraint


class HardSoftProblem:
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
        "speed_rows",
        "speed_lower",
        "speed_relaxed",
        "speed_start",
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
        speed_rows: np.ndarray | None = None,
        speed_lower: np.ndarray | None = None,
    ) -> None:
        self.cost_rows, self.cost_target = cost_rows, cost_target
        self.constraint_rows, self.constraint_target = constraint_rows, constraint_target
        self.damping, self.lower, self.upper = damping, lower, upper
        # Inequality rows G x ≥ h (non-penetration), held above the hard constraint.
        n = cost_rows.shape[1]
        self.ineq_rows = np.zeros((0, n)) if ineq_rows is None else ineq_rows
        self.ineq_lower = np.zeros(0) if ineq_lower is None else ineq_lower
        # Speed rows G_s x ≥ h_s, held below the hard constraint and above the cost: a QP holds
        # them with h_s already relaxed to what the hard level alone reaches (SafetySolver).
        self.speed_rows = np.zeros((0, n)) if speed_rows is None else speed_rows
        self.speed_lower = np.zeros(0) if speed_lower is None else speed_lower
        self.speed_relaxed = 0  # how many speed rows gave way to the hard level
        # A QP's reaction alone (ṗ_o = 0): meets every level of the speed-row QP, which
        # wbc.solvers.speed_level starts from (None without speed rows, or for a closed form).
        self.speed_start: np.ndarray | None = None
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
    def n_speed(self) -> int:
        return self.speed_rows.shape[0]

    def qp_inequalities(self) -> tuple[np.ndarray, np.ndarray]:
        """The rows a QP holds as ``G x ≥ h``: non-penetration, then the speed rows."""
        if not self.n_speed:
            return self.ineq_rows, self.ineq_lower
        return (
            np.vstack([self.ineq_rows, self.speed_rows]),
            np.concatenate([self.ineq_lower, self.speed_lower]),
        )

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
