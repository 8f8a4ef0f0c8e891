"""Contact zones: near a touch every other link is slowed, relative to the contact."""

import numpy as np
import pytest
from contact_loops import RELEASE_Q0 as Q0
from contact_loops import released_contact
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.controller.config import ContactReleaseConfig, ContactSafetyConfig, ControllerConfig
from wbc.controller.contact_zone import Zone, clip_to_ball, zone_rows, zone_scale

TASK = np.array([1.5, -1.0])

coordinate = st.floats(-1.0, 1.0, allow_nan=False)
point = st.tuples(coordinate, coordinate, coordinate).map(np.array)


def test_a_segment_through_a_ball_keeps_its_chord():
    a, b = np.array([-1.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])
    lo, hi = clip_to_ball(a, b, np.zeros(3), 0.5)
    np.testing.assert_allclose(lo, [-0.5, 0.0, 0.0])
    np.testing.assert_allclose(hi, [0.5, 0.0, 0.0])
    assert clip_to_ball(a, b, np.array([0.0, 1.0, 0.0]), 0.5) is None
    lo, hi = clip_to_ball(a, b, np.array([1.0, 0.0, 0.0]), 0.5)  # one end inside
    np.testing.assert_allclose([lo[0], hi[0]], [0.5, 1.0])


@settings(max_examples=60, derandomize=True, deadline=None)
@given(point, point, point, st.floats(0.05, 1.0))
def test_the_clipped_part_is_exactly_the_segment_inside_the_ball(a, b, centre, radius):
    part = clip_to_ball(a, b, centre, radius)
    ts = np.linspace(0.0, 1.0, 201)
    inside = [np.linalg.norm(a + t * (b - a) - centre) <= radius - 1e-9 for t in ts]
    if part is None:
        assert not any(inside)
        return
    lo, hi = part
    assert np.linalg.norm(lo - centre) <= radius + 1e-9
    assert np.linalg.norm(hi - centre) <= radius + 1e-9
    d = b - a
    span = float(d @ d)
    if span == 0.0:  # a point: it is the part
        return
    t_lo, t_hi = float((lo - a) @ d) / span, float((hi - a) @ d) / span
    for t, flag in zip(ts, inside, strict=True):
        if flag:  # every sample inside the ball lies in the clipped part
            assert t_lo - 1e-9 <= t <= t_hi + 1e-9


@settings(max_examples=40, derandomize=True, deadline=None)
@given(
    st.lists(st.floats(-2.0, 2.0), min_size=4, max_size=4),
    st.lists(st.floats(-3.0, 3.0), min_size=4, max_size=4),
)
def test_the_rows_hold_every_point_of_the_part_inside_the_zone(planar4, q, task_part):
    """Rows met at the clipped ends mean every point in between is within the box (affine)."""
    q, task_part = np.array(q), np.array(task_part)
    planar4.update(q)
    link = 3
    a = planar4.data.oMi[link].translation.copy()
    b = planar4.equivalent_point(link)
    centre, radius, bound = 0.5 * (a + b), 0.1, 0.2
    rows = zone_rows(planar4, {link: (a, b)}, [Zone(centre)], radius, slice(0, 2), [])
    assert rows  # the segment's midpoint is the centre: part of it is inside
    met = float(np.max(np.abs(np.array(rows) @ task_part))) <= bound
    lo, hi = clip_to_ball(a, b, centre, radius)
    for s in np.linspace(0.0, 1.0, 11):
        v = planar4.point_jacobian(link, lo + s * (hi - lo))[:2] @ task_part
        if met:
            assert np.all(np.abs(v) <= bound + 1e-9)
    ends = [planar4.point_jacobian(link, x)[:2] @ task_part for x in (lo, hi)]
    assert met == all(bool(np.all(np.abs(v) <= bound)) for v in ends)


def test_the_zone_scale_is_the_bound_over_the_fastest_task_part():
    rows = np.array([[1.0, 0.0], [0.0, 1.0]])
    reaction, full = np.array([5.0, 0.0]), np.array([5.5, -1.0])  # task part (0.5, -1)
    assert zone_scale(rows, 0.25, reaction, full) == pytest.approx(0.25)
    assert zone_scale(rows, 2.0, reaction, full) == 1.0  # slow enough: untouched
    assert zone_scale(np.zeros((0, 2)), 0.25, reaction, full) == 1.0


def _held_quietly(planar, method: str = "kkt", zone: float = 0.15):
    """A controller whose contact on link 2 has gone quiet (force 0) but is still held."""
    cfg = ControllerConfig(
        method=method,
        contact_release=ContactReleaseConfig(hold_time=1.0),
        contact_safety=ContactSafetyConfig(memory_distance=zone),
    )
    ctrl = wbc.UnifiedController(planar, cfg)
    planar.update(Q0)
    point = planar.equivalent_point(2) + np.array([-0.02, 0.0, 0.0])
    ctrl.step(Q0, np.zeros(4), contacts=[wbc.Contact(2, [0.0, 5.0, 0.0], point)])
    return ctrl, point


def test_a_loud_contact_has_no_zone_a_quiet_one_has_and_the_solve_never_sees_it(planar4):
    from wbc.controller.contact_set import ContactSet
    from wbc.controller.parameters import AxisParameters

    cfg = ControllerConfig()
    params = AxisParameters.build(planar4, cfg)
    axes = np.array(params.contact_axes)
    robot = planar4
    contact_set = ContactSet(
        robot, cfg, params.contact_mass, params.contact_damping, slice(0, 2), axes
    )
    robot.update(Q0)
    point = robot.equivalent_point(2) + np.array([-0.02, 0.0, 0.0])
    touch = wbc.Contact(2, [0.0, 5.0, 0.0], point)
    loud = contact_set.update({2: touch}, np.zeros(4), None)
    assert loud.states and loud.zone_rows.shape[0] == 0  # pressing: no zone yet
    quiet = contact_set.update({}, np.zeros(4), None)
    assert quiet.states and quiet.zone_rows.shape[0] > 0
    # The zone's rows go to the task governor only: the solve gets just the contact's own
    # non-penetration rows (unsensed this tick: both ends of link 2's segment).
    assert quiet.normal_rows.shape[0] == 2
    assert quiet.zone_rows.shape[0] >= 4  # 2 axes at ≥ 2 points


@pytest.mark.parametrize("method", ["kkt", "paper", "osqp", "proxsuite"])
def test_a_quiet_contact_keeps_the_task_from_folding_the_next_link_onto_it(planar4, method):
    """Held at link 2, the task would swing link 3 about the contact; in the zone the task's
    part of the command moves no point of link 3 faster than memory_speed/√k per axis."""
    ctrl, point = _held_quietly(planar4, method)
    alone, _ = _held_quietly(planar4, method)  # the same controller, reaction only
    free, _ = _held_quietly(planar4, method, zone=1e-9)  # the same without a zone
    cmd = ctrl.step(Q0, np.zeros(4), task_velocity=TASK)
    reaction = alone.step(Q0, np.zeros(4), task_velocity=np.zeros(2)).qdot
    free_cmd = free.step(Q0, np.zeros(4), task_velocity=TASK)
    unlimited = free_cmd.qdot
    assert cmd.contacts, "still held"
    planar4.update(Q0)
    radius = ctrl.config.contact_safety.memory_distance
    bound = ctrl.config.contact_safety.memory_speed / np.sqrt(2)
    a, b = planar4.data.oMi[3].translation.copy(), planar4.equivalent_point(3)
    lo, hi = clip_to_ball(a, b, point, radius)
    speeds = []
    for s in np.linspace(0.0, 1.0, 6):
        S = planar4.point_jacobian(3, lo + s * (hi - lo))[:2]
        assert np.all(np.abs(S @ (cmd.qdot - reaction)) <= bound + 1e-9)
        speeds.append(float(np.max(np.abs(S @ (unlimited - reaction)))))
    assert max(speeds) > 2.0 * bound  # without the zone the task would fold it much faster
    # Slowed, not stopped, and the contact's reaction is untouched.
    assert 0.0 < float(cmd.ee_velocity @ TASK) < float(TASK @ TASK)
    # The command reports the zone's task scale: the EE task it kept, as a fraction.
    assert 0.0 < cmd.governor_scale < 1.0
    np.testing.assert_allclose(cmd.ee_velocity, cmd.governor_scale * TASK, atol=1e-12)
    assert free_cmd.governor_scale == 1.0
    S2 = planar4.point_jacobian(2, point)[:2]
    np.testing.assert_allclose(S2 @ cmd.qdot, cmd.contacts[0].velocity, atol=1e-6)


def test_after_the_release_the_zone_stays_where_the_touch_was(planar4):
    cfg = ControllerConfig(contact_release=ContactReleaseConfig(hold_time=0.0))
    ctrl, point = released_contact(planar4, cfg, behind=0.02)
    cmd = ctrl.step(Q0, np.zeros(4), task_velocity=TASK)
    planar4.update(Q0)
    bound = cfg.contact_safety.memory_speed / np.sqrt(2)
    a, b = planar4.data.oMi[3].translation.copy(), planar4.equivalent_point(3)
    lo, hi = clip_to_ball(a, b, point, cfg.contact_safety.memory_distance)
    for x in (lo, hi):
        assert np.all(np.abs(planar4.point_jacobian(3, x)[:2] @ cmd.qdot) <= bound + 1e-9)
