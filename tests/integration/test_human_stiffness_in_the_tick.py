"""The controller's online ``k_h`` estimate (docs/cooperative.md §3) against a known hand.

A hand modelled exactly as the estimator assumes — a spring of stiffness ``k_h`` to a still
anchor, ``f = k_h (h − p)``, so ``Δf = −k_h Δp`` — pulls the planar arm's EE (kinematic plant).
The estimator alone, fed the EE positions, recovers ``k_h``; so must the tick, which integrates
the measured motion ``T_s J q̇`` into the position it feeds the estimator (it used to feed the
displacement itself, so the regressor was a velocity difference and ``k_h`` came out ~10×
too soft: 1000 N/m read as ~120).
"""

from __future__ import annotations

import numpy as np
import pytest

import wbc
from wbc.admittance.cooperative import HumanStiffnessEstimator
from wbc.defaults import DEFAULT_PERIOD

T = DEFAULT_PERIOD  # the controller's default T_s
Q0 = np.array([0.3, 0.6, 0.5, 0.4])
OFFSET = np.array([0.05, 0.02])  # anchor of the hand spring, from the EE's start (m)


def pulled_by_a_spring(robot: wbc.Robot, k_h: float, ticks: int = 2000):
    """Run the tick against the spring hand; yield ``(p, f, command)`` per tick."""
    ctrl = wbc.UnifiedController(robot, wbc.ControllerConfig())
    q, qdot = Q0.copy(), np.zeros(robot.nv)
    robot.update(q)
    # Stiff hands get a closer anchor: the same few hundred newtons at most, under the
    # sensor-plausibility limit (a larger sample would be dropped as a sensor fault).
    anchor = robot.ee_placement().translation[:2] + OFFSET * min(1.0, 5000.0 / k_h)
    for _ in range(ticks):
        robot.update(q)
        p = robot.ee_placement().translation[:2].copy()
        f = k_h * (anchor - p)
        command = ctrl.step(q, qdot, ee_force=f)
        yield p, f, command
        qdot = command.qdot
        q = q + T * qdot


@pytest.mark.parametrize("k_h", [1000.0, 5000.0])
def test_the_estimator_fed_positions_recovers_the_hand_stiffness(planar4, k_h):
    estimator = HumanStiffnessEstimator(2, 100.0, 20000.0, 2000.0, 0.99)
    for p, f, _ in pulled_by_a_spring(planar4, k_h):
        estimate = estimator.update(p, f)
    np.testing.assert_allclose(estimate, k_h, rtol=1e-3)


@pytest.mark.parametrize("k_h", [1000.0, 5000.0, 3e5, 1e6])
def test_the_tick_estimates_the_hand_stiffness(planar4, k_h):
    *_, (_, _, last) = pulled_by_a_spring(planar4, k_h)
    # Up to stiff environments (the default clamp is 1e6 N/m).
    np.testing.assert_allclose(last.human_stiffness, k_h, rtol=0.1)
