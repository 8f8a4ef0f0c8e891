"""``resume_gap`` (on by default): a held arm resumes from its measured state, and a lead the
controller chose itself (the task scaled into the joint limits) is left to the anti-windup."""

from __future__ import annotations

import numpy as np
import pytest

import wbc
from wbc.controller.config import RESUME_GAP
from wbc.defaults import DEFAULT_PERIOD

T = DEFAULT_PERIOD  # the controller's default T_s
Q0 = np.array([0.3, 0.6, 0.5, 0.4])


def autonomous_loop(config: wbc.ControllerConfig, ticks: int, held: bool) -> np.ndarray:
    """Commands of an autonomous move on planar4; the measured ``q̇`` is the last command
    (a kinematic plant), or zero with ``q`` frozen (the arm held, not sensed)."""
    robot = wbc.load_robot("planar4")
    controller = wbc.UnifiedController(robot, config)
    goal = robot.ee_position(Q0)[:2] + np.array([-0.3, 0.2])
    q, qdot = Q0.copy(), np.zeros(robot.nv)
    out = np.zeros((ticks, robot.nv))
    for k in range(ticks):
        out[k] = controller.step(q, qdot, mode="autonomous", target=goal).qdot
        if not held:
            qdot = out[k]
            q = q + T * qdot
    return out


def test_the_default_reseeds():
    assert wbc.ControllerConfig().resume_gap == RESUME_GAP == 0.005


@pytest.mark.parametrize("v_max", [0.25, 3.0])
def test_an_executed_command_is_never_reseeded(v_max):
    """Every command executed (``J q̇ = J q̇_cmd``): the same commands as without the option,
    also when the joint velocity limits scale the task (``v_max`` 3 m/s), where the state
    leads the executed motion by the controller's own choice."""
    on = autonomous_loop(wbc.ControllerConfig(v_max=v_max), 1500, held=False)
    off = autonomous_loop(wbc.ControllerConfig(v_max=v_max, resume_gap=None), 1500, held=False)
    np.testing.assert_array_equal(on, off)


def test_a_held_arm_keeps_no_command_it_does_not_execute():
    robot = wbc.load_robot("planar4")
    J = robot.ee_jacobian(Q0)[:2]
    on = autonomous_loop(wbc.ControllerConfig(), 600, held=True)
    off = autonomous_loop(wbc.ControllerConfig(resume_gap=None), 600, held=True)
    speed_on, speed_off = (float(np.linalg.norm(J @ c[-1])) for c in (on, off))
    assert speed_off > 0.2  # the kept state: near v_max = 0.25 m/s
    assert speed_on < 0.1 * speed_off
