"""Regularisation that adapts to the task's smallest singular value on the contact null space.

Every method minimises ``½‖A q̇ − b‖² + ½ε‖q̇‖²`` over the solutions of the hard rows
``C q̇ = d`` (safety priority: ``A = J``, ``C = S``). On ``q̇ = q̇₀ + N z`` (``N`` a basis of
``ker C``) the soft task is inverted through ``A N``: the command along its singular pair
``(σ, u, v)`` is ``σ / (σ² + ε) · uᵀ r``. With the small default ``ε`` this is ``≈ 1/σ``, and an
arm pushed by its task towards a singular configuration of ``A N`` (planar: the links distal
to a held contact stretching out) is commanded ever faster until the velocity bounds cut in,
one tick one way and the next tick the other: chattering at the joint limits.

The damped least-squares rule of Nakamura & Hanafusa (1986), in the form of Chiaverini
(1997), raises the damping only near the singularity::

    λ²(σ_min) = λ²_max (1 − (σ_min / σ₀)²)   if σ_min < σ₀,   else 0,
    ε_eff = ε + λ²(σ_min),

with ``σ_min`` the smallest of the ``min(m, n − r)`` singular values of ``A N`` (none are
discarded: a discarded tiny one would switch the damping off exactly at the singularity).
The largest gain along any direction is then ``1 / (2 λ_max)``, and ``ε_eff`` is a
continuous function of the configuration, so is the command. Away from singular
configurations (``σ_min ≥ σ₀``) ``ε_eff = ε`` exactly and nothing changes.

Defaults (:data:`DEFAULT_THRESHOLD`, :data:`DEFAULT_MAX_DAMPING`): ``σ₀ = 0.05`` (m per rad on
the linear rows: a lever arm of 5 cm), ``λ_max² = 2.5·10⁻³`` (``λ_max = 0.05``), a gain of
at most 10 rad/s per m/s of task velocity, which caps the EE task's share of the command at
2.5 rad/s for the default autonomous speed 0.25 m/s. Set ``threshold=0`` to switch it off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dgesdd

from wbc.errors import SolverError

#: ``σ₀``: below this smallest singular value of the task on the contact null space the
#: damping rises.
DEFAULT_THRESHOLD = 0.05
#: ``λ²_max``: the damping added at ``σ_min = 0``.
DEFAULT_MAX_DAMPING = 2.5e-3


@dataclass(frozen=True)
class AdaptiveDamping:
    """``λ²(σ_min)`` of the module docstring; ``threshold = 0`` disables it."""

    threshold: float = DEFAULT_THRESHOLD
    max_damping: float = DEFAULT_MAX_DAMPING

    def __post_init__(self) -> None:
        for name in ("threshold", "max_damping"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise SolverError(f"adaptive damping {name} must be a finite number ≥ 0")

    @property
    def enabled(self) -> bool:
        return self.threshold > 0.0 and self.max_damping > 0.0

    def extra(self, sigma_min: float) -> float:
        """``λ²(σ_min)`` (0 at and above the threshold)."""
        if sigma_min >= self.threshold:
            return 0.0
        ratio = sigma_min / self.threshold
        return self.max_damping * (1.0 - ratio * ratio)


def smallest_singular_value(A: np.ndarray, null_basis: np.ndarray | None) -> float:
    """``σ_min`` of ``A N`` (``A`` itself when ``null_basis`` is ``None``); ∞ if empty."""
    AN = A if null_basis is None else A @ null_basis
    if AN.size == 0 or min(AN.shape) == 0:
        return float("inf")
    _, s, _, info = dgesdd(AN, compute_uv=0)
    if info != 0:
        s = np.linalg.svd(AN, compute_uv=False)
    return float(s[min(AN.shape) - 1])
