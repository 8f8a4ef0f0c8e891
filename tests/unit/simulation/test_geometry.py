"""Link capsules and point Jacobians of the simulated arm."""

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.simulation import LinkGeometry
from wbc.simulation.geometry import point_jacobian

ROBOT = wbc.load_robot("planar4")
angles = st.lists(st.floats(-2.5, 2.5), min_size=4, max_size=4).map(np.array)


@given(angles)
@settings(max_examples=30)
def test_planar_capsules_join_consecutive_joints(q):
    data = ROBOT.model.createData()
    pin.framesForwardKinematics(ROBOT.model, data, q)
    segments = LinkGeometry(ROBOT).segments(data)
    for i, (a, b) in enumerate(segments):
        assert np.linalg.norm(b - a) == pytest.approx(0.4)
        if i + 1 < len(segments):
            assert np.allclose(b, segments[i + 1][0])
    assert np.allclose(segments[-1][1], ROBOT.ee_position(q))


@given(angles, st.floats(0.0, 1.0))
@settings(max_examples=30)
def test_point_jacobian_matches_finite_differences(q, s):
    model, data = ROBOT.model, ROBOT.model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    a, b = LinkGeometry(ROBOT).segments(data)[2]
    point = a + s * (b - a)
    J = point_jacobian(model, data, 3, point)
    local = data.oMi[3].actInv(point)
    h = 1e-6
    for j in range(4):
        dq = np.zeros(4)
        dq[j] = h
        pin.forwardKinematics(model, data, q + dq)
        moved = data.oMi[3].act(local)
        assert np.allclose((moved - point) / h, J[:, j], atol=1e-5)
    assert np.allclose(J[:, 3], 0.0)  # joint 4 does not move link 3


def test_radii_validation():
    with pytest.raises(ValueError):
        LinkGeometry(ROBOT, radius=-0.1)
    assert np.allclose(
        LinkGeometry(ROBOT, radius=(0.01, 0.02, 0.03, 0.04)).radii, [0.01, 0.02, 0.03, 0.04]
    )
