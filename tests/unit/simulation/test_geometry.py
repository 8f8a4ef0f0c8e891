"""Link capsules of the simulated arm (point Jacobians: tests/unit/test_kinematics.py)."""

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.simulation import LinkGeometry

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


def test_radii_validation():
    with pytest.raises(ValueError):
        LinkGeometry(ROBOT, radius=-0.1)
    assert np.allclose(
        LinkGeometry(ROBOT, radius=(0.01, 0.02, 0.03, 0.04)).radii, [0.01, 0.02, 0.03, 0.04]
    )
