"""Autonomous motion by variable stiffness (Section 3, Eqs. 7–18).

The EE admittance ``M p̈ + C ṗ + K (p − p_d) = 0`` with ``p_d`` the final goal, the damping
ratio held constant (Eq. 8, ``C = 2ζ (K M)^{1/2}``) and a stiffness chosen so that the
quasi-static speed (``p̈ = 0``, Eqs. 10–13) is ``v_max`` along ``Δp = p − p_d`` (Eq. 15).
Eq. 16 then reads, per axis ``i``::

    k_i = 4 ζ² m_i v_max² / ‖Δp‖²

the same on every axis when the masses are equal — which is what synchronises the axes
(Fig. 2): every axis obeys the same scalar law scaled by its share of ``Δp``.

The stiffness tends to infinity at the goal, so it is capped at ``K_max``. The default cap is
the stiffness reached at a *cap distance* ``r_cap``, ``K_max = 4ζ² m v_max² / r_cap²``; at
that point the axis moves at ``v_max`` in the quasi-static balance ``C ṗ = −K Δp``, which is
also the balance of the capped, fixed-gain critically damped system — so the acceleration
is continuous where the cap takes over, and with ``ζ ≥ 1`` the final approach does not
overshoot (``x(t) = (x_0 + (v_0 + ω x_0) t) e^{−ωt}`` with ``v_0 + ω x_0 = v_max > 0``).

Angular axes (planar ``θ``, spatial orientation) form their own group with their own speed
limit ``ω_max`` and cap; the spatial orientation error is ``log3(R_d Rᵀ)`` in the world frame
(Pinocchio), so that ``Δ = −log3(R_d Rᵀ)`` plays the role of ``p − p_d``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from wbc.errors import InvalidInputError


def stiffness_cap(mass: np.ndarray | float, speed: float, zeta: float, cap_distance: float):
    """``K_max = 4ζ² m v_max² / r_cap²``: the Eq. 16 stiffness at distance ``r_cap``."""
    if cap_distance <= 0.0:
        raise InvalidInputError(f"cap_distance must be > 0, got {cap_distance}")
    return 4.0 * zeta * zeta * np.asarray(mass, dtype=float) * speed * speed / cap_distance**2


def variable_stiffness(
    distance: float, mass: np.ndarray | float, speed: float, zeta: float, cap: np.ndarray | float
) -> np.ndarray:
    """Eq. 16 with Eq. 15: ``k_i = min(4ζ² m_i v_max²/‖Δp‖², K_max,i)`` (``K_max`` at the goal)."""
    mass = np.asarray(mass, dtype=float)
    if distance <= 0.0:
        return np.broadcast_to(np.asarray(cap, dtype=float), mass.shape).copy()
    return np.minimum(4.0 * zeta * zeta * mass * speed * speed / (distance * distance), cap)


def reference_damping(stiffness: np.ndarray, mass: np.ndarray, zeta: float) -> np.ndarray:
    """Eq. 8: ``C_r = 2ζ (K_r M_r)^{1/2}`` (diagonal, per axis)."""
    return 2.0 * zeta * np.sqrt(stiffness * mass)


def orientation_error(rotation: np.ndarray, goal_rotation: np.ndarray) -> np.ndarray:
    """``Δθ = −log3(R_d Rᵀ)``: the world-frame rotation vector from the goal to ``R``.

    It is the angular counterpart of ``Δp = p − p_d`` (Eq. 14): the angular velocity
    ``−Δθ/‖Δθ‖ ω_max`` turns ``R`` toward ``R_d`` about a fixed world axis.
    """
    return -pin.log3(goal_rotation @ rotation.T)


def wrap_angle(angle: float) -> float:
    """Angle in ``(−π, π]`` (planar ``θ`` error)."""
    return math.remainder(angle, 2.0 * math.pi)


@dataclass(frozen=True)
class AxisGroup:
    """Operational axes sharing one ``‖Δ‖`` in Eq. 15: indices, speed limit, cap distance."""

    axes: np.ndarray
    speed: float  # v_max (m/s) or ω_max (rad/s)
    cap_distance: float  # m or rad


class VariableStiffness:
    """Per-tick Eq. 16 for all axes: groups of axes, each with its own ``‖Δ‖`` and limit.

    Args:
        mass: per-axis virtual mass ``M`` (kg or kg·m²).
        zeta: damping ratio ``ζ`` (Eq. 7).
        groups: the axis groups (linear axes; angular axes).
    """

    def __init__(self, mass: np.ndarray, zeta: float, groups: tuple[AxisGroup, ...]) -> None:
        self.mass = np.asarray(mass, dtype=float)
        self.zeta = float(zeta)
        self.groups = groups
        self.cap = np.zeros_like(self.mass)
        self._numerator = np.zeros_like(self.mass)
        for g in groups:
            self.cap[g.axes] = stiffness_cap(self.mass[g.axes], g.speed, zeta, g.cap_distance)
            self._numerator[g.axes] = 4.0 * zeta * zeta * self.mass[g.axes] * g.speed**2
        self._cap_list = self.cap.tolist()
        self._group_lists = [(g.axes.tolist(), self._numerator.tolist()) for g in groups]

    def __call__(self, error: np.ndarray) -> list[float]:
        """Stiffness ``K`` (per axis, Python floats) for the error ``Δ = p − p_d``."""
        values = error.tolist()
        out = list(self._cap_list)
        for axes, numerator in self._group_lists:  # one or two groups (linear, angular)
            d2 = 0.0
            for i in axes:  # a plain loop: a generator in sum() costs ~3× as much per tick
                d2 += values[i] * values[i]
            if d2 > 0.0:
                for i in axes:
                    k = numerator[i] / d2
                    if k < out[i]:
                        out[i] = k
        return out
