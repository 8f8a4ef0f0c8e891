"""The stiffness the data cannot rule out: a belief in ``k_h`` that does not fall unseen.

The least squares of :class:`~wbc.admittance.cooperative.HumanStiffnessEstimator` read a
hand that moves with the EE as soft: its force increments are ``Δf = k_h (Δh − Δp) ≈ 0``
(``h`` the hand's own path) while ``Δp`` is not, and the model ``Δf = −k_h Δp`` takes that
as evidence for ``k_h ≈ 0``. It is no evidence at all: ``Δh`` is unknown, and any ``k_h``
fits. :class:`StiffnessBelief` counts as evidence only what a stiffness must show, a force
increment the sensor can see (``|Δf| ≥ σ_f``); every other tick it only forgets. Per axis,
a scalar RLS with forgetting ``λ`` on the informative samples::

    informative:  g = P φ / (λ + φ² P),  k̂ ← k̂ + g (Δf − φ k̂),  P ← (1 − g φ) P / λ
    otherwise:    P ← P / λ

where an informative sample whose innovation ``Δf − φ k̂`` exceeds ``β`` of its predicted
standard deviation ``σ_f √(1 + φ² P)`` first resets ``P`` to its cap (the stiffness changed:
a hand that stiffens, a surface touched), so that a new stiffness is not averaged in at the
pace of the forgetting. ``φ = −Δp``. The frontier assumes the upper confidence bound
(:func:`~wbc.admittance.cooperative.stiffness_upper_bound`)::

    k_assumed = clip(k̂ + β σ_f √P,  k_min,  max(k_ceiling, k̂))

``σ_f² P`` is the variance of ``k̂`` for force increments of standard deviation ``σ_f``, so
``β`` standard deviations is a one-sided confidence bound. Without evidence ``P`` grows
(×1/λ per tick, to its cap) and the bound rises to ``k_ceiling``, the stiffest hand the
loop must be stable for: a hand moving with the EE gets the frontier of that hand. Only a
force that answers the motion (relative motion the sensor sees: the loop oscillating,
an arm pushing into a surface) pins ``k̂`` and lowers the bound toward it; evidence of a
stiffer environment than the ceiling raises it above (up to ``k_max``). The EE admittance
assumes the stiffer of this bound and the least-squares estimate (then the held contact
stiffness and the tank raise it further); opt-in, ``CooperativeConfig.stiffness_confidence``.
docs/cooperative.md §3 measures it: it keeps the damping above the frontier at the hand's
true stiffness whenever that is under the ceiling, at the price of ``C_s`` at the ceiling.
"""

from __future__ import annotations

import numpy as np

from wbc.admittance.cooperative import stiffness_upper_bound
from wbc.errors import InvalidInputError


class StiffnessBelief:
    """Per axis: the gated RLS and its upper confidence bound (module docstring)."""

    def __init__(
        self,
        size: int,
        lower: np.ndarray,
        upper: np.ndarray,
        ceiling: np.ndarray,
        initial: np.ndarray,
        confidence: float,
        noise: np.ndarray,
        forgetting: float = 0.99,
        covariance_limit: float = 1e12,
    ) -> None:
        if not 0.0 < forgetting <= 1.0:
            raise InvalidInputError(f"forgetting must be in (0, 1], got {forgetting}")
        if not confidence > 0.0:
            raise InvalidInputError(f"confidence must be > 0, got {confidence}")

        def axes(value: np.ndarray) -> np.ndarray:
            return np.broadcast_to(np.asarray(value, dtype=float), (size,)).copy()

        self._lower, self._upper = axes(lower), axes(upper)
        self._ceiling = np.minimum(axes(ceiling), self._upper)
        self._initial = np.clip(axes(initial), self._lower, self._upper)
        self._noise = axes(noise)
        if np.any(~(self._noise > 0.0)):
            raise InvalidInputError(f"noise must be > 0, got {noise}")
        self._confidence = confidence
        self._lambda = forgetting
        self._p_max = covariance_limit
        self.estimate = self._initial.copy()
        self.bound = self._ceiling.copy()
        self._P = np.full(size, covariance_limit)
        self._previous: tuple[np.ndarray, np.ndarray] | None = None

    def reset(self) -> None:
        self.estimate = self._initial.copy()
        self.bound = self._ceiling.copy()
        self._P = np.full_like(self._P, self._p_max)
        self._previous = None

    def snapshot(self) -> tuple[object, ...]:
        return self.estimate, self.bound, self._P, self._previous

    def restore(self, saved: tuple[object, ...]) -> None:
        self.estimate, self.bound, self._P, self._previous = saved  # type: ignore[assignment]

    @property
    def covariance(self) -> np.ndarray:
        """``P`` per axis (read only): ``σ_f² P`` is the variance of :attr:`estimate`."""
        return self._P

    def update(self, position: np.ndarray, force: np.ndarray) -> np.ndarray:
        """One sample (EE position integrated from the motion, measured force); the bound."""
        previous, self._previous = self._previous, (position.copy(), force.copy())
        P = self._P / self._lambda  # forgetting, every tick
        estimate = self.estimate
        if previous is not None:
            phi = previous[0] - position  # φ = −Δp
            df = force - previous[1]
            informative = np.abs(df) >= self._noise  # a force change the sensor can see
            if informative.any():
                # A sample the belief did not expect (innovation over β of its predicted
                # standard deviation σ_f √(1 + φ² P)): the stiffness changed, so what was
                # learnt about it is forgotten, and the new samples pin it from the cap.
                innovation = df - phi * estimate
                spread = self._noise * np.sqrt(1.0 + phi * phi * self._P)
                surprised = informative & (np.abs(innovation) > self._confidence * spread)
                if surprised.any():
                    self._P = np.where(surprised, self._p_max, self._P)
                covariance_phi = self._P * phi
                gain = np.where(
                    informative, covariance_phi / (self._lambda + phi * covariance_phi), 0.0
                )
                estimate = estimate + gain * (df - phi * estimate)
                estimate = np.minimum(np.maximum(estimate, self._lower), self._upper)
                P = np.where(informative, (1.0 - gain * phi) * self._P / self._lambda, P)
        self._P = np.minimum(P, self._p_max)
        self.estimate = estimate
        ceiling = np.maximum(self._ceiling, estimate)  # evidence may exceed the ceiling
        self.bound = stiffness_upper_bound(
            estimate, self._P, self._confidence, self._noise, self._lower, ceiling
        )
        return self.bound
