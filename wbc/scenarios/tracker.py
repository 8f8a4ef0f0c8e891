"""The baseline the resume scenario compares against: a time-indexed trajectory tracker.

Conventional trajectory control (the paper's Section 3, last paragraph): a reference
``p_ref(t)`` (here the 5th-order polynomial from start to goal, peak speed ``v_max``) is
followed with a proportional correction,

    q̇ = J⁺ (ṗ_ref(t) + K_p (p_ref(t) − p)),

where ``t`` is the clock — so while the arm is held, ``p_ref`` keeps going, the error and
hence the command grow, and on release the arm lurches. It mimics ``UnifiedController.step``
so the same closed loop runs it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.controller.config import DEFAULT_PERIOD
from wbc.errors import InvalidInputError
from wbc.robot import Robot


@dataclass(frozen=True)
class TrackerCommand:
    qdot: np.ndarray
    ee_velocity: np.ndarray
    mode: str = "autonomous"
    contacts: tuple = ()


class TrajectoryTracker:
    """Track a rest-to-rest quintic from ``start`` to ``goal`` (m-vectors) at ``period``.

    Args:
        robot: the arm.
        start, goal: EE coordinates (m).
        v_max: peak speed of the reference (m/s); duration ``15 D / (8 v_max)``.
        gain: ``K_p`` (1/s).
        period: control period (s); the reference advances one period per :meth:`step`.
    """

    def __init__(
        self,
        robot: Robot,
        start: np.ndarray,
        goal: np.ndarray,
        v_max: float,
        gain: float = 20.0,
        period: float = DEFAULT_PERIOD,
    ) -> None:
        self.robot = robot
        self.start = np.asarray(start, dtype=float)
        self.delta = np.asarray(goal, dtype=float) - self.start
        distance = float(np.linalg.norm(self.delta))
        if distance <= 0.0 or v_max <= 0.0:
            raise InvalidInputError("the tracker needs distinct start and goal and v_max > 0")
        self.duration = 15.0 * distance / (8.0 * v_max)
        self.gain = gain
        self.period = period
        self.ticks = 0

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``p_ref(t)`` and ``ṗ_ref(t)``."""
        tau = min(max(t / self.duration, 0.0), 1.0)
        s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / self.duration if tau < 1.0 else 0.0
        return self.start + s * self.delta, ds * self.delta

    def step(self, q: np.ndarray, qdot: np.ndarray, **_: object) -> TrackerCommand:
        p_ref, v_ref = self.reference(self.ticks * self.period)
        self.ticks += 1
        J = self.robot.ee_jacobian(q)
        v = v_ref + self.gain * (p_ref - self.robot.ee_pose())
        return TrackerCommand(qdot=np.linalg.pinv(J) @ v, ee_velocity=v)
