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
(d) the soft cost ``½‖A q̇ − b‖² + ½ε‖q̇‖²``.

Every closed form is linear in its two targets, ``q̇(d, b) = q̇(d, 0) + q̇(0, b)``, and
``C q̇(0, b) = 0`` wherever the hard level can be met. :func:`largest_task_scale` finds the
largest ``α ∈ [0, 1]`` for which ``q̇(d, 0) + α q̇(0, b)`` keeps (a), (a′) and (b): the task
part gives way, the reaction is kept whole. Where even ``α = 0`` fails,
:func:`lexicographic_solve` solves the levels one after the other as small dense QPs
(ProxSuite, fresh each call), each level's optimum fixed for the next, and
:func:`polish` makes the rows the solution touches hold to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from proxsuite import proxqp

from wbc.solvers.kkt import split_constraint

#: Finite stand-in for an infinite bound in the level QPs.
INFINITY = 1e20
#: A row counts as met (and a closed form kept) within this (m/s, rad/s): rounding only.
ROUNDING_TOL = 1e-12
#: Rows closer than this to their bound are held as equalities by :func:`polish`.
ACTIVE_TOL = 1e-7
#: Below this least-squares residual (m/s) of the hard level, its exact equality is tried.
NEARLY_FEASIBLE = 1e-3
#: ProxSuite settings of every level QP (tight: the result is polished afterwards).
LEVEL_SETTINGS: dict[str, object] = {
    "eps_abs": 1e-10,
    "eps_rel": 0.0,
    "eps_primal_inf": 1e-12,
    "eps_dual_inf": 1e-12,
    # Bounded effort: a level QP that does not converge within these is reported failed and
    # the previous level's solution is kept (unbounded inner iterations were seen to spin).
    "max_iter": 1000,
    "max_iter_in": 100,
    "verbose": False,
}


@dataclass(frozen=True)
class Levels:
    """The inequality levels of one solve: box (a), recovery (a′), rows (b)."""

    box_lower: np.ndarray  # (a): min(lower, 0), −∞ where unbounded
    box_upper: np.ndarray  # (a): max(upper, 0), +∞ where unbounded
    lower: np.ndarray  # (a) and (a′): the bounds as given
    upper: np.ndarray
    G: np.ndarray  # (b): r × n
    h: np.ndarray  # (b): r

    @classmethod
    def build(
        cls,
        n: int,
        lower: np.ndarray | None,
        upper: np.ndarray | None,
        G: np.ndarray | None,
        h: np.ndarray | None,
    ) -> Levels:
        lo = np.full(n, -np.inf) if lower is None else np.asarray(lower, dtype=float)
        hi = np.full(n, np.inf) if upper is None else np.asarray(upper, dtype=float)
        G = np.zeros((0, n)) if G is None else G
        h = np.zeros(0) if h is None else h
        return cls(np.minimum(lo, 0.0), np.maximum(hi, 0.0), lo, hi, G, h)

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
    ``c₀ / (−c₁)``.
    """
    if not levels.met(x_reaction):
        return None
    slack = [x_reaction - levels.lower, levels.upper - x_reaction]
    rate = [x_task, -x_task]
    if levels.h.size:
        slack.append(levels.G @ x_reaction - levels.h)
        rate.append(levels.G @ x_task)
    c0, c1 = np.concatenate(slack), np.concatenate(rate)
    shrinking = c1 < 0.0
    if not shrinking.any():
        return 1.0
    with np.errstate(invalid="ignore"):  # ∞ slack over a finite rate is ∞, fine
        ratios = np.maximum(c0[shrinking], 0.0) / -c1[shrinking]
    return float(min(1.0, np.nanmin(ratios)))


# ---------------------------------------------------------------------- lexicographic solve
@dataclass(frozen=True)
class LexicographicResult:
    qdot: np.ndarray
    hard_exact: bool  # the hard equality held exactly (not only by least squares)
    message: str


def lexicographic_solve(
    A: np.ndarray,
    b: np.ndarray,
    damping: float,
    C: np.ndarray,
    d: np.ndarray,
    levels: Levels,
    rcond: float,
    tol: float,
) -> LexicographicResult:
    """Levels (a) > (b) > (a′) > (c) > (d) solved one after the other (ProxSuite QPs).

    Each level minimises its squared violation over the optimal set of the levels above it:
    the inequality levels by relaxing their bounds to what their optimum reached, the
    equality by restricting the next level to ``x₂ + N z`` (``N`` a basis of ``ker C``).
    Every level QP is feasible by construction (the previous level's solution meets it), so
    none runs into an infeasibility detection.
    """
    n = A.shape[1]
    notes = []
    h = _relaxed_rows(levels, notes)
    lower, upper = _relaxed_recovery(levels, h, notes)
    split = split_constraint(C, rcond)
    # (c) by least squares over (a, a′, b): always feasible (q̇ = 0 meets the levels above).
    if C.shape[0]:
        mu = 1e-12  # least squares, not the task's damping: only a tie-break
        x2 = _qp(C.T @ C + mu * np.eye(n), -(C.T @ d), None, None, levels.G, h, lower, upper)
        if x2 is None:
            x2 = np.zeros(n)
            notes.append("contact level QP failed: zero used")
    else:
        x2 = np.zeros(n)
    residual = float(np.abs(C @ x2 - split.feasible_rhs(d)).max(initial=0.0))
    if C.shape[0] and residual <= NEARLY_FEASIBLE:
        # The least squares nearly meet the equality: solve the task with it held exactly
        # (the least-squares QP's accuracy on C x is only ~ its tolerance / σ_min(C)²).
        C_red, d_red = split.reduced(C, d)
        exact = _qp(
            A.T @ A + damping * np.eye(n), -(A.T @ b), C_red, d_red, levels.G, h, lower, upper
        )
        if exact is not None and float(np.abs(C_red @ exact - d_red).max()) <= tol:
            x = polish(exact, C_red, d_red, levels.G, h, lower, upper)
            x = np.clip(x, levels.box_lower, levels.box_upper)
            return LexicographicResult(x, True, "; ".join(notes))
    hard_exact = residual <= tol
    # (d) on the optimal set of (c): x = x₂ + N z (N a basis of ker C), again feasible at z = 0.
    N = split.null_basis
    H = N.T @ (A.T @ A + damping * np.eye(n)) @ N
    g = N.T @ (A.T @ (A @ x2 - b) + damping * x2)
    z = _qp(
        H + 1e-12 * np.eye(N.shape[1]),
        g,
        None,
        None,
        levels.G @ N,
        h - levels.G @ x2,
        lower - x2,
        upper - x2,
        rows=N,
    )
    if z is None:
        notes.append("task level QP failed: the contact level's solution kept")
    x = x2 if z is None else x2 + N @ z
    if not hard_exact:
        notes.append("hard equality met by least squares only")
    eq_rows, eq_rhs = split.reduced(C, C @ x) if C.shape[0] else (np.zeros((0, n)), np.zeros(0))
    x = polish(x, eq_rows, eq_rhs, levels.G, h, lower, upper)
    x = np.clip(x, levels.box_lower, levels.box_upper)  # (a) exactly, never relaxed
    return LexicographicResult(x, hard_exact, "; ".join(notes))


def _relaxed_rows(levels: Levels, notes: list[str]) -> np.ndarray:
    """(b)'s lower sides after its level: ``h`` itself unless the box excludes it."""
    h = levels.h
    if not h.size or (h <= 0.0).all():
        return h  # q̇ = 0 meets (a) and (b): nothing to relax
    n, r = levels.G.shape[1], h.size
    # min ½‖s‖² over (x, s): G x + s ≥ h, s ≥ 0, box (a).
    H = np.zeros((n + r, n + r))
    H[n:, n:] = np.eye(r)
    H[:n, :n] = 1e-12 * np.eye(n)
    rows = np.hstack([levels.G, np.eye(r)])
    lo = np.concatenate([levels.box_lower, np.zeros(r)])
    hi = np.concatenate([levels.box_upper, np.full(r, np.inf)])
    xs = _qp(H, np.zeros(n + r), None, None, rows, h, lo, hi)
    if xs is None:
        notes.append("non-penetration level QP failed: rows relaxed to q̇ = 0")
        return np.minimum(h, 0.0)
    reached = levels.G @ xs[:n]
    if (reached >= h - ROUNDING_TOL).all():
        return h
    notes.append("non-penetration rows infeasible within the joint bounds: least violation")
    return np.minimum(h, reached)


def _relaxed_recovery(
    levels: Levels, h: np.ndarray, notes: list[str]
) -> tuple[np.ndarray, np.ndarray]:
    """(a′): the recovery bounds, relaxed where (b) forbids them."""
    if not levels.has_recovery:
        return levels.lower, levels.upper
    above, below = levels.lower > 0.0, levels.upper < 0.0
    target = np.where(above, levels.lower, np.where(below, levels.upper, 0.0))
    recovering = target != 0.0
    # min ½‖x_R − target_R‖² over (a) and (b): the closest reachable recovery.
    weight = recovering.astype(float) + 1e-12
    x = _qp(
        np.diag(weight),
        -(weight * target) * recovering,
        None,
        None,
        levels.G,
        h,
        levels.box_lower,
        levels.box_upper,
    )
    if x is None:
        notes.append("recovery level QP failed: recovery dropped")
        return levels.box_lower, levels.box_upper
    lower = np.where(above, np.minimum(levels.lower, np.maximum(x, 0.0)), levels.lower)
    upper = np.where(below, np.maximum(levels.upper, np.minimum(x, 0.0)), levels.upper)
    if np.any(lower < levels.lower - ROUNDING_TOL) or np.any(upper > levels.upper + ROUNDING_TOL):
        notes.append("position-limit recovery slowed to keep the non-penetration rows")
        return lower, upper
    return levels.lower, levels.upper


def _qp(
    H: np.ndarray,
    g: np.ndarray,
    A_eq: np.ndarray | None,
    b_eq: np.ndarray | None,
    G: np.ndarray,
    h: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    rows: np.ndarray | None = None,
) -> np.ndarray | None:
    """``min ½xᵀHx + gᵀx`` s.t. ``A_eq x = b_eq``, ``G x ≥ h``, ``lower ≤ R x ≤ upper``
    (``R = rows``, the identity by default); ``None`` unless ProxSuite reports it solved."""
    dim = H.shape[0]
    if dim == 0:
        return np.zeros(0)
    R = np.eye(dim) if rows is None else rows
    finite = np.isfinite(lower) | np.isfinite(upper)
    C_in = np.vstack([G, R[finite]])
    lo = np.concatenate([h, np.clip(lower[finite], -INFINITY, INFINITY)])
    hi = np.concatenate([np.full(h.size, INFINITY), np.clip(upper[finite], -INFINITY, INFINITY)])
    n_eq = 0 if A_eq is None else A_eq.shape[0]
    qp = proxqp.dense.QP(dim, n_eq, C_in.shape[0])
    for name, value in LEVEL_SETTINGS.items():
        setattr(qp.settings, name, value)
    has_in = C_in.shape[0] > 0
    qp.init(
        H,
        g,
        A_eq if n_eq else None,
        b_eq if n_eq else None,
        C_in if has_in else None,
        lo if has_in else None,
        hi if has_in else None,
    )
    qp.solve()
    if qp.results.info.status != proxqp.QPSolverOutput.PROXQP_SOLVED:
        return None
    x = np.array(qp.results.x, dtype=float)
    return x if np.all(np.isfinite(x)) else None


def polish(
    x: np.ndarray,
    E: np.ndarray,
    e: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    rounds: int = 3,
) -> np.ndarray:
    """Make the rows ``x`` touches hold to rounding: the least correction ``Δ`` that puts
    every active or violated row of ``G x ≥ h``, ``lower ≤ x ≤ upper`` at its bound (an
    iterative solver leaves ~1e-9 there), keeping ``E x = e`` too where that fits.
    Unchanged if nothing is violated.
    """
    for _ in range(rounds):
        gap = G @ x - h if h.size else np.zeros(0)
        low, high = x - lower, upper - x
        if (gap >= 0.0).all() and (low >= 0.0).all() and (high >= 0.0).all():
            return x
        act_g, act_lo, act_hi = gap < ACTIVE_TOL, low < ACTIVE_TOL, high < ACTIVE_TOL
        eye = np.eye(x.size)
        R = np.vstack([G[act_g], eye[act_lo], eye[act_hi]])
        r = np.concatenate([-gap[act_g], -low[act_lo], high[act_hi]])
        # Keep the equality too where both fit; else the inequalities win (they rank higher).
        both = np.linalg.lstsq(np.vstack([E, R]), np.concatenate([e - E @ x, r]), rcond=None)[0]
        if np.abs(R @ both - r).max(initial=0.0) <= ROUNDING_TOL:
            x = x + both
        else:
            x = x + np.linalg.lstsq(R, r, rcond=None)[0]
    return x
