"""Known defect (issue 17, NOT done): without speed rows the QP route uses the backend's
answer as it comes, and its motion in the task's null space is only as exact as the
backend's tolerance. On the Panda's iso15066 rehearsal, from the same state, ProxSuite's
and OSQP's commands at tick 1 differ by ~5e-4 rad/s (README, "The QP route"). Their paths
then part, and on OSQP's the Panda's unlimited run peaks under 320 N. The minimiser is
unique (``ε > 0``): once every QP with inequalities is finished exactly, as the speed-row QPs
are (``wbc/solvers/speed_level.py``), this test passes and the xfail must go."""

from __future__ import annotations

import numpy as np
import pytest

import wbc
from wbc.scenarios import iso15066_setup as setup
from wbc.simulation import Plant


def _controller(robot, method: str) -> wbc.UnifiedController:
    """The unlimited run's controller, without the wall-clock budget (no timing in tests)."""
    config = wbc.ControllerConfig(
        period=setup.PERIOD, method=method, solver_options={"time_budget": None}
    )
    return wbc.UnifiedController(robot, config)


@pytest.mark.xfail(strict=True, reason="no-rows QP answers are inexact in the null space")
def test_proxsuite_and_osqp_command_the_same_minimiser_on_the_unlimited_panda_path():
    robot = setup.load("panda")
    speed, _, q0, offset = setup.SETUPS["panda"]
    goal = robot.ee_pose(q0) + offset
    plant = Plant(robot, q0, setup.start_velocity(robot, q0, goal, speed, "proxsuite"))
    controllers = {m: _controller(robot, m) for m in ("proxsuite", "osqp")}
    for _ in range(3):
        task = setup.task_velocity(robot, plant.q, goal, speed)
        commands = {
            m: c.step(plant.q, plant.qdot, mode="autonomous", target=goal, task_velocity=task)
            for m, c in controllers.items()
        }
        np.testing.assert_allclose(commands["osqp"].qdot, commands["proxsuite"].qdot, atol=1e-8)
        plant.advance(commands["proxsuite"].qdot, setup.PERIOD)
