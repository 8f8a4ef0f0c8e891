"""The priority order every method holds, and the closed forms' fallbacks.

Levels, highest first (``docs/safety_model.md``, "Priority order and solver fallbacks"):

(a) the joint velocity box ``lower₀ ≤ q̇ ≤ upper₀``, with ``lower₀ = min(lower, 0)`` and
    ``upper₀ = max(upper, 0)``: never relaxed (it always contains ``q̇ = 0``);
(b) the inequality rows ``G q̇ ≥ h`` (non-penetration): relaxed only if (a) excludes them,
    then by the least squared violation;
(a′) the part of a bound that excludes zero (``lower > 0`` or ``upper < 0``: a position-limit
    recovery): held unless it would break (b);
(c) the hard equality ``C q̇ = d`` (Eq. 40's contact rows; the EE task for task priority):
    least squares when it conflicts with the levels above;
(c′) the speed rows ``G_s q̇ ≥ h_s`` (ISO/TS 15066 speed limits, ``docs/iso15066.md``): they
    may slow the task, never the reaction: where they conflict with the levels above they
    give way (by the least squared violation in the lexicographic solve; to the reaction's
    own value ``G_s x(d, 0)`` when the task part is scaled);
(d) the soft cost ``½‖A q̇ − b‖² + ½ε‖q̇‖²``.

A closed form is kept where it meets every level. Where it misses (a), (a′) or (b), the
lexicographic solve (:mod:`wbc.solvers.lexicographic`) solves the levels one after the other
as small dense least-squares QPs (:mod:`wbc.solvers.active_set`: exact, the same bits in
every run and thread), each level's optimum fixed for the next, and its ``polish`` makes the
rows the solution touches hold to rounding. Where it misses only
the speed rows (c′), its task part is scaled: the closed forms are linear in their two
targets, ``q̇(d, b) = q̇(d, 0) + q̇(0, b)``, and :func:`largest_task_scale` finds the largest
``α ∈ [0, 1]`` for which ``q̇(d, 0) + α q̇(0, b)`` keeps every level (the lexicographic
solve where even ``α = 0`` fails). A QP method goes straight to the lexicographic solve
when :func:`fixed_row_conflict` shows its QP infeasible.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wbc.solvers.kkt import ConstraintSplit

#: A row counts as met (and a closed form kept) within this (m/s, rad/s): rounding only.
ROUNDING_TOL = 1e-12
#: Rows closer than this to their bound are held as equalities by :func:`polish`.
ACTIVE_TOL = 1e-7
#: A row is fixed by the hard constraint when its part on ``ker C`` is this small, relative
#: to the row (:func:`fixed_row_conflict`): rounding only.
FIXED_ROW_RTOL = 1e-9


@dataclass(frozen=True)
class Levels:
    """The inequality levels of one solve: box (a), recovery (a′), rows (b), speed rows (c′)."""

    box_lower: np.ndarray  # (a): min(lower, 0), −∞ where unbounded
    box_upper: np.ndarray  # (a): max(upper, 0), +∞ where unbounded
    lower: np.ndarray  # (a) and (a′): the bounds as given
    upper: np.ndarray
    G: np.ndarray  # (b): r × n
    h: np.ndarray  # (b): r
    Gs: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (c′): r_s × n
    hs: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (c′): r_s

    @classmethod
    def build(
        cls,
        n: int,
        lower: np.ndarray | None,
        upper: np.ndarray | None,
        G: np.ndarray | None,
        h: np.ndarray | None,
        Gs: np.ndarray | None = None,
        hs: np.ndarray | None = None,
    ) -> Levels:
        lo = np.full(n, -np.inf) if lower is None else np.asarray(lower, dtype=float)
        hi = np.full(n, np.inf) if upper is None else np.asarray(upper, dtype=float)
        G = np.zeros((0, n)) if G is None else G
        h = np.zeros(0) if h is None else h
        Gs = np.zeros((0, n)) if Gs is None else Gs
        hs = np.zeros(0) if hs is None else hs
        return cls(np.minimum(lo, 0.0), np.maximum(hi, 0.0), lo, hi, G, h, Gs, hs)

    def speed_met(self, x: np.ndarray, tol: float = ROUNDING_TOL) -> bool:
        """(c′) holds at ``x`` (the levels above are :meth:`met`'s)."""
        return not self.hs.size or bool((self.Gs @ x >= self.hs - tol).all())

    @property
    def has_recovery(self) -> bool:
        return bool(np.any(self.lower > 0.0) or np.any(self.upper < 0.0))

    def excess(self, x: np.ndarray) -> tuple[float, float]:
        """``(normal excess, bound excess)``: how far ``x`` misses (b) and (a, a′); ≥ 0."""
        rows = float((self.h - self.G @ x).max()) if self.h.size else 0.0
        bounds = float(max((self.lower - x).max(), (x - self.upper).max()))
        return max(rows, 0.0), max(bounds, 0.0)

    def met(self, x: np.ndarray, tol: float = ROUNDING_TOL) -> bool:
        rows, bounds = self.excess(x)
        return rows <= tol and bounds <= tol


def largest_task_scale(x_reaction: np.ndarray, x_task: np.ndarray, levels: Levels) -> float | None:
    """Largest ``α ∈ [0, 1]`` with ``x_reaction + α x_task`` meeting the levels; ``None`` if
    ``x_reaction`` itself misses them (the set of good ``α`` is an interval containing 0).

    Each row reads ``c₀ + α c₁ ≥ 0`` with ``c₀ ≥ 0``; rows with ``c₁ < 0`` bound ``α`` by
    ``c₀ / (−c₁)``. A speed row (c′) that ``x_reaction`` misses gives way to it: it only keeps
    the task from adding to the miss (``h_s`` taken as ``min(h_s, G_s x_reaction)``).
    """
    if not levels.met(x_reaction):
        return None
    slack = [x_reaction - levels.lower, levels.upper - x_reaction]
    rate = [x_task, -x_task]
    if levels.h.size:
        slack.append(levels.G @ x_reaction - levels.h)
        rate.append(levels.G @ x_task)
    if levels.hs.size:
        slack.append(np.maximum(levels.Gs @ x_reaction - levels.hs, 0.0))
        rate.append(levels.Gs @ x_task)
    c0, c1 = np.concatenate(slack), np.concatenate(rate)
    shrinking = c1 < 0.0
    if not shrinking.any():
        return 1.0
    with np.errstate(invalid="ignore"):  # ∞ slack over a finite rate is ∞, fine
        ratios = np.maximum(c0[shrinking], 0.0) / -c1[shrinking]
    return float(min(1.0, np.nanmin(ratios)))


def fixed_row_conflict(
    C: np.ndarray, d: np.ndarray, split: ConstraintSplit, levels: Levels, tol: float
) -> bool:
    """Whether the hard constraint fixes a row of (b) or a bound of (a, a′) beyond it.

    With ``N`` a basis of ``ker C``, a row ``g`` with ``g N = 0`` takes the same value
    ``g C⁺ d`` at every ``x`` that meets (the feasible part of) ``C x = d``. If that value
    misses the row's bound by more than ``tol``, no ``x`` meets (c) and the levels above it
    together: a QP of all of them is infeasible, and this says so without iterating. The
    usual case: a contact without a point, whose proximal-end row moves with the upstream
    joints only, which the contact equality fixes.
    """
    if not C.shape[0]:
        return False
    N = split.null_basis
    x0 = split.min_norm_solution(d)
    if levels.h.size:
        G = levels.G
        free = np.linalg.norm(G @ N, axis=1)
        fixed = free <= FIXED_ROW_RTOL * np.linalg.norm(G, axis=1)
        if np.any(fixed & (G @ x0 < levels.h - tol)):
            return True
    fixed_joint = np.linalg.norm(N, axis=1) <= FIXED_ROW_RTOL  # row j of N is e_jᵀ N
    outside = (x0 < levels.lower - tol) | (x0 > levels.upper + tol)
    return bool(np.any(fixed_joint & outside))
