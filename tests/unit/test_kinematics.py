"""Point Jacobians (wbc/kinematics.py): finite differences, and every entry point agrees."""

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.kinematics import point_jacobian, point_linear_jacobian
from wbc.simulation import LinkGeometry

ROBOT = wbc.load_robot("planar4")
angles = st.lists(st.floats(-2.5, 2.5), min_size=4, max_size=4).map(np.array)


@given(angles, st.floats(0.0, 1.0))
@settings(max_examples=30)
def test_point_jacobian_matches_finite_differences(q, s):
    model, data = ROBOT.model, ROBOT.model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    a, b = LinkGeometry(ROBOT).segments(data)[2]
    point = a + s * (b - a)
    J = point_linear_jacobian(model, data, 3, point, "local_world_aligned")
    local = data.oMi[3].actInv(point)
    h = 1e-6
    for j in range(4):
        dq = np.zeros(4)
        dq[j] = h
        pin.forwardKinematics(model, data, q + dq)
        moved = data.oMi[3].act(local)
        assert np.allclose((moved - point) / h, J[:, j], atol=1e-5)
    assert np.allclose(J[:, 3], 0.0)  # joint 4 does not move link 3


@pytest.mark.parametrize("name", ["planar4", "panda"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_entry_point_gives_the_same_jacobian(name, seed):
    """The robot's ``J*``, the 6-row and the 3-row forms in the three frames agree."""
    robot = ROBOT if name == "planar4" else wbc.load_robot(name)
    rng = np.random.default_rng(seed)
    model, data = robot.model, robot.model.createData()
    q = rng.uniform(-1.0, 1.0, model.nq)
    joint = int(rng.integers(1, model.njoints))
    pin.computeJointJacobians(model, data, q)
    local = rng.normal(scale=0.1, size=3)
    world = data.oMi[joint].act(local)
    J6 = point_jacobian(model, data, joint, world)
    lwa = point_linear_jacobian(model, data, joint, world, "local_world_aligned")
    np.testing.assert_array_equal(J6[:3], lwa)
    np.testing.assert_array_equal(
        J6[3:], pin.getJointJacobian(model, data, joint, pin.LOCAL_WORLD_ALIGNED)[3:]
    )
    np.testing.assert_allclose(point_linear_jacobian(model, data, joint, world), lwa, atol=1e-12)
    in_joint_axes = point_linear_jacobian(model, data, joint, local, "local")
    np.testing.assert_allclose(data.oMi[joint].rotation @ in_joint_axes, lwa, atol=1e-12)
    robot.update(q)
    np.testing.assert_array_equal(robot.point_jacobian(joint, world), J6[robot.axes])


def test_an_unknown_frame_is_refused():
    data = ROBOT.model.createData()
    with pytest.raises(ValueError, match="frame"):
        point_linear_jacobian(ROBOT.model, data, 1, np.zeros(3), "body")
