"""Contact admittances (Section 4, Eq. 19): onset, release and the safety-priority reaction."""

import numpy as np
import pytest
import scipy.linalg

import wbc
from wbc.admittance.contact import ContactAdmittance
from wbc.admittance.discrete import euler_coefficients, zoh_coefficients
from wbc.controller.config import ContactReleaseConfig, ContactSafetyConfig, ControllerConfig
from wbc.defaults import DEFAULT_PERIOD

T = DEFAULT_PERIOD  # the controller's default T_s
Q0 = np.array([0.3, 0.6, 0.5, 0.4])


def test_state_starts_at_onset_velocity_and_follows_eq_19():
    adm = ContactAdmittance(0.5, 1500.0, T, 2)
    adm.start(np.array([0.8, -0.1]))
    f = np.array([-30.0, 5.0])
    A, b = zoh_coefficients(0.5, 1500.0, T)
    np.testing.assert_allclose(adm.step(f), A * np.array([0.8, -0.1]) + b * f)
    euler = ContactAdmittance(2.0, 100.0, T, 2, discretization="euler")
    euler.start(np.array([1.0, 0.0]))
    A_e, b_e = euler_coefficients(2.0, 100.0, T)
    np.testing.assert_allclose(euler.step(f), A_e * np.array([1.0, 0.0]) + b_e * f)


def test_release_needs_quiet_force_for_hold_time_and_a_decayed_state():
    adm = ContactAdmittance(
        1.0, 100.0, T, 2, force_threshold=1.0, hold_time=0.02, release_speed=1e-3
    )
    adm.start(np.array([0.5, 0.0]))
    adm.step(np.array([-20.0, 0.0]))
    assert not adm.released
    ticks = 0
    while not adm.released:
        adm.step(np.array([0.05, 0.0]) if ticks % 2 else None)  # under the threshold
        ticks += 1
        assert ticks < 10_000
    assert adm.quiet_time >= 0.02 and np.linalg.norm(adm.velocity) <= 1e-3
    # A force above the threshold resets the hold timer.
    adm.step(np.array([5.0, 0.0]))
    assert adm.quiet_time == 0.0 and not adm.released


def constrained_task_error(J, v_task, S, v_contact):
    """Independent reference: min ‖J q̇ − ṗ_o‖ over {S q̇ = ṗ_c} by null-space projection."""
    q_p = np.linalg.pinv(S) @ v_contact
    N = scipy.linalg.null_space(S)
    if N.size == 0:
        return float(np.linalg.norm(J @ q_p - v_task))
    z = np.linalg.lstsq(J @ N, v_task - J @ q_p, rcond=None)[0]
    return float(np.linalg.norm(J @ (q_p + N @ z) - v_task))


def make_controller(robot, **kw):
    return wbc.UnifiedController(robot, ControllerConfig(method="kkt", **kw))


def test_contact_point_follows_the_admittance_and_ee_keeps_its_task():
    robot = wbc.load_robot("planar4")
    ctrl = make_controller(robot, contact_mass=1.0, contact_damping=100.0)
    q, task = Q0.copy(), np.array([0.25, 0.0])
    qdot = ctrl.step(q, np.zeros(4), task_velocity=task).qdot
    q = q + T * qdot
    force = np.array([-25.0, 10.0, 0.0])
    for k in range(200):
        # At its point (the equivalent point): without one the contact also protects the
        # proximal end of link 2, which this exact admittance would move inward
        # (test_a_contact_without_point_holds_its_whole_link).
        point = robot.equivalent_point(2, q=q)
        contact = wbc.Contact("link2", force, point=point)
        cmd = ctrl.step(q, qdot, contacts=[contact], task_velocity=task)
        (state,) = cmd.contacts
        J_star, _ = robot.contact_jacobian(2, q=q)
        S = J_star[[0, 1]]
        if k == 0:  # onset: the state starts at Vᵀ J_c q̇ and the force acts on it
            A, b = zoh_coefficients(1.0, 100.0, T)
            np.testing.assert_allclose(state.velocity, A * (S @ qdot) + b * force[:2])
            assert state.onset
        assert cmd.solve.contact_residual <= 1e-9
        np.testing.assert_allclose(S @ cmd.qdot, state.velocity, atol=1e-9)
        J = robot.ee_jacobian(q)
        reference = constrained_task_error(J, task, S, state.velocity)
        # Equal up to the regularisation ε = 1e-9 of the solve.
        assert cmd.solve.task_residual == pytest.approx(reference, abs=1e-7)
        assert reference < 1e-9  # two free joints after link 2: the EE task is kept exactly
        qdot = cmd.qdot
        q = q + T * qdot
    # The admittance pushed the contact point along the force: f_c / C_c in steady state.
    np.testing.assert_allclose(state.velocity, force[:2] / 100.0, rtol=1e-3)


def test_a_contact_without_point_holds_its_whole_link():
    """``Contact(2, f)``: the equality sits at link 2's equivalent point, and both ends of
    its segment get a non-penetration row. Here the exact admittance would move the
    proximal end (joint 2's origin) into the obstacle; that end ranks above the equality,
    so the contact gives way by least squares and the status says so."""
    robot = wbc.load_robot("planar4")
    q, task = Q0.copy(), np.array([0.25, 0.0])
    force = np.array([-25.0, 10.0, 0.0])
    normal = force[:2] / np.linalg.norm(force[:2])
    ctrl = make_controller(robot, contact_mass=1.0, contact_damping=100.0)
    free = make_controller(
        robot,
        contact_mass=1.0,
        contact_damping=100.0,
        contact_safety=ContactSafetyConfig(enforce_rows=False),
    )
    qdot = np.zeros(4)
    cmd = ctrl.step(q, qdot, contacts=[wbc.Contact(2, force)], task_velocity=task)
    exact = free.step(q, qdot, contacts=[wbc.Contact(2, force)], task_velocity=task)
    (state,) = cmd.contacts
    bound = min(0.0, float(normal @ state.velocity))
    robot.update(q)
    ends = [robot.data.oMi[2].translation.copy(), robot.equivalent_point(2)]
    along = [float(normal @ robot.point_jacobian(2, p)[:2] @ exact.qdot) for p in ends]
    assert along[0] < bound - 1e-3  # the exact admittance moves the proximal end inward
    assert exact.solve.status == "solved" and exact.solve.contact_residual <= 1e-9
    for p in ends:
        assert float(normal @ robot.point_jacobian(2, p)[:2] @ cmd.qdot) >= bound - 1e-9
    assert cmd.solve.status == "contact_relaxed" and cmd.solve.relaxed_level == "contact"
    assert cmd.solve.contact_residual > 1e-6


@pytest.mark.parametrize("memory_time", [0.0, 0.3])
def test_task_resumes_after_release(memory_time):
    """Released, the task resumes: at once without contact memory; with a memory (0.3 s
    here, 2 s by default) slowed along its own direction while the point is remembered, in
    full after."""
    robot = wbc.load_robot("planar4")
    rule = ContactReleaseConfig(force_threshold=1.0, hold_time=0.01, release_speed=5e-3)
    memory = ContactSafetyConfig(memory_time=memory_time)
    ctrl = make_controller(robot, contact_release=rule, contact_safety=memory)
    q, qdot, task = Q0.copy(), np.zeros(4), np.array([0.0, 0.2])
    for k in range(600):
        contacts = [wbc.Contact(3, [0.0, -40.0, 0.0])] if k < 50 else []
        cmd = ctrl.step(q, qdot, contacts=contacts, task_velocity=task)
        if 0 < k < 50:
            assert len(cmd.contacts) == 1
        if memory_time > 0.0 and k == 150:
            slowed = robot.ee_jacobian(q) @ cmd.qdot
            assert cmd.remembered_points > 0
            assert 0.0 < slowed[1] < task[1] and abs(slowed[0]) < 1e-6  # along the task
        q_tick, qdot = q, cmd.qdot
        q = q + T * qdot
    assert cmd.contacts == () and ctrl.active_contacts == ()
    assert cmd.remembered_points == 0
    J = robot.ee_jacobian(q_tick)
    np.testing.assert_allclose(J @ cmd.qdot, task, atol=1e-9)


def test_several_contacts_and_a_given_point():
    robot = wbc.load_robot("planar4")
    ctrl = make_controller(robot)
    q = Q0.copy()
    robot.update(q)
    start, end = robot.equivalent_point(1), robot.equivalent_point(2)
    point = 0.5 * (start + end)  # middle of link 2
    tip = robot.equivalent_point(4)  # at its equivalent point (else its whole link is held)
    contacts = [
        wbc.Contact(2, [10.0, -20.0, 0.0], point=point),
        wbc.Contact(4, [0, 15.0, 0], point=tip),
    ]
    cmd = ctrl.step(q, np.zeros(4), contacts=contacts, task_velocity=np.array([0.1, 0.0]))
    assert [c.link for c in cmd.contacts] == [2, 4]
    assert cmd.solve.contact_residual <= 1e-9
    for state in cmd.contacts:
        J_star, _ = robot.contact_jacobian(state.link, None if state.link == 4 else point, q=q)
        np.testing.assert_allclose(J_star[[0, 1]] @ cmd.qdot, state.velocity, atol=1e-9)
    np.testing.assert_allclose(cmd.contacts[0].point, point, atol=1e-12)


def test_panda_contact_is_met_on_three_axes():
    robot = wbc.load_robot("panda")
    ctrl = make_controller(robot)
    q = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8])
    cmd = ctrl.step(
        q,
        np.zeros(7),
        contacts=[wbc.Contact("panda_link5", [0.0, 20.0, -5.0])],
        task_velocity=np.array([0.1, 0, 0, 0, 0, 0]),
    )
    (state,) = cmd.contacts
    assert state.axes == (0, 1, 2)
    assert cmd.solve.contact_residual <= 1e-9 and np.all(np.isfinite(cmd.qdot))
    J_star, _ = robot.contact_jacobian(5, q=q)
    np.testing.assert_allclose(J_star[:3] @ cmd.qdot, state.velocity, atol=1e-9)


def test_no_reaction_switch_ignores_contacts():
    robot = wbc.load_robot("planar4")
    ctrl = make_controller(robot, react_to_contacts=False)
    task = np.array([0.3, 0.0])
    cmd = ctrl.step(Q0, np.zeros(4), contacts=[wbc.Contact(2, [-50.0, 0, 0])], task_velocity=task)
    assert cmd.contacts == ()
    np.testing.assert_allclose(robot.ee_jacobian(Q0) @ cmd.qdot, task, atol=1e-9)  # Eq. 47
