"""URDF joint rules (wbc.joint_rules): each edge case a clear error or a held joint.

* no movable joint, inverted or negative limits: ``ValueError`` when the robot is loaded;
* ``velocity="0"``, ``lower == upper`` and a mimic follower: the joint is held, i.e. never
  commanded, by every method, while the other joints still move.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import wbc
from wbc.joint_rules import held_joints, mimic_followers
from wbc.robots_catalog import robots_dir

PLANAR_URDF = (robots_dir() / "planar4" / "planar4.urdf").read_text()
Q = np.array([0.3, 0.6, -0.4, 0.5])
METHODS = ["kkt", "paper", "osqp", "proxsuite"]


def edited(tmp_path: Path, joint: str, limit: str | None = None, extra: str = "") -> Path:
    """planar4 with ``joint``'s <limit> replaced by ``limit`` and ``extra`` added in it."""
    text = PLANAR_URDF
    start = text.index(f'<joint name="{joint}"')
    end = text.index("</joint>", start)
    block = text[start:end]
    if limit is not None:
        block = re.sub(r"<limit [^>]*/>", limit, block)
    text = text[:start] + block + extra + text[end:]
    path = tmp_path / f"planar4_{joint}.urdf"
    path.write_text(text)
    return path


def test_a_model_without_movable_joints_is_rejected_when_loaded(tmp_path):
    text = re.sub(r'type="revolute"', 'type="fixed"', PLANAR_URDF)
    path = tmp_path / "frozen.urdf"
    path.write_text(text)
    with pytest.raises(ValueError, match="no movable joints"):
        wbc.load_robot(path, ee_frame="ee_link")


def test_inverted_limits_are_rejected_naming_the_joint(tmp_path):
    path = edited(tmp_path, "joint3", '<limit lower="1.0" upper="-1.0" effort="60" velocity="8"/>')
    with pytest.raises(ValueError, match=r"joint3.*lower > upper"):
        wbc.load_robot(path)


def test_a_negative_velocity_limit_is_rejected_when_loaded(tmp_path):
    path = edited(tmp_path, "joint2", '<limit lower="-1" upper="1" effort="60" velocity="-2"/>')
    # Pinocchio itself rejects it (its message: "min_velocity are greater than max_velocity").
    with pytest.raises(ValueError, match="velocity"):
        wbc.load_robot(path)


def held_robot(tmp_path: Path, case: str) -> wbc.Robot:
    """planar4 whose joint 2 is held by ``case``."""
    if case == "velocity 0":
        path = edited(
            tmp_path, "joint2", '<limit lower="-2.9" upper="2.9" effort="1" velocity="0"/>'
        )
    elif case == "equal limits":
        path = edited(
            tmp_path, "joint2", '<limit lower="0.6" upper="0.6" effort="1" velocity="6"/>'
        )
    else:  # a mimic follower of joint 1
        path = edited(tmp_path, "joint2", extra='<mimic joint="joint1" multiplier="1"/>')
    return wbc.load_robot(path)


@pytest.mark.parametrize("case", ["velocity 0", "equal limits", "mimic"])
def test_the_rule_marks_the_joint_as_held(tmp_path, case):
    robot = held_robot(tmp_path, case)
    held, reasons = held_joints(robot.model, mimic_followers(robot.urdf_path))
    np.testing.assert_array_equal(held, [1])
    assert list(reasons) == ["joint2"]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("case", ["velocity 0", "equal limits", "mimic"])
def test_a_held_joint_is_never_commanded_and_the_others_move(tmp_path, case, method):
    robot = held_robot(tmp_path, case)
    ctrl = wbc.UnifiedController(robot, wbc.ControllerConfig(method=method))
    for force, contacts in (
        ([5.0, -3.0], []),
        ([0.0, 0.0], [wbc.Contact(3, [30.0, -20.0, 0.0])]),
        ([2.0, 1.0], [wbc.Contact(2, [0.0, 25.0, 0.0])]),
    ):
        command = ctrl.step(
            Q, np.zeros(4), ee_force=force, contacts=contacts, task_velocity=[0.2, -0.1]
        )
        assert command.qdot[1] == 0.0  # exactly: the joint is not commanded at all
        assert np.abs(command.qdot).max() > 1e-3  # and the arm did not stall (kkt scaling)


def test_the_catalogue_locks_or_holds_every_mimic_follower():
    talos = wbc.load_robot("talos")
    followers = mimic_followers(talos.urdf_path)
    assert len(followers) == 12
    held, reasons = held_joints(talos.model, followers)
    assert {reasons[name] for name in followers} == {"mimic follower"}
    panda = wbc.load_robot("panda")  # its mimic finger is locked at load
    assert "panda_finger_joint2" not in list(panda.model.names)
