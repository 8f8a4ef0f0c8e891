"""load_robot's package_dirs and locked_joints, the missing-mesh warning, cached link names."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import pytest

import wbc
from wbc.robots_catalog import example_robot_data_dir

PANDA = Path("robots/panda_description/urdf/panda.urdf")
FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


def test_panda_by_urdf_path_finds_its_meshes_and_locks_the_fingers():
    path = example_robot_data_dir() / PANDA
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "meshes could not be loaded"
        robot = wbc.load_robot(path, locked_joints=FINGERS, ee_frame="panda_hand_tcp")
    assert robot.visual_model is not None and robot.visual_model.ngeoms > 0
    assert robot.nv == 7 and robot.link_names == wbc.load_robot("panda").link_names


def test_missing_meshes_warn_and_package_dirs_fix_it(tmp_path: Path):
    urdf = tmp_path / "arm.urdf"
    shutil.copy(example_robot_data_dir() / PANDA, urdf)  # alone: package:// cannot resolve
    with pytest.warns(UserWarning, match="meshes could not be loaded.*package_dirs"):
        bare = wbc.load_robot(urdf)
    assert bare.visual_model is None and bare.nv == 9  # kinematics still there
    share = example_robot_data_dir().parent  # holds example-robot-data/robots/...
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = wbc.load_robot(urdf, package_dirs=[share])
    assert robot.visual_model is not None and str(share) in robot.package_dirs


def test_unknown_locked_joint_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown joint.*'elbow'.*locked_joints"):
        wbc.load_robot("planar4", locked_joints=["elbow"])


def test_locking_a_joint_reduces_the_model():
    full = wbc.load_robot("planar4")
    name = full.model.names[4]
    reduced = wbc.load_robot("planar4", locked_joints=[name])
    assert reduced.nv == full.nv - 1 and name not in reduced.model.names


def test_link_names_are_built_once():
    robot = wbc.load_robot("talos")
    assert robot.link_names is robot.link_names  # the cached tuple, not rebuilt per call
    assert len(robot.link_names) == robot.nv
