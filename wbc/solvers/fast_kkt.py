"""Fast path of the ``kkt`` closed form: one LAPACK solve on preallocated buffers.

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

import numpy as np
from scipy.linalg.lapack import dgecon, dgesv, dlange, dpocon, dposv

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
