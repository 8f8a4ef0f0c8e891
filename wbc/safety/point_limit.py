"""One monitored point's ISO/TS 15066 speed limit this tick, and its speed under a command.

The measures of the power-and-force limiter (:mod:`wbc.safety.limiter`, whose docstring gives
the derivation): with the direction ``u`` toward the person known, the ratio
``r = uᵀ v / v_max(u)``; unknown, ``r² = (k/F²) vᵀ A⁻¹ v`` with ``A = I/m_H + J_p M⁻¹ J_pᵀ``
(the kinetic energy of ``v`` with the reduced operational inertia against the energy
``F²/(2k)`` the body region tolerates). ``r ≤ 1`` holds the limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_triangular

from wbc.safety.effective_mass import MOBILITY_TOLERANCE


@dataclass(frozen=True)
class PointSpeedLimit:
    """One monitored point this tick: where it is and how fast it may go.

    ``ratio(q̇) ≤ 1`` is the limit (module docstring): with a known direction
    ``r = uᵀ v / v_max(u)``, else ``r = ‖factor_inv L⁻¹ v‖`` with ``L Lᵀ = A = I/m_H + W``
    and ``factor_inv = √k / (speed_factor F_max)``.
    """

    link: int
    point: np.ndarray  # world (m)
    region: str
    direction: np.ndarray | None  # world unit vector toward the person, None = unknown
    jacobian: np.ndarray  # 3 × n, world axes
    mobility: np.ndarray  # W = J_p M⁻¹ J_pᵀ (3 × 3, 1/kg)
    directional_limit: float  # v_max along direction (m/s); nan when unknown
    cholesky: np.ndarray | None  # L of A (unknown direction)
    factor_inv: float  # √k / (speed_factor F_max), s/m per √kg

    def transform(self, v: np.ndarray) -> np.ndarray:
        """The vector whose norm (or signed value, known direction) is the ratio ``r``."""
        if self.direction is not None:
            return np.array([float(self.direction @ v) / self.directional_limit])
        return self.factor_inv * solve_triangular(self.cholesky, v, lower=True)

    def ratio(self, qdot: np.ndarray) -> float:
        """``r`` of a joint velocity: ≤ 1 holds the limit."""
        t = self.transform(self.jacobian @ qdot)
        return float(t[0]) if self.direction is not None else float(np.linalg.norm(t))

    def speed(self, qdot: np.ndarray) -> float:
        """Approach speed along ``direction``, or the full speed when it is unknown (m/s)."""
        v = self.jacobian @ qdot
        return float(self.direction @ v) if self.direction is not None else float(np.linalg.norm(v))

    def limit_along(self, qdot: np.ndarray) -> float:
        """The speed limit along the point's direction of motion under ``qdot`` (m/s)."""
        if self.direction is not None:
            return self.directional_limit
        r = self.ratio(qdot)
        return self.speed(qdot) / r if r > 0.0 else math.nan

    def effective_mass(self, qdot: np.ndarray) -> float:
        """``m_u`` along ``direction``, or along the direction of motion when unknown (kg)."""
        if self.direction is not None:
            u = self.direction
        else:
            v = self.jacobian @ qdot
            norm = float(np.linalg.norm(v))
            if norm == 0.0:
                return math.nan
            u = v / norm
        inverse = float(u @ self.mobility @ u)
        return math.inf if inverse <= MOBILITY_TOLERANCE else 1.0 / inverse
