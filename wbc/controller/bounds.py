"""Stage 5's joint bounds: the URDF speed limits and the position limits over one period.

Inside the position limits the bound is ``(limit − q)/T`` (one period at the command stays
inside). Beyond a limit it pulls back at most at ``limit_recovery_speed``, not at
``(limit − q)/T`` (which was 5 rad/s 5 mm past the limit): a bound that excludes zero, which
every solver holds below the non-penetration rows (``docs/safety_model.md``), so the recovery
never drives a contact point inward. Held joints (:mod:`wbc.joint_rules`) get ``[0, 0]``
(:func:`wbc.controller.parameters.joint_bounds`).
"""

from __future__ import annotations

import numpy as np

from wbc.controller.parameters import joint_bounds
from wbc.robot import Robot


class JointVelocityBounds:
    """The joint velocity bounds ``(lower, upper)`` the tick gives the solve at ``q``.

    Args:
        robot: the arm (its URDF limits, read once).
        period: the control period ``T_s`` (s).
        recovery_speed: ``limit_recovery_speed`` (rad/s, m/s for prismatic joints).
    """

    def __init__(self, robot: Robot, period: float, recovery_speed: float) -> None:
        self._vel_lo, self._vel_hi, self._pos_lo, self._pos_hi = joint_bounds(robot)
        self._period = period
        self._recovery = recovery_speed

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The bounds at ``q`` (trusted: the controller checked it)."""
        recovery = self._recovery
        lower = np.subtract(self._pos_lo, q)
        lower /= self._period
        np.minimum(lower, recovery, out=lower)  # beyond the lower limit: gentle pull back
        np.maximum(lower, self._vel_lo, out=lower)
        np.minimum(lower, self._vel_hi, out=lower)
        upper = np.subtract(self._pos_hi, q)
        upper /= self._period
        np.maximum(upper, -recovery, out=upper)  # beyond the upper limit: gentle pull back
        np.minimum(upper, self._vel_hi, out=upper)
        np.maximum(upper, lower, out=upper)
        return lower, upper
