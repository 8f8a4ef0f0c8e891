"""Small dense linear algebra for the safety-priority solve: rank and robust inverses.

The singularity-robust (SR) inverse of Nakamura & Hanafusa (1986), used by the paper near
singularities (Eq. 47's ``J^I``), is the damped pseudo-inverse

    A^I = Aᵀ (A Aᵀ + ε I)⁻¹ = (Aᵀ A + ε I)⁻¹ Aᵀ,

i.e. the minimiser of ``½‖A x − b‖² + ½ε‖x‖²`` is ``x = A^I b``. In the SVD ``A = U Σ Vᵀ`` it
inverts each singular value as ``σ / (σ² + ε)``. With ``ε = 0`` it is the Moore–Penrose
pseudo-inverse (minimum-norm least squares); singular values below ``rcond · σ_max`` are
treated as zero in both cases so that a numerically singular direction never explodes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from wbc.errors import InvalidInputError

#: Relative threshold under which a singular value counts as zero (rank decisions).
DEFAULT_RCOND = 1e-9


def numerical_rank(singular_values: np.ndarray, rcond: float = DEFAULT_RCOND) -> int:
    """Number of singular values above ``rcond · σ_max`` (``σ`` sorted decreasingly)."""
    if singular_values.size == 0 or singular_values[0] <= 0.0:
        return 0
    return int(np.count_nonzero(singular_values > rcond * singular_values[0]))


def matrix_rank(A: np.ndarray, rcond: float = DEFAULT_RCOND) -> int:
    """Numerical rank of ``A`` (SVD, relative threshold ``rcond``)."""
    if A.size == 0:
        return 0
    return numerical_rank(np.linalg.svd(A, compute_uv=False), rcond)


def _inverted_singular_values(s: np.ndarray, damping: float, rcond: float) -> np.ndarray:
    rank = numerical_rank(s, rcond)
    inv = np.zeros_like(s)
    kept = s[:rank]
    inv[:rank] = kept / (kept * kept + damping)
    return inv


def damped_pinv(A: np.ndarray, damping: float = 0.0, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Singularity-robust inverse ``A^I = Aᵀ(AAᵀ + εI)⁻¹`` (n × m for ``A`` m × n).

    Args:
        A: m × n matrix.
        damping: ``ε ≥ 0``; 0 gives the Moore–Penrose pseudo-inverse.
        rcond: singular values ``≤ rcond · σ_max`` are dropped.
    """
    if damping < 0.0:
        raise InvalidInputError(f"damping must be ≥ 0, got {damping}")
    m, n = A.shape
    if A.size == 0:
        return np.zeros((n, m))
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    return (Vt.T * _inverted_singular_values(s, damping, rcond)) @ U.T


def _numpy_svd(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    return U, s, Vt


def damped_lstsq(
    A: np.ndarray,
    b: np.ndarray,
    damping: float = 0.0,
    rcond: float = DEFAULT_RCOND,
    svd: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]] = _numpy_svd,
) -> np.ndarray:
    """``A^I b``: the minimiser of ``½‖A x − b‖² + ½ε‖x‖²`` (minimum norm when ``ε = 0``).

    ``svd`` gives the economy-size ``U, σ, Vᵀ`` of ``A``: NumPy's by default; the solvers pass
    LAPACK's ``dgesdd`` called directly (:func:`wbc.solvers.kkt.svd`, the same routine
    without NumPy's wrapper cost).
    """
    if damping < 0.0:
        raise InvalidInputError(f"damping must be ≥ 0, got {damping}")
    n = A.shape[1]
    if A.size == 0:
        return np.zeros(n)
    U, s, Vt = svd(A)
    return Vt.T @ (_inverted_singular_values(s, damping, rcond) * (U.T @ b))
