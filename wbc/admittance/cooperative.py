"""Cooperative-motion damping (Section 2, Eqs. 2–6): intention, human stiffness, the switch.

The exact laws of the authors' earlier paper (the paper's ref. [9]) are not available; what
follows is the reconstruction written up in docs/cooperative.md, after the paper's description:

* **Intention damping** (per axis) ``c_vi = c_0 − α · sign(ṗ) · ḟ`` clamped to
  ``[c_min, c_max]``: a force rising along the motion (wish to accelerate) lowers the
  damping, a falling one raises it. ``ḟ`` is a low-pass filtered finite difference.
* **Human stiffness** ``k_h`` (per axis) by recursive least squares with forgetting on the
  increments ``Δf = −k_h Δp`` (the hand as a spring on the EE), clamped to a plausible range.
* **Switch** (Eqs. 2–5): ``D = Gᵀ C_vi G − C_c`` is tested for positive semi-definiteness
  with the LU-pivot indices ``e`` (Eq. 3) and ``e*`` (Eq. 4); ``δ = 1`` iff ``e = e*``
  (Eq. 5). Eq. 6 then uses ``δ C_vi + (1 − δ) C_s``, ``C_s = (1 + margin) C_c``.

The stability damping ``C_c`` itself lives in :mod:`wbc.admittance.stability`.
"""

from __future__ import annotations

import math

import numpy as np

from wbc.errors import InvalidInputError


def intention_damping(
    nominal: np.ndarray,
    gain: np.ndarray,
    velocity: np.ndarray,
    force_rate: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """``C_vi`` per axis: ``clip(c_0 − α sign(ṗ) ḟ, c_min, c_max)`` (N·s/m), in ``out`` if given."""
    # np.maximum/np.minimum, not np.clip: the same values, cheaper per call (benchmarks/README.md).
    damping = np.minimum(
        np.maximum(nominal - gain * (np.sign(velocity) * force_rate), lower), upper
    )
    if out is None:
        return damping
    out[:] = damping
    return out


class ForceRateFilter:
    """``ḟ`` from a first-order low-pass filtered finite difference of the measured force.

    ``ḟ(k) = β ḟ(k−1) + (1 − β) (f(k) − f(k−1))/T_s`` with ``β = exp(−T_s/τ_f)``. The first
    sample only initialises ``f(k−1)`` (``ḟ = 0``), so no spurious rate at start-up.
    """

    def __init__(self, size: int, period: float, time_constant: float) -> None:
        if period <= 0.0 or time_constant < 0.0:
            raise InvalidInputError("ForceRateFilter needs period > 0 and time_constant ≥ 0")
        self._period = period
        self._beta = math.exp(-period / time_constant) if time_constant > 0.0 else 0.0
        self.rate = np.zeros(size)
        self._previous = np.zeros(size)
        self._primed = False

    def reset(self) -> None:
        self.rate[:] = 0.0
        self._primed = False

    def snapshot(self) -> tuple[np.ndarray, np.ndarray, bool]:
        """The state, for :meth:`restore` (a rejected tick is undone)."""
        return self.rate.copy(), self._previous.copy(), self._primed

    def restore(self, saved: tuple[np.ndarray, np.ndarray, bool]) -> None:
        self.rate[:], self._previous[:], self._primed = saved

    def update(self, force: np.ndarray) -> np.ndarray:
        """One sample: ``ḟ ← β ḟ + (1 − β)(f − f_prev)/T_s`` (in place), then ``f_prev ← f``."""
        if self._primed:
            self.rate[:] = self.rate * self._beta + (force - self._previous) * (
                (1.0 - self._beta) / self._period
            )
        self._previous[:] = force
        self._primed = True
        return self.rate


class HumanStiffnessEstimator:
    """Per-axis recursive least squares with forgetting for ``Δf = −k_h Δp``.

    Scalar RLS per axis with regressor ``φ = −Δp`` and forgetting ``λ``::

        g = P φ / (λ + φ² P),  k̂ ← k̂ + g (Δf − φ k̂),  P ← (1 − g φ) P / λ

    The estimate is clamped to ``[k_min, k_max]`` and the covariance to ``P_max`` (no wind-up
    while the hand is still). It starts at ``initial``. With ``max_rise`` it may grow by at
    most that factor per tick: a single force step (a hand letting go, a mode change) looks
    like a huge stiffness for one sample, while a stiff surface keeps looking stiff, so the
    estimate still reaches it (×1.5 per tick: 2000 → 3e5 N/m in 13 ticks). While the limit
    holds an axis back its covariance is not reduced (the sample was not taken in full).
    """

    def __init__(
        self,
        size: int,
        lower: np.ndarray,
        upper: np.ndarray,
        initial: np.ndarray,
        forgetting: float = 0.99,
        covariance_limit: float = 1e12,
        max_rise: float | None = None,
    ) -> None:
        if not 0.0 < forgetting <= 1.0:
            raise InvalidInputError(f"forgetting must be in (0, 1], got {forgetting}")
        if max_rise is not None and not max_rise > 1.0:
            raise InvalidInputError(f"max_rise must be > 1 (or None), got {max_rise}")
        self._max_rise = max_rise
        self._lower = np.broadcast_to(np.asarray(lower, dtype=float), (size,)).copy()
        self._upper = np.broadcast_to(np.asarray(upper, dtype=float), (size,)).copy()
        self._initial = np.clip(np.broadcast_to(initial, (size,)), self._lower, self._upper)
        self._lambda = forgetting
        self._p_max = covariance_limit
        self.estimate = self._initial.copy()
        self._P = np.full(size, covariance_limit)
        self._prev_p = np.zeros(size)
        self._prev_f = np.zeros(size)
        self._primed = False

    def reset(self) -> None:
        self.estimate[:] = self._initial
        self._P[:] = self._p_max
        self._primed = False

    def snapshot(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
        """The state, for :meth:`restore` (a rejected tick is undone)."""
        return (
            self.estimate.copy(),
            self._P.copy(),
            self._prev_p.copy(),
            self._prev_f.copy(),
            self._primed,
        )

    def restore(self, saved: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]) -> None:
        self.estimate[:], self._P[:], self._prev_p[:], self._prev_f[:], self._primed = saved

    def update(self, position: np.ndarray, force: np.ndarray) -> np.ndarray:
        """One sample of the class docstring's RLS per axis; the estimate is updated in place."""
        if self._primed:
            phi = self._prev_p - position  # φ = −Δp
            innovation = (force - self._prev_f) - phi * self.estimate  # Δf − φ k̂
            covariance_phi = self._P * phi
            gain = covariance_phi / (self._lambda + phi * covariance_phi)  # g = P φ / (λ + φ² P)
            estimate = self.estimate + gain * innovation  # k̂ + g (Δf − φ k̂)
            held = None
            if self._max_rise is not None:
                ceiling = np.minimum(self.estimate * self._max_rise, self._upper)
                held = estimate > ceiling
                estimate = np.minimum(estimate, ceiling)
            # Clamped by np.maximum/np.minimum, not np.clip: the same values, cheaper per call
            # (benchmarks/README.md, "Tick").
            self.estimate[:] = np.minimum(np.maximum(estimate, self._lower), self._upper)
            decay = 1.0 - gain * phi
            if held is not None and held.any():
                # The rise limit kept the estimate from the data: the covariance must not
                # shrink as if it had taken them, or the estimate stays stuck below k_h.
                decay[held] = 1.0
            self._P[:] = np.minimum(self._P * decay / self._lambda, self._p_max)  # (1 − g φ) P / λ
        self._prev_p[:] = position
        self._prev_f[:] = force
        self._primed = True
        return self.estimate


def stiffness_upper_bound(
    estimate: np.ndarray,
    covariance: np.ndarray,
    confidence: float,
    noise: np.ndarray | float,
    lower: np.ndarray | float,
    upper: np.ndarray | float,
) -> np.ndarray:
    """``clip(k̂ + β σ_f √P, k_min, k_max)`` per axis: the stiffness the data cannot rule out.

    In the scalar RLS of :class:`HumanStiffnessEstimator` with force-increment noise of
    standard deviation ``σ_f``, ``σ_f² P`` is the variance of ``k̂``; ``β`` standard
    deviations above it is a one-sided confidence bound. Without excitation ``P`` grows by
    ``1/λ`` per tick (forgetting) up to its cap, so the bound rises to ``k_max``.
    Monotone in ``P``, ``β`` and ``σ_f``; never below the clamped estimate; finite whenever
    ``k_max`` is (an infinite ``P`` gives ``k_max``).
    """
    if not confidence >= 0.0:
        raise InvalidInputError(f"confidence must be ≥ 0, got {confidence}")
    scale = confidence * np.asarray(noise, dtype=float)
    if np.any(~(scale >= 0.0)):
        raise InvalidInputError(f"noise must be ≥ 0, got {noise}")
    # √P of a (rounding-)negative covariance is 0; 0·∞ (no scale, no data) adds nothing.
    spread = np.sqrt(np.maximum(covariance, 0.0))
    width = scale * np.where(scale > 0.0, spread, 0.0)
    bound = np.minimum(np.maximum(estimate + width, lower), upper)
    if np.any(np.isnan(bound)):
        raise InvalidInputError("stiffness_upper_bound needs a finite estimate and covariance")
    return bound


def lu_pivot_indices(D: np.ndarray, tol: float = 1e-12) -> tuple[float, float]:
    """The indices ``e`` (Eq. 3) and ``e*`` (Eq. 4) from an LU factorisation of ``D``.

    Doolittle LU without row exchanges (``L`` unit lower, ``U`` upper), so that the pivots
    ``U_ii`` are ratios of leading principal minors: for a symmetric ``D`` they are all
    ``≥ 0`` iff ``D`` is positive semi-definite. ``e = Σ L_ii + Σ U_ii`` and
    ``e* = Σ |L_ii| + Σ |U_ii|`` are then equal iff no pivot is negative.

    A pivot within ``tol · max|D|`` of zero counts as zero; if the rest of its column is not
    also zero the matrix is indefinite, which is reported by a pivot of ``−1`` (``e < e*``).
    """
    U = np.array(D, dtype=float, copy=True)
    n = U.shape[0]
    if U.shape != (n, n):
        raise InvalidInputError(f"D must be square, got shape {U.shape}")
    scale = tol * max(float(np.max(np.abs(U))), 1.0) if n else 0.0
    pivots = np.zeros(n)
    for i in range(n):  # n = m ≤ 6: operational axes, not joints
        pivot = U[i, i]
        if abs(pivot) <= scale:
            if np.any(np.abs(U[i + 1 :, i]) > scale) or np.any(np.abs(U[i, i + 1 :]) > scale):
                pivots[i] = -1.0
                break
            pivots[i] = 0.0
            continue
        pivots[i] = pivot
        factors = U[i + 1 :, i] / pivot
        U[i + 1 :, i:] -= np.outer(factors, U[i, i:])
    e = float(n + pivots.sum())
    e_star = float(n + np.abs(pivots).sum())
    return e, e_star


def switch_index(e: float, e_star: float) -> int:
    """Eq. 5: the Kronecker delta ``δ_{e,e*}``."""
    return 1 if e == e_star else 0


def diagonal_switch_index(damping: np.ndarray, critical: np.ndarray) -> int:
    """Eqs. 2–5 for diagonal ``C_vi`` with ``G = I``: the pivots are ``c_vi − c_c`` directly.

    The diagonal form of :func:`lu_pivot_indices` + :func:`switch_index` (no factorisation:
    ``D`` is diagonal, so its pivots are its entries; a test holds the two together). It
    compares exactly (no ``tol``): the tick's switch uses it.
    """
    return 1 if bool(np.all(damping >= critical)) else 0


def switched_damping(
    damping: np.ndarray, stable: np.ndarray, per_axis: bool = False
) -> tuple[np.ndarray, int | np.ndarray]:
    """Eq. 6 with the switch of Eqs. 2–5 (``G = I``) against the stable floor ``C_s``.

    Returns the damping in use and ``δ``. With the paper's single scalar
    ``δ = diagonal_switch_index(c, C_s)``: ``δ = 1`` keeps ``c``; ``δ = 0`` gives
    ``max(c, C_s)`` per axis, never lowering an axis below what it had (the paper's
    ``C_s`` alone would lower a well-damped axis to the floor of another). With
    ``per_axis`` one ``δ_i = [c_i ≥ C_s,i]`` per axis, and ``C_s,i`` where it is 0.
    """
    if per_axis:
        keep = damping >= stable
        return np.where(keep, damping, stable), keep.astype(int)
    delta = diagonal_switch_index(damping, stable)
    return (damping, delta) if delta else (np.maximum(damping, stable), delta)
