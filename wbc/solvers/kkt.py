"""Exact closed form of the safety-priority QP: a direct path and the null-space path.

**Null-space path** (the reference, which decides ranks).

The QP (the user's variant of Eq. 40, docs/departures.md §8) is

    min_q̇  ½‖J q̇ − ṗ_o‖² + ½ε‖q̇‖²   s.t.   S q̇ = ṗ_c,     S = Vᵀ J*.

Write the SVD of the constraint rows ``S = U_r Σ_r V_rᵀ`` (rank ``r``, numerical
threshold ``rcond``) and ``N`` an orthonormal basis of ``ker S``. Every solution of the
least-squares constraint ``min ‖S q̇ − ṗ_c‖`` is ``q̇ = q̇₀ + N z`` with
``q̇₀ = S⁺ ṗ_c = V_r Σ_r⁻¹ U_rᵀ ṗ_c``; when ``ṗ_c ∈ range(S)`` (always, if ``S`` has full
row rank) this is the exact constraint.
Because ``q̇₀ ⊥ N z``, ``‖q̇‖² = ‖q̇₀‖² + ‖z‖²`` and the cost becomes

    min_z  ½‖(J N) z − (ṗ_o − J q̇₀)‖² + ½ε‖z‖²   →   z = (J N)^I (ṗ_o − J q̇₀),

with ``(·)^I`` the singularity-robust inverse of :mod:`wbc.linalg` (here
:func:`wbc.linalg.damped_lstsq` on :func:`svd`). This is the KKT solution of the QP; for
``ε = 0`` and a non-unique minimiser (``J`` not injective on ``ker S``) it is the
minimum-norm one. A rank-deficient ``S`` never blows up: only the feasible part
``U_r U_rᵀ ṗ_c`` of the contact velocity is met, and the split reports the rank.

The same function solves the task-priority variant with the roles swapped
(``J q̇ = ṗ_o`` hard, ``‖S q̇ − ṗ_c‖`` soft).

**Direct path** (:class:`FastKKT`): one LAPACK solve on preallocated buffers.

The problem (:mod:`wbc.solvers.kkt`) is ``min ½‖A x − b‖² + ½ε‖x‖²`` over ``C x = d`` with
``A`` (m × n) the soft rows and ``C`` (K × n) the hard ones. Its KKT conditions are solved in
whichever of two equivalent forms is the smaller, well-posed system:

* **range-space form** (``m + K ≤ n``, e.g. Talos, or Eq. 47 without contact). The solution
  lies in the row space of ``Â = [A; C]`` (``ε x = Aᵀ(b − A x) − Cᵀλ``), so ``x = Âᵀ y`` with

      (Â Âᵀ + ε diag(I_m, 0_K)) y = [b; d],

  symmetric positive definite iff ``Â`` has full row rank: one Cholesky solve (``dposv``).
  Being built in ``range(Âᵀ)``, ``x`` is the minimum-norm minimiser when the minimiser is not
  unique — exactly what the SVD path returns there.
* **KKT form** (``m + K > n``, e.g. the Panda with one contact)::

      [[AᵀA + εI, Cᵀ], [C, 0]] [x; λ] = [Aᵀ b; d],

  non-singular iff ``C`` has full row rank and ``A`` is injective on ``ker C`` (the minimiser
  is unique): one LU solve (``dgesv``).

Either matrix is singular, or nearly so, exactly when the SVD path has something to decide (a
rank-deficient ``C``, a non-unique minimiser, ``ε`` too small to matter). So the fast path
asks LAPACK for its reciprocal condition estimate (``dpocon``/``dgecon``) and declines —
returns ``None`` — below :data:`FAST_RCOND`; the caller then takes the SVD path, which
decides ranks and reports them. Where it accepts, both paths compute the same minimiser (to
``~ cond · 10⁻¹⁶``), and ``C`` is provably of full row rank (a rank-deficient ``C`` makes
either matrix singular).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dgecon, dgesdd, dgesv, dlange, dpocon, dposv, dpotrf

from wbc.linalg import DEFAULT_RCOND, damped_lstsq, numerical_rank

#: A Gram matrix ``C Cᵀ`` whose reciprocal condition estimate is at least this has
#: ``cond(C) ≲ 10⁶``, far from the rank threshold ``rcond`` (≤ 10⁻⁹ by default) of the SVD.
GRAM_RCOND = 1e-12


@dataclass(frozen=True)
class ConstraintSplit:
    """SVD split of hard constraint rows ``C`` (K × n): range, row space and null space.

    Attributes:
        rank: numerical rank ``r`` of ``C``.
        range_basis: ``U_r`` (K × r), orthonormal basis of ``range(C)``.
        singular_values: ``σ_1 ≥ … ≥ σ_r > 0``.
        row_basis: ``V_r`` (n × r), orthonormal basis of ``C``'s row space.
        null_basis: ``N`` (n × (n − r)), orthonormal basis of ``ker C``.
    """

    rank: int
    range_basis: np.ndarray
    singular_values: np.ndarray
    row_basis: np.ndarray
    null_basis: np.ndarray

    @property
    def rows(self) -> int:
        return self.range_basis.shape[0]

    @property
    def rank_deficient(self) -> bool:
        return self.rank < self.rows

    def min_norm_solution(self, rhs: np.ndarray) -> np.ndarray:
        """``C⁺ d``: the minimum-norm least-squares solution of ``C x = d``."""
        return self.row_basis @ ((self.range_basis.T @ rhs) / self.singular_values)

    def feasible_rhs(self, rhs: np.ndarray) -> np.ndarray:
        """``U_r U_rᵀ d``: the part of ``d`` that ``C x = d`` can meet."""
        return self.range_basis @ (self.range_basis.T @ rhs)

    def reduced(self, C: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Equivalent full-row-rank constraint ``U_rᵀ C x = U_rᵀ d`` (r rows).

        It has the least-squares solution set of ``C x = d``, and because ``U_r`` is
        orthonormal its residual equals the residual on the feasible part.
        """
        return self.range_basis.T @ C, self.range_basis.T @ rhs


def full_row_rank(C: np.ndarray) -> bool:
    """True if ``C`` (K × n) provably has full row rank, by a Cholesky of ``C Cᵀ`` (cheap).

    False means "not shown" (a nearly dependent row, or ``K > n``): the caller then decides
    the rank by SVD (:func:`split_constraint`). ``K = 0`` counts as full rank.
    """
    K, n = C.shape
    if K == 0:
        return True
    if K > n:
        return False
    gram = C @ C.T
    norm = dlange("1", gram)
    factor, info = dpotrf(gram, overwrite_a=1)
    return info == 0 and norm > 0.0 and dpocon(factor, norm)[0] >= GRAM_RCOND


def split_constraint(C: np.ndarray, rcond: float = DEFAULT_RCOND) -> ConstraintSplit:
    """SVD split of ``C`` (K × n); ``K = 0`` gives rank 0 and ``N = I``."""
    K, n = C.shape
    if K == 0:
        return ConstraintSplit(0, np.zeros((0, 0)), np.zeros(0), np.zeros((n, 0)), np.eye(n))
    U, s, Vt = svd(C, full=True)
    r = numerical_rank(s, rcond)
    return ConstraintSplit(r, U[:, :r], s[:r], Vt[:r].T, Vt[r:].T)


def svd(A: np.ndarray, full: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``U, σ, Vᵀ`` of ``A`` (economy size unless ``full``) by LAPACK ``dgesdd`` directly.

    ``np.linalg.svd`` runs the same routine behind a costly wrapper (timed on Talos-sized
    3 × 44 and 6 × 44 matrices in benchmarks/README.md); it is kept for a failed ``dgesdd``.
    """
    U, s, Vt, info = dgesdd(A, compute_uv=1, full_matrices=int(full))
    if info != 0:
        return np.linalg.svd(A, full_matrices=full)
    return U, s, Vt


def solve_constrained_lsq(
    A: np.ndarray,
    b: np.ndarray,
    C: np.ndarray,
    d: np.ndarray,
    damping: float,
    rcond: float = DEFAULT_RCOND,
    split: ConstraintSplit | None = None,
) -> np.ndarray:
    """``argmin ½‖A x − b‖² + ½ε‖x‖²`` over the least-squares solutions of ``C x = d``.

    Args:
        A, b: soft task (cost) rows and target.
        C, d: hard constraint rows and target.
        damping: ``ε ≥ 0``.
        rcond: relative singular-value threshold for ranks.
        split: a precomputed :func:`split_constraint` of ``C`` (saves one SVD).
    """
    sp = split if split is not None else split_constraint(C, rcond)
    x0 = sp.min_norm_solution(d)
    N = sp.null_basis
    if N.shape[1] == 0:
        return x0
    z = damped_lstsq(A @ N, b - A @ x0, damping, rcond, svd)
    return x0 + N @ z


#: Smallest accepted reciprocal condition estimate (1-norm) of the fast system. The solution
#: then carries a relative error ≲ 10⁻⁸ in the worst case (≈ 10⁻¹⁴ on the benchmark ticks).
FAST_RCOND = 1e-8


class FastKKT:
    """Buffers and the LAPACK solve for one shape ``(m, K, n)`` (reused every tick)."""

    def __init__(self, m: int, rows: int, n: int) -> None:
        self.shape = (m, rows, n)
        self.range_form = m + rows <= n
        size = m + rows if self.range_form else n + rows
        self._matrix = np.zeros((size, size), order="F")
        self._rhs = np.zeros(size)
        if self.range_form:
            self._stacked = np.zeros((m + rows, n))
            self._damped = self._matrix.reshape(-1, order="F")[: m * (size + 1) : size + 1]
        else:
            self._damped = self._matrix.reshape(-1, order="F")[: n * (size + 1) : size + 1]

    def solve(
        self, A: np.ndarray, b: np.ndarray, C: np.ndarray, d: np.ndarray, damping: float
    ) -> np.ndarray | None:
        """The minimiser ``x``, or ``None`` if the system is (nearly) singular."""
        m, rows, n = self.shape
        K, rhs = self._matrix, self._rhs
        if self.range_form:
            stacked = self._stacked
            stacked[:m] = A
            stacked[m:] = C
            np.dot(stacked, stacked.T, out=K.T)  # symmetric: K.T is K, C-ordered
            self._damped += damping
            rhs[:m] = b
            rhs[m:] = d
            norm = dlange("1", K)
            factor, y, info = dposv(K, rhs, overwrite_a=1)
            if info != 0 or dpocon(factor, norm)[0] < FAST_RCOND:
                return None
            return y @ stacked
        K[:n, :n] = A.T @ A
        self._damped += damping
        K[:n, n:] = C.T
        K[n:, :n] = C
        K[n:, n:] = 0.0  # the last solve overwrote it with its LU factors
        rhs[:n] = b @ A
        rhs[n:] = d
        norm = dlange("1", K)
        lu, _, solution, info = dgesv(K, rhs, overwrite_a=1)
        if info != 0 or dgecon(lu, norm)[0] < FAST_RCOND:
            return None
        return solution[:n]
