"""The absolute thresholds above the calibration's speeds (wbc.estimation.thresholds)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.estimation.estimator import ContactEstimator, EstimatorConfig
from wbc.estimation.thresholds import calibration_motions, calibration_speeds


def test_calibration_speeds_are_the_fastest_reference_speeds():
    robot = wbc.load_robot("planar4")
    speeds = calibration_speeds(robot)
    # q_r = q0 + A sin(2π f t + φ): the fastest is A 2π f, A = 0.5, f = 0.8, 0.8, 1.0, 1.2 Hz.
    assert speeds == pytest.approx(0.5 * 2 * np.pi * np.array([0.8, 0.8, 1.0, 1.2]), rel=1e-3)
    assert len(calibration_motions(robot)) == 2


def _spin_up_joint_3(estimator: ContactEstimator, speed: float) -> np.ndarray:
    """planar4 (no gravity, frictionless), held still but joint 3, which the drives spin up
    to ``speed`` in 0.1 s and then hold there (exact inverse dynamics); ``detected`` per
    tick over 0.4 s."""
    model = estimator.robot.model
    data = model.createData()
    q, qdot = np.array([0.3, 0.6, 0.5, 0.4]), np.zeros(4)
    estimator.observe(q, qdot)
    detected = []
    for k in range(400):
        qddot = np.array([0.0, 0.0, speed / 0.1, 0.0]) if k < 100 else np.zeros(4)
        tau = pin.rnea(model, data, q, qdot, qddot)
        estimator.hold(tau)
        for _ in range(10):  # 0.1 ms semi-implicit Euler sub-steps
            qdot = qdot + 1e-4 * pin.aba(model, data, q, qdot, tau)
            q = pin.integrate(model, q, 1e-4 * qdot)
        detected.append(estimator.observe(q, qdot).detected)
    return np.array(detected)


@pytest.mark.parametrize("speed_term", [True, False])
@pytest.mark.parametrize("speed", [-9.5, 9.5])
def test_a_joint_faster_than_the_calibration_is_no_contact(speed, speed_term):
    """The estimator compensates a friction (0.2 N·m·s/rad, 0.3 N·m) the arm lacks, masses
    exact (ρ = 0): the residual of joint 3 reads its friction error, 0.2 |q̇| + 0.3 =
    2.2 N·m at 9.5 rad/s (the planar arm's joint 3, whipped by the torque-saturated servo
    after the task resumed at full speed: `collision --sensing observer --plant mujoco`,
    reaction 1 with exact masses, a false detection at 0.924 s). ``ε_0`` = 2.06 N·m holds
    that error up to the calibration's 3.14 rad/s; above, the thresholds grow with it. With
    the term off (``calibration_speed=inf``) the spinning joint is a contact."""
    config = EstimatorConfig(
        mass_error=0.0,
        viscous=0.2,
        coulomb=0.3,
        calibration_speed=None if speed_term else float("inf"),
    )
    detected = _spin_up_joint_3(ContactEstimator(wbc.load_robot("planar4"), config), speed)
    if speed_term:
        assert not detected.any()
    else:
        assert detected[150:].all()


def test_own_thresholds_have_no_speed_term_unless_told():
    robot = wbc.load_robot("planar4")
    own = ContactEstimator(robot, EstimatorConfig(thresholds=(2.0,) * 4))
    assert np.all(own._v_cal == np.inf)  # its calibration's speeds are not known
    told = ContactEstimator(robot, EstimatorConfig(thresholds=(2.0,) * 4, calibration_speed=3.0))
    assert told._v_cal == pytest.approx([3.0] * 4)
    with pytest.raises(ValueError, match="calibration_speed"):
        ContactEstimator(robot, EstimatorConfig(calibration_speed=-1.0))
