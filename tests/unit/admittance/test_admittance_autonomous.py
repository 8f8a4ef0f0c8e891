"""Autonomous motion by variable stiffness (Section 3, Eqs. 7–18) on a kinematic plant."""

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import Phase, assume, given, settings
from hypothesis import strategies as st

import wbc
from wbc.admittance.autonomous import (
    AxisGroup,
    VariableStiffness,
    orientation_error,
    reference_damping,
    stiffness_cap,
    variable_stiffness,
)
from wbc.controller.config import ControllerConfig
from wbc.defaults import DEFAULT_PERIOD

T = DEFAULT_PERIOD  # the controller's default T_s
V_MAX = 0.25


def test_eq16_stiffness_gives_v_max_in_the_quasi_static_balance():
    mass, zeta = np.array([5.0, 5.0]), 1.0
    delta = np.array([0.3, -0.4])  # ‖Δp‖ = 0.5
    k = variable_stiffness(0.5, mass, V_MAX, zeta, cap=1e9)
    np.testing.assert_allclose(k, 4 * zeta**2 * 5.0 * V_MAX**2 / 0.25)
    c = reference_damping(k, mass, zeta)
    np.testing.assert_allclose(c / np.sqrt(k * mass), 2 * zeta)  # Eq. 7
    # Eq. 12: C ṗ_max = K Δp with ṗ_max = v_max Δp/‖Δp‖ (Eq. 15).
    np.testing.assert_allclose(c * V_MAX * delta / 0.5, k * delta)
    cap = stiffness_cap(5.0, V_MAX, zeta, 0.02)
    assert variable_stiffness(0.0, mass, V_MAX, zeta, cap)[0] == cap
    assert variable_stiffness(0.01, mass, V_MAX, zeta, cap)[0] == cap
    assert variable_stiffness(0.03, mass, V_MAX, zeta, cap)[0] < cap


def test_variable_stiffness_groups_are_independent():
    vs = VariableStiffness(
        np.array([5.0, 5.0, 5.0, 0.2, 0.2, 0.2]),
        1.0,
        (AxisGroup(np.arange(3), 0.25, 0.02), AxisGroup(np.arange(3, 6), 0.5, 0.05)),
    )
    err = np.array([0.3, 0.0, 0.4, 0.0, 0.0, 0.0])
    k = vs(err)
    assert k[0] == k[1] == k[2] == pytest.approx(4 * 5.0 * 0.25**2 / 0.25)
    assert k[3] == k[4] == k[5] == vs.cap[3]  # no orientation error: capped


def test_orientation_error_is_minus_log3_world_frame():
    R = pin.utils.rpyToMatrix(0.1, -0.2, 0.3)
    R_d = pin.utils.rpyToMatrix(-0.3, 0.2, 0.5)
    err = orientation_error(R, R_d)
    # Rotating R about the world axis −err by ‖err‖ reaches R_d.
    np.testing.assert_allclose(pin.exp3(-err) @ R, R_d, atol=1e-12)


def run_planar(start, goal, zeta=1.0, ticks=4000):
    robot = wbc.load_robot("planar4")
    ctrl = wbc.UnifiedController(robot, ControllerConfig(v_max=V_MAX, zeta=zeta))
    q, qdot = np.array(start, dtype=float), np.zeros(4)
    p0 = robot.ee_pose(q)
    target = p0 + np.array(goal)
    velocities, positions = [], []
    for _ in range(ticks):
        cmd = ctrl.step(q, qdot, mode="autonomous", target=target)
        qdot = cmd.qdot
        q = q + T * qdot
        velocities.append(cmd.ee_velocity)
        positions.append(robot.ee_pose(q))
    return p0, target, np.array(velocities), np.array(positions)


def arrival_ticks(p0, target, positions, fraction=0.01):
    remaining = (positions - target) / (p0 - target)
    return [int(np.argmax(np.abs(remaining[:, i]) < fraction)) for i in range(len(target))]


def max_acceleration(distance, cap_distance=0.02):
    """Peak of the law: 4 v_max²/‖Δp₀‖ at the start, v_max ω/e under the cap (ω = 2v/r_cap)."""
    return max(4 * V_MAX**2 / distance, 2 * V_MAX**2 / (np.e * cap_distance))


# Each example is a 4 s simulation: no shrinking (it would take minutes).
@settings(max_examples=8, phases=[Phase.explicit, Phase.reuse, Phase.generate])
@given(
    st.lists(st.floats(0.2, 0.9), min_size=4, max_size=4),
    st.floats(0.08, 0.35),
    st.floats(0.0, 2 * np.pi),
)
def test_planar_motion_limits_speed_synchronises_axes_and_converges(start, distance, angle):
    goal = distance * np.array([np.cos(angle), np.sin(angle)])
    assume(np.min(np.abs(goal)) > 0.03)  # every axis moves: its arrival is well defined
    robot = wbc.load_robot("planar4")
    assume(np.linalg.norm(robot.ee_pose(np.array(start)) + goal) < 1.4)  # inside the reach
    p0, target, v, p = run_planar(start, goal)
    speed = np.linalg.norm(v, axis=1)
    assert speed.max() <= 1.01 * V_MAX
    assert np.linalg.norm(p[-1] - target) < 1e-4
    arrive = arrival_ticks(p0, target, p, fraction=0.02)
    assert min(arrive) > 0 and max(arrive) - min(arrive) <= 1
    # No overshoot at ζ = 1: each axis approaches its goal from its own side.
    remaining = (p - target) / (p0 - target)
    assert remaining.min() > -1e-6
    # Continuous velocity: no step bigger than the admittance allows in one tick.
    assert np.abs(np.diff(v, axis=0)).max() <= 1.05 * max_acceleration(distance) * T
    assert np.linalg.norm(v[0]) <= 1.05 * max_acceleration(distance) * T  # starts from rest


def test_overshoot_only_below_critical_damping():
    p0, target, v2, p2 = run_planar([0.3, 0.6, 0.5, 0.4], [0.2, -0.1], zeta=2.0)
    assert np.linalg.norm(v2, axis=1).max() <= 1.01 * V_MAX
    assert ((p2 - target) / (p0 - target)).min() > -1e-6
    _, _, _, p_half = run_planar([0.3, 0.6, 0.5, 0.4], [0.2, -0.1], zeta=0.5)
    assert ((p_half - target) / (p0 - target)).min() < -1e-3  # ζ < 1 does overshoot


def test_panda_reaches_a_spatial_goal():
    robot = wbc.load_robot("panda")
    cfg = ControllerConfig(v_max=V_MAX, omega_max=0.5)
    ctrl = wbc.UnifiedController(robot, cfg)
    q, qdot = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8]), np.zeros(7)
    start = robot.ee_placement(q)
    goal = pin.SE3(
        start.rotation @ pin.utils.rpyToMatrix(0.2, -0.1, 0.3),
        start.translation + np.array([0.12, -0.08, 0.06]),
    )
    v_lin, v_ang, positions = [], [], []
    for _ in range(3500):
        cmd = ctrl.step(q, qdot, mode="autonomous", target=goal)
        qdot = cmd.qdot
        q = q + T * qdot
        v_lin.append(cmd.ee_velocity[:3])
        v_ang.append(cmd.ee_velocity[3:])
        positions.append(robot.ee_placement(q).translation)
    final = robot.ee_placement(q)
    assert np.linalg.norm(final.translation - goal.translation) < 1e-4
    assert np.linalg.norm(pin.log3(goal.rotation @ final.rotation.T)) < 1e-3
    assert np.linalg.norm(v_lin, axis=1).max() <= 1.01 * V_MAX
    assert np.linalg.norm(v_ang, axis=1).max() <= 1.01 * 0.5
    distance = np.linalg.norm([0.12, -0.08, 0.06])
    assert np.abs(np.diff(v_lin, axis=0)).max() <= 1.05 * max_acceleration(distance) * T
    arrive = arrival_ticks(start.translation, goal.translation, np.array(positions))
    assert max(arrive) - min(arrive) <= 1


def test_panda_position_target_holds_the_orientation():
    robot = wbc.load_robot("panda")
    ctrl = wbc.UnifiedController(robot)
    q, qdot = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8]), np.zeros(7)
    start = robot.ee_placement(q)
    target = start.translation + np.array([0.1, 0.0, -0.05])
    for _ in range(2500):
        cmd = ctrl.step(q, qdot, mode="autonomous", target=target)
        qdot = cmd.qdot
        q = q + T * qdot
    final = robot.ee_placement(q)
    assert np.linalg.norm(final.translation - target) < 1e-4
    assert np.linalg.norm(pin.log3(start.rotation @ final.rotation.T)) < 1e-6
