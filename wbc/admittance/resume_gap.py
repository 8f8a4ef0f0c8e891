"""The resume gap: autonomous motion resumes from the arm's measured state.

Autonomous motion starts from the measured state (Section 3: "using its actual position and
velocity as initial condition"): a held or blocked arm does not keep a velocity it is not
executing, so on release it accelerates from where it is, by the law's own dynamics, instead
of jumping to the kept command. Per axis, with ``s = sign(ṗ)`` the state's direction::

    lead   = s (ṗ − ṗ_meas)                        (the state ahead of the motion)
    lead   = min(lead, s (ṗ_cmd − ṗ_meas))          (only what the arm failed to execute)
    excess = max(lead − gap, 0)
    ṗ     ← ṗ − s (1 − e^{−T_s/τ}) excess           (τ = RESUME_TIME_CONSTANT)

* **One-sided**: only a state that leads the measured velocity, in its own direction, by more
  than the gap is brought back; an arm pushed faster than commanded is not sped up (that
  would let an unsensed push drive the autonomous motion).
* **Pulled back with a time constant**, not at once: the command stays continuous (bumpless
  also when a mode switch finds such a lead).
* **Only the lead the arm failed to execute counts** (the last command minus the measured
  motion): a lead the controller chose itself (the task scaled into joint limits, a contact
  reaction) is the anti-windup's, which keeps the state continuous there; reseeding it too
  moved the arm's redundant posture after every push, until a later segment rested a joint
  on its limit (docs/departures.md).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["RESUME_TIME_CONSTANT", "resumed_velocity"]

#: Time constant (s) with which a velocity state leading the measured motion by more than
#: ``resume_gap`` is pulled back to it (autonomous mode).
RESUME_TIME_CONSTANT = 0.02


def resumed_velocity(
    velocity: np.ndarray,
    measured: np.ndarray,
    commanded: np.ndarray | None,
    gap: float | np.ndarray,
    period: float,
) -> np.ndarray:
    """The velocity state ``ṗ`` pulled back toward the measured motion (module docstring).

    Args:
        velocity: the EE admittance's velocity state ``ṗ`` (m).
        measured: the measured EE velocity ``ṗ_meas = J q̇`` (m).
        commanded: the EE velocity the last command asked for, ``J q̇_cmd`` (m), or ``None``
            (unknown: the whole lead counts).
        gap: the lead allowed (``resume_gap``; m/s, rad/s).
        period: the control period ``T_s`` (s).

    Returns:
        ``velocity`` itself where no axis leads by more than the gap, else a new array.
    """
    ahead = np.sign(velocity)
    lead = velocity - measured
    if commanded is not None:
        shortfall = ahead * (commanded - measured)
        lead = ahead * np.minimum(ahead * lead, shortfall)
    excess = ahead * lead - gap
    if not (excess > 0.0).any():
        return velocity
    pull = -math.expm1(-period / RESUME_TIME_CONSTANT)
    return velocity - ahead * pull * np.maximum(excess, 0.0)
