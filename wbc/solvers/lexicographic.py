"""The lexicographic solve: the priority order's levels one after the other.

Where a closed form misses a level of the priority order (:mod:`wbc.solvers.priority`,
``docs/safety_model.md``), :func:`lexicographic_solve` solves the levels (a) > (b) > (a′) >
(c) > (c′) > (d) as small dense least-squares QPs (:mod:`wbc.solvers.active_set`: exact, the
same bits in every run and thread), each level's optimum fixed for the next, and
:func:`polish` makes the rows the solution touches hold to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.solvers.active_set import inequality_rows, solve_least_squares
from wbc.solvers.kkt import split_constraint
from wbc.solvers.priority import ACTIVE_TOL, ROUNDING_TOL, Levels


@dataclass(frozen=True)
class LexicographicResult:
    qdot: np.ndarray
    hard_exact: bool  # the hard equality held exactly (not only by least squares)
    message: str
    task_optimal: bool = True  # False: the task level stopped at its iteration cap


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
    """Levels (a) > (b) > (a′) > (c) > (c′) > (d), solved one after the other.

    Each level minimises its squared violation over the optimal set of the levels above it
    (:func:`wbc.solvers.active_set.solve_least_squares`, exact and deterministic):

    1. (b) over (a): ``min ½‖s‖²`` s.t. ``G q̇ + s ≥ h``, ``s ≥ 0``, box (a); where the rows
       reach their bound they are kept as given, else ``h`` is lowered to what was reached;
    2. (a′) over (a), (b): the closest reachable recovery speed, bounds relaxed to it;
    3. (c) over the above: ``x₂ = argmin ½‖C q̇ − d‖²`` (Eq. 40's contact rows in safety
       priority). ``‖C q̇ − d‖`` is strictly convex in ``C q̇``, so every minimiser has
       ``C q̇ = C x₂``;
    3′. (c′) over the optimal set of (c): ``min ½‖s‖²`` s.t. ``G_s q̇ + s ≥ h_s``, ``s ≥ 0``,
       ``C q̇ = C x₂`` and the levels above; where the speed rows cannot be met they are
       lowered to what was reached (they give way to the reaction, never the reverse);
    4. (d) over the optimal set of (c) (and (c′)): ``min ½‖A q̇ − b‖² + ½ε‖q̇‖²`` s.t. ``C q̇ = C x₂``
       (independent rows of ``C``) and the levels above.

    Each level starts from the previous level's solution, which meets its constraints, so
    every level is feasible by construction and only its optimality can be missed (the
    iteration cap, never seen in the tests): then its feasible iterate is kept and said so.
    """
    n = A.shape[1]
    notes: list[str] = []
    h, x = _relaxed_rows(levels, notes)
    lower, upper, x = _relaxed_recovery(levels, h, x, notes)
    G, g = inequality_rows(levels.G, h, lower, upper)
    split = split_constraint(C, rcond)
    no_rows = np.zeros((0, n))
    # (c) by least squares over (a, a′, b): feasible at x (the levels above are met there).
    if C.shape[0]:
        contact = solve_least_squares(C, d, 0.0, no_rows, np.zeros(0), G, g, x)
        x2 = contact.x
        if not contact.converged:
            notes.append("contact level stopped at its iteration cap: not optimal")
    else:
        x2 = x
    residual = float(np.abs(C @ x2 - split.feasible_rhs(d)).max(initial=0.0))
    hard_exact = residual <= tol
    eq_rows, eq_rhs = split.reduced(C, C @ x2) if C.shape[0] else (no_rows, np.zeros(0))
    if levels.hs.size:
        G, g, x2 = _speed_level(levels, eq_rows, eq_rhs, G, g, x2, notes)
    task = solve_least_squares(A, b, damping, eq_rows, eq_rhs, G, g, x2)
    if not task.converged:
        notes.append("task level stopped at its iteration cap: task not optimised")
    if not hard_exact:
        notes.append("hard equality met by least squares only")
    qdot = polish(task.x, eq_rows, eq_rhs, levels.G, h, lower, upper)
    qdot = np.clip(qdot, levels.box_lower, levels.box_upper)  # (a) exactly, never relaxed
    return LexicographicResult(qdot, hard_exact, "; ".join(notes), task.converged)


def _speed_level(
    levels: Levels,
    E: np.ndarray,
    e: np.ndarray,
    G: np.ndarray,
    g: np.ndarray,
    x: np.ndarray,
    notes: list[str],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(c′) over ``E q̇ = e`` and ``G q̇ ≥ g`` (the levels above): the rows of the task
    level with the speed rows added (lowered to what could be reached), and a point meeting
    them. Feasible at ``(x, max(h_s − G_s x, 0))``."""
    Gs, hs = levels.Gs, levels.hs
    n, r = x.size, hs.size
    if (Gs @ x >= hs).all():
        return np.vstack([G, Gs]), np.concatenate([g, hs]), x
    cost = np.hstack([np.zeros((r, n)), np.eye(r)])
    rows = np.vstack(
        [
            np.hstack([G, np.zeros((G.shape[0], r))]),
            np.hstack([Gs, np.eye(r)]),
            np.hstack([np.zeros((r, n)), np.eye(r)]),
        ]
    )
    rhs = np.concatenate([g, hs, np.zeros(r)])
    E_ = np.hstack([E, np.zeros((E.shape[0], r))])
    start = np.concatenate([x, np.maximum(hs - Gs @ x, 0.0)])
    slack = solve_least_squares(cost, np.zeros(r), 0.0, E_, e, rows, rhs, start)
    if not slack.converged:
        notes.append("speed level stopped at its iteration cap: speed rows relaxed more")
    x = slack.x[:n]
    reached = Gs @ x
    missed = reached < hs - ROUNDING_TOL
    if missed.any():
        notes.append(
            f"{int(missed.sum())} speed row(s) gave way to the levels above (least violation)"
        )
    return np.vstack([G, Gs]), np.concatenate([g, np.minimum(hs, reached)]), x


def _relaxed_rows(levels: Levels, notes: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """(b)'s lower sides after its level (``h`` unless the box excludes it) and a point
    that meets them within the box."""
    h = levels.h
    n = levels.G.shape[1]
    if not h.size or (h <= 0.0).all():
        return h, np.zeros(n)  # q̇ = 0 meets (a) and (b): nothing to relax
    r = h.size
    # min ½‖s‖² over (q̇, s): G q̇ + s ≥ h, s ≥ 0, box (a); feasible at (0, max(h, 0)).
    cost = np.hstack([np.zeros((r, n)), np.eye(r)])
    rows = np.hstack([levels.G, np.eye(r)])
    lo = np.concatenate([levels.box_lower, np.zeros(r)])
    hi = np.concatenate([levels.box_upper, np.full(r, np.inf)])
    G, g = inequality_rows(rows, h, lo, hi)
    start = np.concatenate([np.zeros(n), np.maximum(h, 0.0)])
    slack = solve_least_squares(
        cost, np.zeros(r), 0.0, np.zeros((0, n + r)), np.zeros(0), G, g, start
    )
    if not slack.converged:
        notes.append("non-penetration level stopped at its iteration cap: rows relaxed more")
    x = np.clip(slack.x[:n], levels.box_lower, levels.box_upper)
    reached = levels.G @ x
    if (reached >= h - ROUNDING_TOL).all():
        return h, x
    notes.append("non-penetration rows infeasible within the joint bounds: least violation")
    return np.minimum(h, reached), x


def _relaxed_recovery(
    levels: Levels, h: np.ndarray, x: np.ndarray, notes: list[str]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(a′): the recovery bounds, relaxed where (b) forbids them, and a point meeting all."""
    if not levels.has_recovery:
        return levels.lower, levels.upper, np.clip(x, levels.lower, levels.upper)
    n = x.size
    above, below = levels.lower > 0.0, levels.upper < 0.0
    target = np.where(above, levels.lower, np.where(below, levels.upper, 0.0))
    recovering = np.flatnonzero(above | below)
    # min ½‖x_R − target_R‖² over (a) and (b): the closest reachable recovery.
    G, g = inequality_rows(levels.G, h, levels.box_lower, levels.box_upper)
    cost = np.eye(n)[recovering]
    result = solve_least_squares(
        cost, target[recovering], 0.0, np.zeros((0, n)), np.zeros(0), G, g, x
    )
    if not result.converged:
        notes.append("recovery level stopped at its iteration cap: recovery slowed more")
    x = result.x
    lower = np.where(above, np.minimum(levels.lower, np.maximum(x, 0.0)), levels.lower)
    upper = np.where(below, np.maximum(levels.upper, np.minimum(x, 0.0)), levels.upper)
    if np.any(lower < levels.lower - ROUNDING_TOL) or np.any(upper > levels.upper + ROUNDING_TOL):
        notes.append("position-limit recovery slowed to keep the non-penetration rows")
        return lower, upper, np.clip(x, lower, upper)
    return levels.lower, levels.upper, np.clip(x, levels.lower, levels.upper)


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
