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

Two parts of the model error the torque term does not follow, both seen as false detections
on the Panda (``docs/estimation.md``, "Drift test after a detection"):

* **friction**: the residual carries the error of the friction model, which follows the joint
  *velocity*, not the torque (at a saturated, constant drive torque the velocity still
  reverses). The estimator adds ``|φ_j − φ_{b,j}|`` to ``ε^d_j``, with
  ``φ_j = f̃_v q̇_j + f̃_c tanh(q̇_j / v_s)`` the friction error it must tolerate and ``φ_b``
  its low-pass (:meth:`ResidualBaseline.friction_deviation`);
* **the release**: a detection may end while the contact is still fading (below the release
  thresholds, not yet zero), and the residual then settles from "contact plus model error"
  back to the model error alone, whose level nobody knows. The restarted baseline holds what
  is left of the contact, and its fading reads as a new contact of the opposite sign. What
  is known: the contact pushed the residual one way (``s_j``, the sign of the largest
  deviation during the detection), and without it the residual lies inside the model-error
  band ``|r_j| ≤ ε_j`` of the absolute test (the band is *defined* as what the model error can
  reach). So the residual's way from ``r_end`` back across that band, on the side away from
  the contact, ``g_j = −s_j ε_j − r_{end,j}``, is *not* a deviation (no more than the
  contact's own deviation ``|d_{max,j}|``: a joint the contact did not load has nothing
  fading). :meth:`ResidualBaseline.deviation` takes the part of ``d`` between 0 and ``g`` off,
  an allowance that fades like the baseline catching up (by ``1 − T/T_b`` each sample). A
  new contact pushing the same way as the old one (a re-strike) is seen at once; one
  pushing the other way within ``T_b`` of the release only once the absolute test sees it.
  A first version took the frozen baseline's level as the end point; when touches bounce a
  few ms apart that level is itself a restart's, still holding the previous touch, and the
  fading read as contacts on MuJoCo's stiff forearm (``docs/estimation.md``, "Bouncing
  touches").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wbc.errors import InvalidInputError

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
    friction: np.ndarray | None = field(default=None, init=False)
    release: np.ndarray | None = field(default=None, init=False)
    #: The largest deviation (signed, per joint) since the baseline froze, with the onset's.
    excursion: np.ndarray | None = field(default=None, init=False)
    _onset: np.ndarray | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.time_constant) and self.time_constant > self.period > 0.0):
            raise InvalidInputError(
                f"baseline time constant must exceed the period {self.period} s, "
                f"got {self.time_constant}"
            )
        self._a = self.period / self.time_constant

    def reset(self) -> None:
        self.residual = self.torque = self.friction = self.release = None
        self.excursion = self._onset = None

    def restart(
        self,
        residual: np.ndarray,
        tau_bar: np.ndarray,
        friction: np.ndarray | None = None,
        band: np.ndarray | None = None,
    ) -> None:
        """Start again from this sample: after a detection ends, the baseline frozen at its
        onset is stale (the contact may have been resting on the arm, undetected, when the
        baseline froze, and the motion has changed since): against it the release itself,
        and the motion after it, would read as new contacts until it caught up.

        ``band``: the absolute test's thresholds ``ε_j`` of this sample. The residual's way
        back across them, away from the contact, becomes the release allowance (module
        docstring): the fading rest of the contact. ``None``: no allowance."""
        self.release = None
        if band is not None and self.excursion is not None:
            s = np.sign(self.excursion)
            g = -s * np.asarray(band, dtype=float) - residual
            fading = s * g < 0.0  # r_end is not already past the band's far edge
            size = np.minimum(np.abs(g), np.abs(self.excursion))
            self.release = np.where(fading, np.sign(g) * size, 0.0)
        self.excursion = None
        self.residual, self.torque = residual.copy(), np.array(tau_bar, dtype=float)
        if friction is not None:
            self.friction = np.array(friction, dtype=float)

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
            self._onset, self.excursion = d, None  # the onset tick is not frozen yet
        else:
            last = self.excursion if self.excursion is not None else self._onset
            self.excursion = d if last is None else np.where(np.abs(d) > np.abs(last), d, last)
        if self.release is not None:
            # The release allowance: the part of d on the way back to the frozen level.
            g = self.release
            d = d - np.clip(d, np.minimum(g, 0.0), np.maximum(g, 0.0))
            self.release = (1.0 - self._a) * g
        return d, dtau

    def friction_deviation(self, friction: np.ndarray, frozen: bool) -> np.ndarray:
        """``φ − φ_b``: the friction error's change against its low-pass before this sample,
        then the low-pass updated unless ``frozen``; it starts at the first sample and
        :meth:`restart` starts it again with the residual's."""
        if self.friction is None:
            self.friction = np.array(friction, dtype=float)
        dphi = friction - self.friction
        if not frozen:
            self.friction = self.friction + self._a * dphi
        return dphi


def baseline_deviation(
    residuals: np.ndarray, torques: np.ndarray, time_constant: float, period: float
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`ResidualBaseline.deviation` over a whole free motion (T × n each, never frozen)."""
    baseline = ResidualBaseline(time_constant, period)
    out = [baseline.deviation(r, t, False) for r, t in zip(residuals, torques, strict=True)]
    return np.array([d for d, _ in out]), np.array([t for _, t in out])
