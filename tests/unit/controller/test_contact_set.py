"""The contact set's rules, tick by tick: merging, onset seed, memory, sensor faults, windup."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.controller.config import ContactReleaseConfig, ContactSafetyConfig, ControllerConfig
from wbc.controller.contact_merge import Report, merge_reports, segment_distance

Q0 = np.array([0.3, 0.6, 0.5, 0.4])
PARENTS = (0, 0, 1, 2, 3)  # planar4: joint i's parent is i − 1


# ---------------------------------------------------------------------------- geometry
coords = st.floats(-1.0, 1.0, allow_nan=False)
vec = st.tuples(coords, coords, coords).map(np.array)


@settings(derandomize=True, max_examples=60, deadline=None)
@given(vec, vec, vec, vec)
def test_segment_distance_is_the_least_distance(a1, b1, a2, b2):
    s = np.linspace(0.0, 1.0, 201)
    p = a1 + s[:, None] * (b1 - a1)
    q = a2 + s[:, None] * (b2 - a2)
    brute = np.min(np.linalg.norm(p[:, None] - q[None], axis=2))
    d = segment_distance(a1, b1, a2, b2)
    assert d <= brute + 1e-12
    assert d >= brute - 0.02 * (np.linalg.norm(b1 - a1) + np.linalg.norm(b2 - a2)) - 1e-12


# ---------------------------------------------------------------------------- merging
SEG = {
    2: (np.zeros(3), np.array([0.4, 0.0, 0.0])),
    3: (np.array([0.4, 0.0, 0.0]), np.array([0.8, 0.0, 0.0])),
}


def test_one_touch_on_two_neighbours_is_one_contact():
    f2, f3 = np.array([0.0, 3.0, 0.0]), np.array([0.0, 1.0, 0.0])
    p2, p3 = np.array([0.39, -0.04, 0.0]), np.array([0.41, -0.04, 0.0])
    (touch,) = merge_reports([Report(2, f2, p2), Report(3, f3, p3)], SEG, PARENTS, 0.08)
    assert touch.links == (2, 3) and touch.link == 2  # the larger force holds the point
    np.testing.assert_allclose(touch.force, f2 + f3)
    np.testing.assert_allclose(touch.point, (3 * p2 + 1 * p3) / 4)
    assert {link for link, _ in touch.reported} == {2, 3}


@pytest.mark.parametrize("why", ["opposed", "far", "not neighbours"])
def test_two_bodies_stay_two_contacts(why):
    f = np.array([0.0, 3.0, 0.0])
    p2, p3 = np.array([0.39, -0.04, 0.0]), np.array([0.41, -0.04, 0.0])
    link3, f3 = 3, f
    if why == "opposed":
        f3 = -f  # a pinch: two bodies press from both sides
    elif why == "far":
        p3 = np.array([0.7, -0.04, 0.0])
    else:
        link3 = 4
    segments = SEG | {4: SEG[3]}
    touches = merge_reports([Report(2, f, p2), Report(link3, f3, p3)], segments, PARENTS, 0.08)
    assert len(touches) == 2


def test_pointless_neighbours_merge_at_their_shared_joint():
    f = np.array([0.0, 2.0, 0.0])
    (touch,) = merge_reports([Report(2, f, None), Report(3, f, None)], SEG, PARENTS, 0.08)
    assert touch.point is None and touch.link == 2 and touch.links == (2, 3)


def test_controller_reports_one_merged_contact(planar4):
    ctrl = wbc.UnifiedController(planar4)
    planar4.update(Q0)
    joint3 = planar4.equivalent_point(2)
    contacts = [
        wbc.Contact(2, [0.0, 4.0, 0.0], joint3 + [0.0, -0.01, 0.0]),
        wbc.Contact(3, [0.0, 3.0, 0.0], joint3 + [0.01, -0.01, 0.0]),
    ]
    cmd = ctrl.step(Q0, np.zeros(4), contacts=contacts)
    (state,) = cmd.contacts
    assert state.links == (2, 3)
    np.testing.assert_allclose(state.force, [0.0, 7.0])


# ---------------------------------------------------------------------------- onset seed
def _moving(planar4, glitch: np.ndarray | None):
    """Ten ticks of a task, then a contact on link 2 whose onset sample may be glitched."""
    ctrl = wbc.UnifiedController(planar4)
    task = np.array([0.3, -0.2])
    q = Q0.copy()
    cmd = None
    for _ in range(10):
        cmd = ctrl.step(q, np.zeros(4) if cmd is None else cmd.qdot, task_velocity=task)
        q = q + 1e-3 * cmd.qdot
    last = cmd.qdot
    planar4.update(q)
    J = planar4.contact_jacobian(2, q=q)[0][:2]
    normal = -J @ last / np.linalg.norm(J @ last)  # the force opposes the motion: head-on
    measured = last + (0.0 if glitch is None else glitch)
    onset = ctrl.step(
        q, measured, contacts=[wbc.Contact(2, np.append(5.0 * normal, 0.0))], task_velocity=task
    )
    return onset.contacts[0], normal, J @ last


@pytest.mark.parametrize("glitch", [10.0, -10.0])
def test_a_glitched_qdot_sample_cannot_seed_an_inward_onset(planar4, glitch):
    """One 10 rad/s sample at onset: the start is never more inward than the command's."""
    clean, n, v_cmd = _moving(planar4, None)
    glitched, _, _ = _moving(planar4, np.array([0.0, glitch, 0.0, 0.0]))
    planar4.update(Q0)
    assert n @ v_cmd < -0.05  # the point was heading into the obstacle
    assert n @ glitched.velocity >= n @ clean.velocity - 1e-12
    # The raw sample would have started it this far inward (the glitch's normal part).
    J = planar4.contact_jacobian(2, q=Q0)[0][:2]
    raw = n @ (v_cmd + J @ np.array([0.0, glitch, 0.0, 0.0]))
    if raw < n @ v_cmd:
        assert n @ glitched.velocity - n @ clean.velocity == pytest.approx(0.0, abs=1e-12)


# ---------------------------------------------------------------------------- memory
def test_release_leaves_a_memory_that_expires(planar4):
    safety = ContactSafetyConfig(memory_time=0.1)
    ctrl = wbc.UnifiedController(planar4, ControllerConfig(contact_safety=safety))
    force = [wbc.Contact(2, [0.0, 5.0, 0.0])]
    ctrl.step(Q0, np.zeros(4), contacts=force)
    remembered = []
    for _ in range(400):
        remembered.append(ctrl.step(Q0, np.zeros(4)).remembered_points)
    assert not ctrl.active_contacts
    first = next(k for k, r in enumerate(remembered) if r > 0)
    assert remembered[first] == 2  # both ends of link 2's segment (no point was given)
    assert remembered[-1] == 0  # forgotten after memory_time
    assert sum(r > 0 for r in remembered) == pytest.approx(100, abs=2)


def test_memory_rows_limit_speed_in_every_direction(planar4):
    from wbc.controller.contact_set import ContactSet
    from wbc.controller.parameters import AxisParameters

    cfg = ControllerConfig(contact_release=ContactReleaseConfig(hold_time=0.0))
    params = AxisParameters.build(planar4, cfg)
    axes = np.array(params.contact_axes)
    cs = ContactSet(planar4, cfg, params.contact_mass, params.contact_damping, slice(0, 2), axes)
    planar4.update(Q0)
    point = planar4.equivalent_point(2) + np.array([-0.05, 0.0, 0.0])
    cs.update({2: wbc.Contact(2, [0.0, 5.0, 0.0], point)}, np.zeros(4), np.zeros(4))
    for _ in range(50):
        tick = cs.update({}, np.zeros(4), np.zeros(4))
    assert tick.remembered == 1 and not tick.states
    S = planar4.point_jacobian(2, point)[:2]
    bound = cfg.contact_safety.memory_speed / np.sqrt(2)
    np.testing.assert_allclose(tick.normal_rows, np.vstack([S[0], -S[0], S[1], -S[1]]))
    np.testing.assert_allclose(tick.normal_lower, -bound)


# ---------------------------------------------------------------------------- sensor faults
def test_an_implausible_ee_force_is_a_reported_fault_and_moves_nothing(planar4):
    ctrl = wbc.UnifiedController(planar4)
    cmd = ctrl.step(Q0, np.zeros(4), ee_force=np.array([1e12, 0.0]))
    assert cmd.sensor_faults == ("ee_force",)
    assert cmd.ee_held
    np.testing.assert_array_equal(cmd.qdot, np.zeros(4))
    assert np.all(ctrl.ee_velocity_state == 0.0)
    later = ctrl.step(Q0, np.zeros(4), ee_force=np.array([5.0, 0.0]))
    assert later.sensor_faults == () and not later.ee_held


def test_an_implausible_ee_force_holds_a_moving_ee_and_teaches_the_estimate_nothing(planar4):
    """The EE moves under a 10 N push; one sample beyond ``force_limit`` stops its motion
    that tick (ṗ_o = 0, state at rest, ``ee_held``), and the stiffness estimate and the
    force-rate filter skip the sample (its force is unknown)."""
    ctrl = wbc.UnifiedController(planar4)
    q, qdot = Q0.copy(), np.zeros(4)
    for _ in range(50):
        cmd = ctrl.step(q, qdot, ee_force=np.array([10.0, 0.0]))
        q, qdot = q + 1e-3 * cmd.qdot, cmd.qdot
    assert cmd.ee_velocity[0] > 0.05 and not cmd.ee_held
    held = ctrl.step(q, qdot, ee_force=np.array([-1e5, 0.0]))
    assert held.ee_held and held.sensor_faults == ("ee_force",)
    np.testing.assert_array_equal(held.ee_velocity, np.zeros(2))
    np.testing.assert_array_equal(held.qdot, np.zeros(4))
    np.testing.assert_array_equal(held.human_stiffness, cmd.human_stiffness)
    assert np.all(ctrl.ee_velocity_state == 0.0)


def test_an_implausible_contact_force_is_a_fault_that_slows_its_link(planar4):
    ctrl = wbc.UnifiedController(planar4)
    cmd = ctrl.step(
        Q0,
        np.zeros(4),
        contacts=[wbc.Contact(3, [0.0, 1e9, 0.0])],
        task_velocity=np.array([0.5, 0.0]),
    )
    assert cmd.sensor_faults == ("contact force on link 3",)
    assert not cmd.contacts  # the sample is not used as a force ...
    assert cmd.remembered_points == 2  # ... but link 3's segment is held slow


# ---------------------------------------------------------------------------- windup
def test_ee_state_cannot_wind_up_while_a_contact_holds_the_arm(planar4):
    """A hand pushes the EE along x while a contact on the last link pushes it back.

    Unchecked, the EE state would settle at ``f/C`` (20 N over ~30 N·s/m: 0.67 m/s) that the
    arm never executes, and lunge there on release; here it can't move away from what the
    arm executes.
    """
    ctrl = wbc.UnifiedController(planar4)
    planar4.update(Q0)
    J = planar4.ee_jacobian(Q0)
    states, executed = [], []
    for _ in range(2000):
        cmd = ctrl.step(
            Q0,
            np.zeros(4),
            ee_force=np.array([20.0, 0.0]),
            contacts=[wbc.Contact(4, [-30.0, 0.0, 0.0])],
        )
        states.append(ctrl.ee_velocity_state[0])
        executed.append((J @ cmd.qdot)[0])
    assert cmd.ee_state_limited
    assert max(executed) <= 0.0  # the contact moves the EE back, against the hand
    assert max(states) <= 20.0 * 1e-3 / 5.0 + 1e-12  # at most the first tick's push
