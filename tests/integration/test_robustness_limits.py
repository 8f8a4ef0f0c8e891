"""Joint limits from the URDF: inequalities for the QP methods, the closed forms' fallback
(lexicographic solve: the task gives way, the reaction is kept), the contact constraint
exact whenever the limits admit it.

The controller bounds each tick (``ControllerConfig.joint_limits``, on by default) by

    max(−q̇_max, (q_min − q)/T_s) ≤ q̇ ≤ min(q̇_max, (q_max − q)/T_s),

so that one period at the command keeps ``q`` inside its position limits. ``osqp`` and
``proxsuite`` add these as box rows and keep ``S q̇ = ṗ_c`` as an equality; ``kkt`` and
``paper`` keep their unbounded command where it fits, else scale only its task part by the
largest ``α ∈ (0, 1]`` that fits (the reaction kept whole), else solve the priority levels
lexicographically (docs/safety_model.md).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.defaults import DEFAULT_PERIOD
from wbc.robots_catalog import robots_dir

PLANAR = wbc.load_robot("planar4")
PANDA = wbc.load_robot("panda")
T = DEFAULT_PERIOD  # the controller's default T_s
Q_PLANAR = np.array([0.3, 0.6, -0.4, 0.5])
Q_PANDA = np.array([0.1, 0.5, 0.2, -1.5, 0.3, 1.2, 0.4])


_CONTROLLERS: dict[tuple[int, str, bool], wbc.UnifiedController] = {}


def controller(robot, method, limits=True) -> wbc.UnifiedController:
    """A reset controller (built once per robot, method and limits: construction is slow)."""
    key = (id(robot), method, limits)
    if key not in _CONTROLLERS:
        # The QP's answer, not its timing: no per-tick time budget (tested on its own).
        options = {"time_budget": None} if method in ("osqp", "proxsuite") else {}
        config = wbc.ControllerConfig(method=method, joint_limits=limits, solver_options=options)
        _CONTROLLERS[key] = wbc.UnifiedController(robot, config)
    ctrl = _CONTROLLERS[key]
    ctrl.reset()
    return ctrl


def assert_within_limits(robot: wbc.Robot, q: np.ndarray, qdot: np.ndarray, tol=1e-6) -> None:
    assert np.all(np.abs(qdot) <= robot.velocity_limit + tol)
    after = q + T * qdot
    assert np.all(after >= robot.position_lower - tol * T)
    assert np.all(after <= robot.position_upper + tol * T)


@pytest.mark.parametrize("method", ["osqp", "proxsuite"])
@settings(max_examples=60)
@given(
    speed=st.floats(1.0, 6.0),
    direction=st.floats(0.0, 2 * np.pi),
    force=st.lists(st.floats(-60.0, 60.0), min_size=2, max_size=2),
)
def test_qp_holds_velocity_limits_as_inequalities_with_the_contact_exact(
    method, speed, direction, force
):
    # A fast EE task saturates the distal joints; the contact on link 2 only needs joints 1–2.
    task = speed * np.array([np.cos(direction), np.sin(direction)])
    contact = [wbc.Contact(2, [*force, 0.0])]
    bounded = controller(PLANAR, method).step(
        Q_PLANAR, np.zeros(4), contacts=contact, task_velocity=task
    )
    free = controller(PLANAR, "kkt", limits=False).step(
        Q_PLANAR, np.zeros(4), contacts=contact, task_velocity=task
    )
    result = bounded.solve
    assert_within_limits(PLANAR, Q_PLANAR, bounded.qdot)
    if result.status == "solved":
        assert result.contact_residual <= 1e-6, result.message
        # Bounds can only cost EE accuracy, never buy it.
        assert result.task_residual >= free.solve.task_residual - 1e-6
    else:  # the contact itself does not fit the limits: reported, least squares within them
        assert result.status == "contact_relaxed" and result.fallback
        assert "infeasible" in result.message.lower()


@pytest.mark.parametrize("method", ["osqp", "proxsuite"])
def test_active_velocity_limits_keep_the_contact_exact(method):
    task = np.array([4.0, -2.0])
    # At its point: without one the proximal end of link 2 is held too, and this exact
    # admittance would move it inward (tests/unit/admittance/test_admittance_contact.py).
    tip = PLANAR.equivalent_point(2, q=Q_PLANAR)
    contact = [wbc.Contact(2, [30.0, -20.0, 0.0], point=tip)]
    free = controller(PLANAR, "kkt", limits=False).step(
        Q_PLANAR, np.zeros(4), contacts=contact, task_velocity=task
    )
    assert np.any(np.abs(free.qdot) > PLANAR.velocity_limit)  # the limits do bind here
    command = controller(PLANAR, method).step(
        Q_PLANAR, np.zeros(4), contacts=contact, task_velocity=task
    )
    assert command.solve.status == "solved", command.solve.message
    assert command.solve.contact_residual <= 1e-6
    assert_within_limits(PLANAR, Q_PLANAR, command.qdot)
    at_limit = np.isclose(np.abs(command.qdot), PLANAR.velocity_limit, atol=1e-5)
    assert at_limit.any()  # an inequality is active, and held


@pytest.mark.parametrize("method", ["osqp", "proxsuite"])
@pytest.mark.parametrize("gap", [1e-4, 1e-6, 0.0])
def test_qp_holds_the_position_limit_over_one_period(method, gap):
    # Joint 4 just under its upper limit, the task pulling it further: the box row
    # q̇_4 ≤ (q_max − q_4)/T_s stops it at the limit while the contact on link 2 is exact.
    q = Q_PLANAR.copy()
    q[3] = PLANAR.position_upper[3] - gap
    contact = [wbc.Contact(2, [20.0, 10.0, 0.0])]
    task = np.array([0.0, 0.0])
    pull = np.zeros(4)
    pull[3] = 1.0
    probe = controller(PLANAR, "kkt", limits=False)
    task = PLANAR.ee_jacobian(q) @ pull  # the EE velocity that joint 4 alone would give
    free = probe.step(q, np.zeros(4), contacts=contact, task_velocity=task)
    assert q[3] + T * free.qdot[3] > PLANAR.position_upper[3]  # would cross the limit
    command = controller(PLANAR, method).step(q, np.zeros(4), contacts=contact, task_velocity=task)
    assert command.solve.status == "solved", command.solve.message
    assert command.solve.contact_residual <= 1e-6
    assert_within_limits(PLANAR, q, command.qdot)


@pytest.mark.parametrize(
    "robot,q,link", [(PLANAR, Q_PLANAR, 2), (PANDA, Q_PANDA, 4)], ids=["planar4", "panda"]
)
@pytest.mark.parametrize("method", ["kkt", "paper"])
@settings(max_examples=40)
@given(speed=st.floats(2.0, 20.0), force=st.floats(10.0, 300.0))
def test_closed_forms_keep_the_reaction_and_scale_the_task(robot, q, link, method, speed, force):
    task = np.zeros(robot.m)
    task[0] = speed
    contact = [wbc.Contact(link, [0.0, force, 0.0])]
    free = controller(robot, method, limits=False).step(
        q, np.zeros(robot.nv), contacts=contact, task_velocity=task
    )
    command = controller(robot, method).step(
        q, np.zeros(robot.nv), contacts=contact, task_velocity=task
    )
    assert_within_limits(robot, q, command.qdot, tol=1e-12)
    result = command.solve
    ratio = np.abs(free.qdot) / robot.velocity_limit
    if ratio.max() <= 1.0:
        assert result.status == "solved"
        np.testing.assert_array_equal(command.qdot, free.qdot)
        return
    assert not result.fallback and result.status in ("solved", "contact_relaxed")
    if result.status == "contact_relaxed":  # the reaction alone exceeds the limits
        # (or, for paper at the Panda's link 4, n_c < m: its form misses the contact anyway)
        assert result.method in (method, "lexicographic") and result.relaxed_level == "contact"
        return
    # The reaction is kept whole: the contact point moves at the admittance velocity; only
    # the task gives way (lexicographic solve, no task-scaled branch).
    assert result.contact_residual <= 1e-6, result.message
    assert result.method == "lexicographic" and result.task_scale == 1.0


@pytest.fixture(scope="module")
def slow_planar(tmp_path_factory) -> wbc.Robot:
    """planar4 with its URDF edited: 0.5 rad/s and ±1 rad on every joint."""
    text = (robots_dir() / "planar4" / "planar4.urdf").read_text()
    text = re.sub(r'velocity="[0-9.]+"', 'velocity="0.5"', text)
    text = re.sub(r'lower="-?[0-9.]+" upper="-?[0-9.]+"', 'lower="-1.0" upper="1.0"', text)
    path = tmp_path_factory.mktemp("urdf") / "planar4_slow.urdf"
    path.write_text(text)
    return wbc.load_robot(path)


@pytest.mark.parametrize("method", ["kkt", "paper", "osqp", "proxsuite"])
def test_limits_come_from_the_urdf(slow_planar, method):
    np.testing.assert_array_equal(slow_planar.velocity_limit, 0.5)
    ctrl = controller(slow_planar, method)
    q = np.array([0.3, 0.6, -0.4, 0.9995])  # joint 4 within 0.5 mrad of its +1 rad limit
    command = ctrl.step(
        q, np.zeros(4), contacts=[wbc.Contact(2, [40.0, -30.0, 0.0])], task_velocity=[1.5, 1.0]
    )
    assert_within_limits(slow_planar, q, command.qdot)
    assert np.abs(command.qdot).max() <= 0.5 + 1e-6
    assert q[3] + T * command.qdot[3] <= 1.0 + 1e-9
    # The shipped URDF's limits (6–8 rad/s) allow more: the bound is not a library constant.
    wide = controller(PLANAR, method).step(
        q, np.zeros(4), contacts=[wbc.Contact(2, [40.0, -30.0, 0.0])], task_velocity=[1.5, 1.0]
    )
    assert np.abs(wide.qdot).max() > 0.5
