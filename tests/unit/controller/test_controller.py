"""The unified controller (Eqs. 44–47): bumpless mode switches, input checks, limits."""

import copy

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.controller.config import ControllerConfig
from wbc.defaults import DEFAULT_PERIOD

T = DEFAULT_PERIOD  # the controller's default T_s
Q0 = np.array([0.3, 0.6, 0.5, 0.4])


def test_without_contact_the_command_is_eq_47(planar4):
    ctrl = wbc.UnifiedController(planar4)
    cmd = ctrl.step(Q0, np.zeros(4), ee_force=np.array([8.0, -3.0]))
    J = planar4.ee_jacobian(Q0)
    np.testing.assert_allclose(J @ cmd.qdot, cmd.ee_velocity, atol=1e-12)
    np.testing.assert_allclose(cmd.qdot, np.linalg.pinv(J) @ cmd.ee_velocity, atol=1e-9)
    assert cmd.mode == "cooperative" and cmd.heaviside == 0 and cmd.delta == 1
    assert np.all(cmd.stiffness == 0.0)


def test_mode_switches_are_bumpless(planar4):
    """cooperative → autonomous → contact → autonomous: ṗ_o moves by at most one tick's worth."""
    cfg = ControllerConfig()
    ctrl = wbc.UnifiedController(planar4, cfg)
    q, qdot = Q0.copy(), np.zeros(4)
    goal = planar4.ee_pose(q) + np.array([0.25, -0.1])
    history, steps = [], []
    for k in range(3000):
        mode = "cooperative" if k < 500 else "autonomous"
        force = np.array([15.0, 5.0]) if k < 500 else None
        contacts = [wbc.Contact(2, [0.0, 30.0, 0.0])] if 1200 <= k < 1400 else []
        cmd = ctrl.step(q, qdot, ee_force=force, contacts=contacts, mode=mode, target=goal)
        history.append(cmd.ee_velocity)
        # One tick of the admittance moves ṗ by T_s/M · |f − C ṗ − K Δp| at most.
        resultant = (0.0 if force is None else force) - cmd.damping * ctrl.ee_velocity_state
        resultant = resultant - cmd.stiffness * cmd.goal_error
        steps.append(np.abs(resultant).max() * T / cfg.mass)
        qdot = cmd.qdot
        q = q + T * qdot
    v = np.array(history)
    jumps = np.abs(np.diff(v, axis=0)).max(axis=1)
    for switch in (500, 1200, 1400):
        assert jumps[switch - 1] <= 2.0 * max(steps[switch - 1], steps[switch]) + 1e-12
    assert np.linalg.norm(v[499]) > 0.1  # the hand had the arm moving when the mode changed
    assert jumps.max() < 5e-3
    assert np.linalg.norm(planar4.ee_pose(q) - goal) < 1e-3


def test_task_velocity_replaces_the_admittance_and_seeds_its_state(planar4):
    ctrl = wbc.UnifiedController(planar4)
    task = np.array([0.5, -0.2])
    cmd = ctrl.step(Q0, np.zeros(4), task_velocity=task)
    np.testing.assert_array_equal(cmd.ee_velocity, task)
    np.testing.assert_array_equal(ctrl.ee_velocity_state, task)
    # Dropping it continues from that state (no bump): the admittance decays it by one tick.
    nxt = ctrl.step(Q0, cmd.qdot)
    assert np.abs(nxt.ee_velocity - task).max() < 0.01


def test_joint_limits_bound_the_command(planar4):
    ctrl = wbc.UnifiedController(planar4)
    q = np.array([2.9 - 1e-4, 0.6, 0.5, 0.4])  # joint 1 a hair below its upper limit
    task = 4.0 * planar4.ee_jacobian(q)[:, 0]  # mostly joint 1 turning up
    free = wbc.UnifiedController(planar4, ControllerConfig(joint_limits=False))
    assert free.step(q, np.zeros(4), task_velocity=task).qdot[0] > 1e-4 / T
    cmd = ctrl.step(q, np.zeros(4), task_velocity=task)
    assert cmd.qdot[0] <= 1e-4 / T + 1e-9
    assert np.all(np.abs(cmd.qdot) <= planar4.velocity_limit + 1e-9)


def snapshot(ctrl):
    # The robot view is kinematic scratch space, not state: shared, never copied (the
    # compiled backend's view holds the core's workspace, which cannot be copied).
    state = {k: v for k, v in vars(ctrl).items() if k not in ("robot", "_solver", "_tick")}
    return copy.deepcopy(state, memo={id(ctrl.robot): ctrl.robot})


def assert_same_state(a, b):
    assert a.keys() == b.keys()
    for key in a:
        va, vb = a[key], b[key]
        if isinstance(va, np.ndarray):
            np.testing.assert_array_equal(va, vb)
        elif hasattr(va, "__dict__") and not isinstance(va, type):
            assert_same_state(vars(va), vars(vb))
        elif isinstance(va, dict):
            assert va.keys() == vb.keys()


BAD_CALLS = [
    (dict(q=np.array([np.nan, 0, 0, 0])), "q"),
    (dict(qdot=np.array([0, np.inf, 0, 0])), "qdot"),
    (dict(q=np.zeros(3)), "shape"),
    (dict(ee_force=np.array([1.0, np.nan])), "ee_force"),
    (dict(ee_force=np.zeros(3)), "ee_force"),
    (dict(contacts=[("link2", [1, 0, 0])]), "Contact"),
    (dict(mode="teleop"), "mode"),
    (dict(mode="autonomous"), "target"),
    (dict(mode="autonomous", target=[0.1, np.nan]), "target"),
    (dict(mode="autonomous", target=[0.1, 0.2, 0.3]), "target"),
    (dict(task_velocity=[0.1]), "task_velocity"),
]


@pytest.mark.parametrize(("kwargs", "word"), BAD_CALLS)
def test_bad_input_raises_and_leaves_state_unchanged(planar4, kwargs, word):
    ctrl = wbc.UnifiedController(planar4)
    q, qdot = Q0.copy(), np.zeros(4)
    for _ in range(20):
        cmd = ctrl.step(
            q, qdot, ee_force=np.array([10.0, 2.0]), contacts=[wbc.Contact(2, [0.0, 20.0, 0.0])]
        )
        qdot = cmd.qdot
        q = q + T * qdot
    before = snapshot(ctrl)
    call = dict(q=q, qdot=qdot, ee_force=np.array([10.0, 2.0]))
    call.update(kwargs)
    with pytest.raises(ValueError, match=word):
        ctrl.step(**call)
    assert_same_state(before, snapshot(ctrl))
    # The next valid call continues exactly as if the bad one never happened.
    twin = wbc.UnifiedController(planar4)
    q2, qd2 = Q0.copy(), np.zeros(4)
    for _ in range(20):
        c2 = twin.step(
            q2, qd2, ee_force=np.array([10.0, 2.0]), contacts=[wbc.Contact(2, [0.0, 20.0, 0.0])]
        )
        qd2 = c2.qdot
        q2 = q2 + T * qd2
    a = ctrl.step(q, qdot, ee_force=np.array([10.0, 2.0]))
    b = twin.step(q2, qd2, ee_force=np.array([10.0, 2.0]))
    np.testing.assert_array_equal(a.qdot, b.qdot)


def test_unknown_or_repeated_links_raise(planar4):
    ctrl = wbc.UnifiedController(planar4)
    with pytest.raises(ValueError, match="unknown link"):
        ctrl.step(Q0, np.zeros(4), contacts=[wbc.Contact("elbow", [1.0, 0, 0])])
    with pytest.raises(ValueError, match="out of range"):
        ctrl.step(Q0, np.zeros(4), contacts=[wbc.Contact(7, [1.0, 0, 0])])
    with pytest.raises(ValueError, match="twice"):
        ctrl.step(
            Q0,
            np.zeros(4),
            contacts=[wbc.Contact(2, [1.0, 0, 0]), wbc.Contact("link2", [0, 1.0, 0])],
        )
    with pytest.raises(ValueError, match="force"):
        wbc.Contact(2, [1.0, 0.0])
    with pytest.raises(ValueError, match="point"):
        wbc.Contact(2, [1.0, 0.0, 0.0], point=[0.0, np.nan, 0.0])


def test_spatial_targets_and_reset():
    robot = wbc.load_robot("panda")
    ctrl = wbc.UnifiedController(robot)
    q = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8])
    with pytest.raises(ValueError, match="target"):
        ctrl.step(q, np.zeros(7), mode="autonomous", target=np.zeros(6))
    placement = robot.ee_placement(q)
    goal = pin.SE3(placement.rotation, placement.translation + np.array([0.1, 0, 0]))
    cmd = ctrl.step(q, np.zeros(7), mode="autonomous", target=goal)
    assert cmd.heaviside == 1 and cmd.goal_error[0] == pytest.approx(-0.1)
    np.testing.assert_allclose(cmd.goal_error[3:], 0.0, atol=1e-12)
    assert np.linalg.norm(ctrl.ee_velocity_state) > 0.0
    ctrl.reset()
    assert np.all(ctrl.ee_velocity_state == 0.0)


def test_every_solver_method_gives_the_same_command(planar4):
    contacts = [wbc.Contact(2, [0.0, 25.0, 0.0])]
    commands = {}
    for method in ("kkt", "paper", "osqp", "proxsuite"):
        ctrl = wbc.UnifiedController(planar4, ControllerConfig(method=method, joint_limits=False))
        commands[method] = ctrl.step(
            Q0, np.zeros(4), contacts=contacts, task_velocity=np.array([0.3, 0.0])
        )
    for method, cmd in commands.items():
        assert cmd.solve.requested_method == method
        np.testing.assert_allclose(cmd.qdot, commands["kkt"].qdot, atol=1e-5)
