"""The plant interface: the Pinocchio plant implements it, and the runner drives any plant."""

import numpy as np
import pytest

import wbc
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.simulation import (
    LinkForce,
    Plant,
    SimulatedPlant,
    TickResult,
    make_plant,
)

Q0 = np.array([0.3, 0.5, -0.2, 0.4])


class KinematicPlant:
    """A plant that is not ours: integrates the command exactly, one fixed contact report."""

    def __init__(self, robot: wbc.Robot, q0: np.ndarray) -> None:
        self.robot, self.t = robot, 0.0
        self.q, self.qdot = q0.copy(), np.zeros(robot.nv)
        self._tau = np.zeros(robot.nv)

    @property
    def joint_torque(self) -> np.ndarray:
        return self._tau.copy()

    def advance(self, qdot_cmd, duration):
        self.qdot = np.zeros(self.robot.nv) if qdot_cmd is None else np.asarray(qdot_cmd)
        self.q = self.q + duration * self.qdot
        self.t += duration
        report = LinkForce(2, np.array([3.0, 0.0, 0.0]), self.robot.equivalent_point(2, self.q))
        return TickResult(
            self._tau, np.zeros(self.robot.nv, bool), report.force, 3.0, (report,), np.zeros(3)
        )

    def ee_position(self):
        return self.robot.ee_position(self.q)

    def ee_velocity(self):
        return self.robot.ee_jacobian(self.q)[:2] @ self.qdot


def test_pinocchio_plant_implements_the_interface(planar4):
    plant = make_plant("pinocchio", planar4, Q0)
    assert isinstance(plant, Plant)
    assert isinstance(plant, SimulatedPlant)
    tick = plant.advance(np.array([1.0, 0.0, 0.0, 0.0]), 1e-3)
    assert np.array_equal(plant.joint_torque, tick.tau)
    assert np.any(tick.tau != 0.0)


def test_unknown_plant_is_a_clear_error(planar4):
    with pytest.raises(ValueError, match="unknown plant 'bullet'"):
        make_plant("bullet", planar4, Q0)


def test_runner_drives_any_plant_and_feeds_its_contact_reports(planar4):
    plant = KinematicPlant(planar4, Q0)
    assert isinstance(plant, SimulatedPlant)
    controller = wbc.UnifiedController(planar4, wbc.ControllerConfig(period=1e-3))
    log = run_loop(
        planar4,
        controller,
        plant,
        LoopConfig(duration=0.02),
        lambda t, p: {"mode": "cooperative"},
        {"robot": "planar4"},
    )
    arrays = log.arrays()
    assert arrays["q"].shape == (20, 4)
    assert np.allclose(arrays["contact_force"][-1], [3.0, 0.0, 0.0])
    # The reported contact reached the controller: its contact admittance engaged.
    assert arrays["contact_active"][-1]
