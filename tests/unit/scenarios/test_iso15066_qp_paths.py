"""Issue 17: without speed rows a QP backend's answer is only as exact as its tolerance in
the task's null space (the cost is flat to ``ε`` there). On the Panda's iso15066 rehearsal,
from the same state, ProxSuite's and OSQP's raw answers at tick 1 differed by ~5e-4 rad/s,
their paths parted, and on OSQP's the unlimited run peaked under 320 N. Every QP with
inequalities is now finished to its unique minimiser (``wbc/solvers/exact_finish.py``), so
both backends command the same one."""

from __future__ import annotations

import numpy as np

import wbc
from wbc.scenarios import iso15066_setup as setup
from wbc.simulation import Plant


def _controller(robot, method: str) -> wbc.UnifiedController:
    """The unlimited run's controller, without the wall-clock budget (no timing in tests)."""
    config = wbc.ControllerConfig(
        period=setup.PERIOD, method=method, solver_options={"time_budget": None}
    )
    return wbc.UnifiedController(robot, config)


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
