"""Drift-compensated detection: the residual's change against its own slow baseline.

A relative mass error ``δ`` makes the free-motion residual read about ``−δ τ`` (the model
explains ``τ/(1 + δ)`` of the torque), plus what unmodelled friction adds. The absolute test
``|r_j| > ε_{0,j} + ρ |τ̄_j|`` (:mod:`wbc.estimation.isolation`) must therefore allow for the
*whole* of that error, with either sign, before any contact can be seen: on the planar
collision run the residual sits at −2.5 N·m on joint 1 before the impact, under a 5 N·m
threshold, so the contact torque must travel 7.5 N·m before it is detected.

That error follows the torque, which changes over the motion's own time scale (hundreds of
milliseconds); an impact builds up in a few milliseconds. So a second test looks at the
residual *minus its low-pass* ``r_b`` (time constant ``T_b``), against thresholds on the
torque's change over the same filter,

    |r_j − r_{b,j}| > ε^d_{0,j} + ρ |τ̄_j − τ̄_{b,j}|,

with ``ε^d_0`` calibrated like ``ε_0`` (:func:`wbc.estimation.thresholds.calibrate_thresholds`
with ``baseline_time``), on the same free motions, mismatched models, friction and noise. The
baseline is frozen while a contact is detected, so it never absorbs the contact it found,
and restarts from the residual of the moment the detection ends. A
contact that builds up slower than ``T_b`` (a slow push, clamping) is absorbed by the
baseline and seen by the absolute test alone, which the estimator keeps: detection is the
*or* of both tests, isolation the last joint above either.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Default baseline time constant ``T_b`` (s). Shorter tracks the model error better (the
#: planar collision with 5 % mass error: detected 10 / 8 / 7 / 6 ms after the onset with
#: ``T_b`` = 100 / 50 / 30 / 20 ms) but absorbs more of a contact's rise before it is seen
#: (a ramp loses about ``t/(2 T_b)`` of itself after ``t``: 8 % at 8 ms with 50 ms). Chosen.
DEFAULT_BASELINE_TIME = 0.05


@dataclass
class ResidualBaseline:
    """First-order low-passes ``r_b`` and ``τ̄_b`` of the residual and the lagged torque.

    Args:
        time_constant: ``T_b`` (s), > the sampling period.
        period: sampling period ``T`` (s).
    """

    time_constant: float
    period: float
    residual: np.ndarray | None = field(default=None, init=False)
    torque: np.ndarray | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.time_constant) and self.time_constant > self.period > 0.0):
            raise ValueError(
                f"baseline time constant must exceed the period {self.period} s, "
                f"got {self.time_constant}"
            )
        self._a = self.period / self.time_constant

    def reset(self) -> None:
        self.residual = self.torque = None

    def restart(self, residual: np.ndarray, tau_bar: np.ndarray) -> None:
        """Start again from this sample: after a detection ends, the baseline frozen at its
        onset is stale (the contact may have been resting on the arm, undetected, when the
        baseline froze, and the motion has changed since): against it the release itself,
        and the motion after it, would read as new contacts until it caught up."""
        self.residual, self.torque = residual.copy(), np.array(tau_bar, dtype=float)

    def deviation(
        self, residual: np.ndarray, tau_bar: np.ndarray, frozen: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(r − r_b, τ̄ − τ̄_b)`` against the baseline *before* this sample, then update it
        with this sample unless ``frozen`` (a contact is held)."""
        if self.residual is None or self.torque is None:
            self.residual, self.torque = residual.copy(), tau_bar.copy()
        d, dtau = residual - self.residual, tau_bar - self.torque
        if not frozen:
            self.residual = self.residual + self._a * d
            self.torque = self.torque + self._a * dtau
        return d, dtau


def baseline_deviation(
    residuals: np.ndarray, torques: np.ndarray, time_constant: float, period: float
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`ResidualBaseline.deviation` over a whole free motion (T × n each, never frozen)."""
    baseline = ResidualBaseline(time_constant, period)
    out = [baseline.deviation(r, t, False) for r, t in zip(residuals, torques, strict=True)]
    return np.array([d for d, _ in out]), np.array([t for _, t in out])
