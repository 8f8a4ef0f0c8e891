"""Compiled kinematics against Pinocchio's Python bindings: placements, Jacobians, mass.

The core rebuilds the ``pinocchio.Model`` from arrays (:mod:`wbc.compiled.model_export`) and
runs the same algorithms in C++, so every quantity must agree to round-off (1e-12) at any
configuration, on the planar arm, UR5, Panda and the 44-DOF Talos.
"""

from __future__ import annotations

from functools import cache
from types import ModuleType
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.compiled.model_export import compiled_kinematics, model_arrays
from wbc.kinematics import point_jacobian
from wbc.safety.effective_mass import mobility

ROBOTS = ("planar4", "ur5", "panda", "talos")
TOL = 1e-12
REFERENCES = (pin.WORLD, pin.LOCAL, pin.LOCAL_WORLD_ALIGNED)


@cache
def _robot(name: str) -> wbc.Robot:
    return wbc.load_robot(name)


@cache
def _compiled(name: str) -> Any:
    return compiled_kinematics(_robot(name).model)


def _configuration(robot: wbc.Robot, fractions: list[float]) -> np.ndarray:
    """A configuration inside the position limits (±π where a limit is infinite)."""
    lower = np.where(np.isfinite(robot.position_lower), robot.position_lower, -np.pi)
    upper = np.where(np.isfinite(robot.position_upper), robot.position_upper, np.pi)
    return lower + np.asarray(fractions[: robot.nv]) * (upper - lower)


FRACTIONS = st.lists(st.floats(0.0, 1.0), min_size=44, max_size=44)
POINT = st.tuples(*(st.floats(-0.5, 0.5) for _ in range(3)))


@pytest.mark.parametrize("name", ROBOTS)
@settings(max_examples=15, deadline=None, derandomize=True)
@given(fractions=FRACTIONS, offset=POINT, pick=st.integers(0, 10_000))
def test_compiled_kinematics_equal_pinocchio(
    core: ModuleType, name: str, fractions: list[float], offset: tuple[float, ...], pick: int
) -> None:
    robot = _robot(name)
    model, data = robot.model, robot.data
    kin = _compiled(name)
    q = _configuration(robot, fractions)
    robot.update(q)
    kin.update(q)
    for joint in range(model.njoints):
        assert np.abs(kin.joint_placement(joint) - data.oMi[joint].homogeneous).max() <= TOL
    for frame in range(model.nframes):
        assert np.abs(kin.frame_placement(frame) - data.oMf[frame].homogeneous).max() <= TOL
    # The EE frame's Jacobian in every reference frame (the tick uses LOCAL_WORLD_ALIGNED).
    ee = model.getFrameId(robot.ee_frame)
    for reference in REFERENCES:
        expected = pin.getFrameJacobian(model, data, ee, reference)
        assert np.abs(kin.frame_jacobian(ee, int(reference)) - expected).max() <= TOL
    # A contact point on one link: the point Jacobian of wbc.kinematics (Eq. 24's J*).
    joint = 1 + pick % robot.nv
    point = data.oMi[joint].translation + np.asarray(offset)
    expected = point_jacobian(model, data, joint, point)
    assert np.abs(kin.point_jacobian(joint, point) - expected).max() <= TOL
    for reference in REFERENCES:
        expected = pin.getJointJacobian(model, data, joint, reference)
        assert np.abs(kin.joint_jacobian(joint, int(reference)) - expected).max() <= TOL


@pytest.mark.parametrize("name", ROBOTS)
@settings(max_examples=8, deadline=None, derandomize=True)
@given(fractions=FRACTIONS)
def test_compiled_mass_matrix_and_mobility_equal_pinocchio(
    core: ModuleType, name: str, fractions: list[float]
) -> None:
    robot = _robot(name)
    model, data = robot.model, robot.data
    kin = _compiled(name)
    q = _configuration(robot, fractions)
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    assert np.abs(kin.mass_matrix(q) - M).max() <= TOL * max(1.0, np.abs(M).max())
    robot.update(q)
    J = pin.getFrameJacobian(model, data, model.getFrameId(robot.ee_frame), pin.WORLD)[:3]
    W = mobility(model, data, q, J)
    assert np.abs(kin.mobility(q, J) - W).max() <= 1e-10 * max(1.0, np.abs(W).max())


def test_rebuilt_model_has_the_velocity_indices_and_frames(core: ModuleType) -> None:
    for name in ROBOTS:
        model = _robot(name).model
        kin = _compiled(name)
        assert (kin.nq, kin.nv, kin.njoints, kin.nframes) == (
            model.nq,
            model.nv,
            model.njoints,
            model.nframes,
        )


def test_bad_input_is_a_clear_error(core: ModuleType) -> None:
    kin = _compiled("planar4")
    with pytest.raises(ValueError, match="q must have 4"):
        kin.update(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        kin.update(np.array([0.0, np.nan, 0.0, 0.0]))
    with pytest.raises(IndexError):
        kin.frame_placement(10_000)


def test_export_rejects_a_joint_type_the_core_does_not_have() -> None:
    model = pin.buildSampleModelHumanoid()  # a free-flyer root
    with pytest.raises(ValueError, match="no joint type"):
        model_arrays(model)
