"""The cooperative scenario's set-up: the loop, the hand, the controllers compared.

What :mod:`wbc.scenarios.cooperative` fixes before its runs: the planar arm's start, the
hand that guides it (:class:`Hand`, a spring to a moving anchor), the loop's light virtual
mass, stiff servo and command delay, the grid of human stiffness and delay, and the five
controllers it compares (:func:`cooperative_config`).
"""

from __future__ import annotations

import numpy as np

from wbc.controller.config import CooperativeConfig
from wbc.errors import InvalidInputError

START_Q = np.array([0.3, 0.9, 0.6, 0.3])


HAND_DISPLACEMENT = np.array([0.3, -0.1, 0.0])


HAND_DURATION = 1.5


DURATION = 2.5


VIRTUAL_MASS = 1.0


SERVO_GAIN = 3000.0


COMMAND_DELAY = 1


DELAYS = (1, 2)


LOW_DAMPING = 5.0


NOMINAL_DAMPING = CooperativeConfig().nominal_damping  # c_0 of the intention damping


HIGH_DAMPING = 300.0


HUMAN_STIFFNESSES = (1000.0, 5000.0, 20000.0, 50000.0, 100000.0)


QUICK_STIFFNESSES = (5000.0, 50000.0)


CONTROLLERS = (
    "fixed_low",
    "fixed_nominal",
    "no_switch",
    "switch_only",
    "scheme",
    "fixed_high",
)


#: Energy in the last 0.3 s (the hand stopped 0.7 s before it) above which a run did not
#: come back to rest: a sustained limit cycle, i.e. unstable.
UNSTABLE_ENERGY = 0.1


class Hand:
    """``h(t)``: minimum-jerk from ``start`` by ``displacement`` in ``duration``; spring ``k_h``."""

    def __init__(
        self, start: np.ndarray, displacement: np.ndarray, duration: float, stiffness: float
    ) -> None:
        self.start, self.displacement = start, displacement
        self.duration, self.stiffness = duration, stiffness

    def path(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        tau = min(max(t / self.duration, 0.0), 1.0)
        s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / self.duration if tau < 1 else 0.0
        return self.start + s * self.displacement, ds * self.displacement

    def __call__(self, t: float, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.stiffness * (self.path(t)[0] - p)


def cooperative_config(kind: str, delay: int = COMMAND_DELAY) -> CooperativeConfig:
    if kind == "fixed_low":
        c = LOW_DAMPING
    elif kind == "fixed_nominal":
        c = float(NOMINAL_DAMPING)
    elif kind == "fixed_high":
        c = HIGH_DAMPING
    elif kind == "no_switch":
        return CooperativeConfig(stability=False)
    elif kind == "switch_only":  # Eq. 6 on the RLS k_h estimate: no tank, no held stiffness
        return CooperativeConfig(
            robot_lag=1.0 / SERVO_GAIN,
            delay_samples=delay,
            tank_capacity=None,
            stiffness_force_resolution=None,
        )
    elif kind == "scheme":
        return CooperativeConfig(robot_lag=1.0 / SERVO_GAIN, delay_samples=delay)
    else:
        raise InvalidInputError(
            f"unknown cooperative controller {kind!r}; choose from {CONTROLLERS}"
        )
    return CooperativeConfig(
        nominal_damping=c, min_damping=c, max_damping=c, intention_gain=0.0, stability=False
    )
