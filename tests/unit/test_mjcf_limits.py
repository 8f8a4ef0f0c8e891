"""An MJCF robot carries its joint limits: position, velocity and effort (wbc.mjcf_limits)."""

from __future__ import annotations

import numpy as np
import pytest

import wbc

pytest.importorskip("mujoco")

#: A two-joint arm whose limits sit where MJCF files keep them: ``range`` on the joints,
#: ``actuatorfrcrange`` on one joint, a force-limited motor with a gear on the other, a
#: velocity actuator on the first and a custom velocity numeric on the second.
ARM = """
<mujoco model="limited_arm">
  <compiler angle="radian" autolimits="true"/>
  <default><joint type="hinge" axis="0 0 1"/></default>
  <worldbody>
    <body name="b1">
      <joint name="shoulder" range="-1.5 2.0" actuatorfrcrange="-40 40"/>
      <inertial pos="0.2 0 0" mass="2" diaginertia="0.01 0.03 0.03"/>
      <body name="b2" pos="0.4 0 0">
        <joint name="elbow" range="-2.5 0.5"/>
        <inertial pos="0.15 0 0" mass="1" diaginertia="0.005 0.01 0.01"/>
        <site name="tip" pos="0.3 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity joint="shoulder" kv="20" ctrlrange="-3 3" gear="2"/>
    <motor joint="elbow" gear="5" forcerange="-4 6"/>
  </actuator>
  <custom><numeric name="velocity_limit:elbow" data="4.5"/></custom>
</mujoco>
"""


def test_an_mjcf_robot_carries_its_position_velocity_and_effort_limits(tmp_path):
    path = tmp_path / "limited_arm.xml"
    path.write_text(ARM)
    robot = wbc.load_robot(path, ee_frame="tip")
    assert np.allclose(robot.model.lowerPositionLimit, [-1.5, -2.5])
    assert np.allclose(robot.model.upperPositionLimit, [2.0, 0.5])
    # shoulder: the joint's own actuatorfrcrange; elbow: min(4, 6) N·m motor force × gear 5.
    assert np.allclose(robot.effort_limit, [40.0, 20.0])
    # shoulder: velocity actuator ctrlrange 3 / gear 2; elbow: the custom numeric.
    assert np.allclose(robot.velocity_limit, [1.5, 4.5])


def test_an_mjcf_without_limits_leaves_them_unbounded(tmp_path):
    text = (
        ARM.replace(' range="-1.5 2.0" actuatorfrcrange="-40 40"', "")
        .replace(' range="-2.5 0.5"', "")
        .replace("<actuator>", "<!--")
        .replace("</actuator>", "-->")
        .replace('<custom><numeric name="velocity_limit:elbow" data="4.5"/></custom>', "")
    )
    path = tmp_path / "free_arm.xml"
    path.write_text(text)
    robot = wbc.load_robot(path, ee_frame="tip")
    assert np.isinf(robot.effort_limit).all()
    assert np.isinf(robot.velocity_limit).all()


def test_generated_mjcf_round_trips_the_urdf_limits(tmp_path):
    from wbc.simulation.mjcf import robot_mjcf

    panda = wbc.load_robot("panda")
    path = tmp_path / "panda.xml"
    path.write_text(robot_mjcf(panda))
    again = wbc.load_robot(path, ee_frame=panda.ee_frame)
    assert np.allclose(again.effort_limit, panda.effort_limit, rtol=0, atol=0)
    assert np.allclose(again.velocity_limit, panda.velocity_limit, rtol=0, atol=0)
    assert np.allclose(again.model.lowerPositionLimit, panda.model.lowerPositionLimit, atol=0)
    assert np.allclose(again.model.upperPositionLimit, panda.model.upperPositionLimit, atol=0)
