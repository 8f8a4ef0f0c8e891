"""An exact, deterministic primal active-set method for the small level QPs.

Each level of the priority order (:mod:`wbc.solvers.priority`, ``docs/safety_model.md``) is
a convex least-squares problem over at most a few dozen joint velocities,

    min_x  ½‖A x − b‖² + ½μ‖x‖²    s.t.   E x = e,   G x ≥ h,

started from a point ``x₀`` that meets the constraints (every level's start is the previous
level's solution, so none needs a phase 1). The method is the textbook primal active set
(Nocedal & Wright, *Numerical Optimization*, §16.5) with the working-set equality problems
solved by least squares in a null-space basis:

- with the working set ``W`` (the rows of ``G`` held as equalities) and ``K = [E; G_W]``,
  ``Z`` a basis of ``ker K`` (SVD), the step is ``p = Z u`` with
  ``u = argmin ‖A Z u − (b − A x)‖² + μ‖Z u + x‖²`` (minimum norm where it is not unique, so
  ``μ = 0`` is fine);
- a step that would cross a row ``i ∉ W`` is shortened to it (ratio test, first index on
  ties) and the row joins ``W``;
- at a minimiser on ``W`` the multipliers solve ``Kᵀ (ν, λ) = ∇f(x)``; if every ``λ ≥ 0``
  the point is optimal (KKT), else the row with the most negative ``λ`` leaves ``W``.

Every iterate meets the constraints and the cost never increases, so stopping at the
iteration cap still leaves a feasible point that is no worse than ``x₀``: the result says
``converged=False`` and the caller reports it. There is no randomness, no warm state and no
threading: the same input gives the same bits in every run and every thread, which an
iterative solver (ProxSuite, OSQP) does not promise at 1e-12.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Relative singular-value threshold for the working set's rank and the least squares.
RCOND = 1e-12
#: A step shorter than this (relative to ``1 + ‖x‖∞``) counts as zero.
STEP_TOL = 1e-15
#: A multiplier above ``−MULTIPLIER_TOL · (1 + ‖∇f‖∞)`` counts as non-negative.
MULTIPLIER_TOL = 1e-11


@dataclass(frozen=True)
class ActiveSetResult:
    x: np.ndarray
    converged: bool  # KKT point reached (False: iteration cap, ``x`` still feasible)
    iterations: int


def inequality_rows(
    G: np.ndarray, h: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``G x ≥ h`` together with the finite sides of ``lower ≤ x ≤ upper``, as rows ``≥``."""
    n = G.shape[1]
    eye = np.eye(n)
    low, high = np.isfinite(lower), np.isfinite(upper)
    rows = np.vstack([G, eye[low], -eye[high]])
    rhs = np.concatenate([h, lower[low], -upper[high]])
    return rows, rhs


def solve_least_squares(
    A: np.ndarray,
    b: np.ndarray,
    mu: float,
    E: np.ndarray,
    e: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    x0: np.ndarray,
    max_iter: int | None = None,
    multiplier_tol_mu: float = 0.0,
    multiplier_tol: float = MULTIPLIER_TOL,
) -> ActiveSetResult:
    """``min ½‖Ax − b‖² + ½μ‖x‖²`` s.t. ``E x = e``, ``G x ≥ h`` from a feasible ``x0``.

    ``E`` must have independent rows (reduce a rank-deficient equality first) and ``x0``
    must meet ``E x = e`` and ``G x ≥ h`` (to rounding: a row missed by rounding joins the
    working set at the first step).

    A multiplier counts as non-negative above ``−(multiplier_tol · (1 + ‖∇f‖∞)
    + multiplier_tol_mu · μ (1 + ‖x‖∞))``; the defaults are :data:`MULTIPLIER_TOL` alone.
    A finish of a QP flat to ``μ`` along a null space passes a smaller ``multiplier_tol``
    and a ``multiplier_tol_mu`` (:mod:`wbc.solvers.exact_finish`).
    """
    n = x0.size
    x = np.array(x0, dtype=float)
    root_mu = float(np.sqrt(mu))
    norms = np.linalg.norm(G, axis=1) if G.shape[0] else np.zeros(0)
    working: list[int] = []
    cap = max_iter if max_iter is not None else 5 * (n + G.shape[0]) + 20
    for iteration in range(1, cap + 1):
        K = np.vstack([E, G[working]]) if working else E
        Z = _null_basis(K, n)
        p = _step(A, b, root_mu, x, Z)
        if np.abs(p).max(initial=0.0) > STEP_TOL * (1.0 + np.abs(x).max(initial=0.0)):
            alpha, blocking = _ratio_test(G, h, norms, x, p, working)
            x = x + alpha * p
            if blocking is not None:
                working.append(blocking)
                continue
        # x minimises the cost on the working set: optimal unless a multiplier is negative.
        if not working:
            return ActiveSetResult(x, True, iteration)
        multipliers, scale = inequality_multipliers(A, b, mu, E, G[working], x)
        worst = int(np.argmin(multipliers))
        tol = multiplier_tol * scale
        if multiplier_tol_mu:
            tol += multiplier_tol_mu * mu * (1.0 + float(np.abs(x).max()))
        if multipliers[worst] >= -tol:
            return ActiveSetResult(x, True, iteration)
        del working[worst]
    return ActiveSetResult(x, False, cap)


def equality_minimiser(
    A: np.ndarray, b: np.ndarray, mu: float, K: np.ndarray, k: np.ndarray
) -> np.ndarray | None:
    """``min ½‖Ax − b‖² + ½μ‖x‖²`` on ``K x = k``: the particular solution of least norm
    plus the cost's step in ``ker K``; ``None`` if the rows of ``K`` are dependent."""
    n = A.shape[1]
    if K.shape[0] == 0:
        x0, Z = np.zeros(n), np.eye(n)
    else:
        U, s, Vt = np.linalg.svd(K, full_matrices=True)
        rank = _rank(s)
        if rank < K.shape[0]:
            return None
        x0 = Vt[:rank].T @ ((U[:, :rank].T @ k) / s[:rank])
        Z = Vt[rank:].T
    return x0 + _step(A, b, float(np.sqrt(mu)), x0, Z)


def inequality_multipliers(
    A: np.ndarray, b: np.ndarray, mu: float, E: np.ndarray, G: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, float]:
    """The multipliers of the rows ``G`` held as equalities with ``E`` at ``x``, from
    ``[E; G]ᵀ (ν, λ) = ∇f(x)``, and the scale ``1 + ‖∇f(x)‖∞`` their tolerance is relative to."""
    gradient = A.T @ (A @ x - b) + mu * x
    K = np.vstack([E, G])
    multipliers = np.linalg.lstsq(K.T, gradient, rcond=RCOND)[0][E.shape[0] :]
    return multipliers, 1.0 + float(np.abs(gradient).max())


def _rank(s: np.ndarray) -> int:
    """The numerical rank from the singular values ``s`` (descending), relative to :data:`RCOND`."""
    return int(np.count_nonzero(s > RCOND * s[0])) if s.size and s[0] > 0.0 else 0


def _null_basis(K: np.ndarray, n: int) -> np.ndarray:
    """An orthonormal basis (columns) of ``ker K``; the identity for no rows."""
    if K.shape[0] == 0:
        return np.eye(n)
    _, s, Vt = np.linalg.svd(K, full_matrices=True)
    return Vt[_rank(s) :].T


def _step(A: np.ndarray, b: np.ndarray, root_mu: float, x: np.ndarray, Z: np.ndarray) -> np.ndarray:
    """The minimiser's offset on ``x + range(Z)``: least squares in ``u``, ``p = Z u``."""
    if Z.shape[1] == 0:
        return np.zeros_like(x)
    M = np.vstack([A @ Z, root_mu * Z])
    r = np.concatenate([b - A @ x, -root_mu * x])
    return Z @ np.linalg.lstsq(M, r, rcond=RCOND)[0]


def _ratio_test(
    G: np.ndarray,
    h: np.ndarray,
    norms: np.ndarray,
    x: np.ndarray,
    p: np.ndarray,
    working: list[int],
) -> tuple[float, int | None]:
    """Longest ``α ∈ [0, 1]`` keeping ``G (x + α p) ≥ h``, and the row that blocks it."""
    if not G.shape[0]:
        return 1.0, None
    rate = G @ p
    decreasing = rate < -1e-14 * norms * np.abs(p).max()
    decreasing[working] = False
    if not decreasing.any():
        return 1.0, None
    candidates = np.flatnonzero(decreasing)
    gaps = np.maximum(G[candidates] @ x - h[candidates], 0.0)
    ratios = gaps / -rate[candidates]
    first = int(np.argmin(ratios))  # the first index among equal ratios: deterministic
    if ratios[first] >= 1.0:
        return 1.0, None
    return float(ratios[first]), int(candidates[first])
