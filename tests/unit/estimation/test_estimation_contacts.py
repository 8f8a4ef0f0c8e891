"""Isolation and identification with a perfect model; false positives with a mismatched one."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.estimation import (
    ContactEstimator,
    EstimatorConfig,
    ModelMismatch,
    TorqueNoise,
    Touch,
    identify_contact,
    rehearse,
    sinusoid_reference,
)
from wbc.simulation.geometry import LinkGeometry

PANDA_Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
PLANAR_Q0 = np.array([0.3, 0.6, 0.5, 0.4])
#: A perfect model has no model error to stay above: small fixed thresholds, no ρ|τ̄| part.
PERFECT = EstimatorConfig(thresholds=(0.05,) * 7, torque_ratio=0.0)


@pytest.fixture(scope="module")
def robots():
    return {name: wbc.load_robot(name) for name in ("planar4", "panda")}


def run_estimator(robot, log, config=None, hand_noise=0.0, pass_hand=True, seed=0):
    if config is not None and config.thresholds is not None:
        config = EstimatorConfig(**{**config.__dict__, "thresholds": config.thresholds[: robot.nv]})
    est = ContactEstimator(robot, config)
    rng = np.random.default_rng(seed)
    out = []
    for k in range(len(log.t)):
        hand = None
        if pass_hand:
            hand = log.hand_force[k] + hand_noise * rng.standard_normal(3)
        out.append(est.update(log.q[k], log.qdot[k], log.tau_measured[k], ee_force=hand))
    return est, out


def slow_reference(robot, amplitude=0.05):
    q0 = PLANAR_Q0 if robot.kind == "planar" else PANDA_Q0
    return sinusoid_reference(q0, amplitude, 0.3)


def surface_touch(robot, link, s, angle, magnitude=30.0, onset=0.05):
    """A frictionless touch on link ``link``'s capsule at axial parameter ``s``.

    The point and the normal are computed at the start pose and fixed in the link frame.
    """
    q0 = slow_reference(robot)(0.0)[0]
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q0)
    geometry = LinkGeometry(robot)
    a, b = geometry.segments(data)[link - 1]
    radius = geometry.radii[link - 1]
    axis = b - a
    u = axis / np.linalg.norm(axis)
    if robot.kind == "planar":
        normal = np.array([-u[1], u[0], 0.0]) * np.sign(np.cos(angle))
    else:
        e1 = np.cross(u, [0.3, 0.5, 0.8])
        e1 /= np.linalg.norm(e1)
        normal = np.cos(angle) * e1 + np.sin(angle) * np.cross(u, e1)
    c = a + s * axis
    x = c + radius * normal  # outward normal at x; the force pushes inward
    placement = data.oMi[link]
    local = placement.actInv(x)
    force = -magnitude * normal
    local_force = placement.rotation.T @ force
    return Touch(link, local, local_force, onset=onset, rise=0.02, in_link_frame=True), x, force


def lever_touch(robot, link, magnitude=40.0):
    """A point fixed on link ``link`` 10 cm off its joint axis, pushed to turn that joint."""
    q0 = slow_reference(robot)(0.0)[0]
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q0)
    placement = data.oMi[link]
    z = placement.rotation[:, 2]
    side = np.cross(z, [0.3, 0.5, 0.8]) if robot.kind == "spatial" else np.array([1.0, 0, 0])
    side = side / np.linalg.norm(side) * 0.1
    x = placement.translation + (
        placement.rotation @ np.array([0.2, 0.0, 0.0]) if robot.kind == "planar" else side
    )
    tangent = np.cross(z, x - placement.translation)
    force = magnitude * tangent / np.linalg.norm(tangent)
    return Touch(link, placement.actInv(x), force, onset=0.05, rise=0.02)


@pytest.mark.parametrize("name", ["planar4", "panda"])
def test_isolation_picks_the_touched_link_on_every_link(robots, name):
    robot = robots[name]
    for link in range(1, robot.nv + 1):
        log = rehearse(
            robot, slow_reference(robot), 0.15, substeps=5, touches=[lever_touch(robot, link)]
        )
        _, estimates = run_estimator(robot, log, PERFECT)
        before = [e.detected for e, t in zip(estimates, log.t, strict=True) if t < 0.05]
        after = [e.link for e, t in zip(estimates, log.t, strict=True) if t > 0.1]
        assert not any(before), f"{name} link {link}: detected before the touch"
        assert set(after) == {link}, f"{name} link {link}: isolated {sorted(set(after))}"


#: (robot, link, s, angle): frictionless touches whose point the residual determines.
OBSERVABLE = [
    ("planar4", 3, 0.4, 0.0),
    ("planar4", 3, 0.8, np.pi),
    ("planar4", 4, 0.3, 0.0),
    ("planar4", 4, 0.7, np.pi),
    ("panda", 4, 0.5, 0.3),
    ("panda", 4, 0.2, 2.0),
    ("panda", 6, 0.5, 1.0),
    ("panda", 7, 0.3, 0.5),
    ("panda", 7, 0.7, 4.0),
]


@pytest.mark.parametrize("name, link, s, angle", OBSERVABLE)
def test_point_within_5_mm_without_noise(robots, name, link, s, angle):
    """The arm held (the touch deflects it, then it settles): the residual is τ_ext."""
    robot = robots[name]
    touch, x, force = surface_touch(robot, link, s, angle)
    log = rehearse(robot, slow_reference(robot, 0.0), 0.5, substeps=5, touches=[touch])
    _, estimates = run_estimator(robot, log, PERFECT)
    last = estimates[-1]
    assert last.link == link
    ident = last.identification
    assert ident.observable and ident.hypothesis == "cylinder"
    true_point = log.touch_points[-1]
    assert np.linalg.norm(ident.point - true_point) < 5e-3
    assert np.linalg.norm(ident.force - log.touch_forces[-1]) < 0.01 * np.linalg.norm(force)
    (contact,) = last.contacts
    assert contact.link == link and np.allclose(contact.point, ident.point)


def test_planar_clean_case_tip_of_link_2(robots):
    """A force at the origin of joint 3: r_3 = r_4 = 0 and F̂ = J_{[1:2]}^{-T} r_{[1:2]}."""
    robot = robots["planar4"]
    force = np.array([-18.0, 11.0, 0.0])
    touch = Touch(2, np.array([0.4, 0.0, 0.0]), force, onset=0.02, rise=0.02)
    log = rehearse(robot, slow_reference(robot, 0.0), 0.5, substeps=5, touches=[touch])
    est, estimates = run_estimator(robot, log, PERFECT)
    r = estimates[-1].residual
    assert np.all(np.abs(r[2:]) < 1e-3 * np.abs(r[:2]).max())
    q = log.q[-1]
    J, _ = robot.contact_jacobian(2, q=q)  # the equivalent point: origin of joint 3
    expected = np.linalg.solve(J[:, :2].T, r[:2])
    ident = estimates[-1].identification
    assert ident.link == 2 and ident.hypothesis == "equivalent_point"
    assert np.allclose(ident.force[:2], expected, rtol=1e-9, atol=1e-9)
    assert np.linalg.norm(ident.force - force) < 0.02 * np.linalg.norm(force)
    tip = robot.equivalent_point(2, q)
    radius = est.geometry.radii[1]
    assert (
        np.linalg.norm(ident.point - (tip - radius * ident.force / np.linalg.norm(ident.force)))
        < 1e-9
    )


@settings(max_examples=40, derandomize=True, deadline=None)
@given(
    q=st.lists(st.floats(-2.5, 2.5), min_size=4, max_size=4),
    link=st.sampled_from([3, 4]),
    s=st.floats(0.05, 0.95),
    side=st.sampled_from([-1.0, 1.0]),
    magnitude=st.floats(5.0, 80.0),
)
def test_identification_is_exact_for_a_frictionless_planar_touch(q, link, s, side, magnitude):
    """Exact torques ``J_c(x)ᵀ F`` on links 3–4 of planar4: point and force recovered."""
    robot = wbc.load_robot("planar4")
    q = np.array(q)
    if min(abs(np.sin(q[1])), abs(np.sin(q[2])), abs(np.sin(q[3]))) < 0.15:
        return  # near a straight arm the residual directions degenerate
    robot.update(q)
    geometry = LinkGeometry(robot)
    a, b = geometry.segments(robot.data)[link - 1]
    u = (b - a) / np.linalg.norm(b - a)
    normal = side * np.array([-u[1], u[0], 0.0])
    x = a + s * (b - a) + 0.04 * normal
    force = -magnitude * normal
    tau = robot.point_jacobian(link, x)[:2].T @ force[:2]
    J6 = pin.getJointJacobian(robot.model, robot.data, link, pin.LOCAL_WORLD_ALIGNED)
    ident = identify_contact(
        J6,
        robot.data.oMi[link].translation,
        robot.upstream_joints(link),
        tau,
        (a, b),
        0.04,
        True,
        link,
    )
    assert ident.hypothesis == "cylinder"
    assert np.linalg.norm(ident.point - x) < 1e-5
    assert np.linalg.norm(ident.force - force) < 1e-5 * magnitude


def test_unobservable_links_say_so(robots):
    """Mid-link touches on planar links 1–2 fall back to the equivalent point, flagged."""
    robot = robots["planar4"]
    touch, _, _ = surface_touch(robot, 2, 0.5, 0.0)
    log = rehearse(robot, slow_reference(robot), 0.12, substeps=5, touches=[touch])
    _, estimates = run_estimator(robot, log, PERFECT)
    ident = estimates[-1].identification
    assert ident.link == 2 and not ident.observable
    assert ident.hypothesis == "equivalent_point"


# ------------------------------------------------------------------ mismatch and noise
def free_motion(robot):
    """Free motions unlike the calibration's: other frequencies, phases and amplitudes."""
    if robot.kind == "planar":
        return sinusoid_reference(PLANAR_Q0 + 1.0, 0.45, [0.7, 0.9, 1.1, 1.1], [0.5, 1.0, 0, 2])
    return sinusoid_reference(PANDA_Q0, 0.3, [0.45, 0.55, 0.8, 0.7, 1.0, 0.9, 1.2], 0.7)


def hand(t):
    """The cooperative hand at the EE: a push that swings around (N)."""
    return np.array([15.0 * np.sin(2.0 * t), 10.0 * np.cos(3.0 * t), 5.0 * np.sin(t)])


MISMATCHES = [
    ModelMismatch(1.05, 0.2, 0.3),
    ModelMismatch(0.95, 0.2, 0.3),
    ModelMismatch(1.10, 0.2, 0.3),
    ModelMismatch(0.90, 0.2, 0.3),
    ModelMismatch((1.1, 0.9, 1.1, 0.9, 1.1, 0.9, 1.1), 0.2, 0.3),
    ModelMismatch((0.9, 1.1, 0.9, 1.1, 0.9, 1.1, 0.9), 0.0, 0.0),
]


@pytest.mark.parametrize("name", ["planar4", "panda"])
@pytest.mark.parametrize("with_hand", [False, True])
def test_no_false_detection_with_mass_and_friction_errors(robots, name, with_hand):
    robot = robots[name]
    for i, mismatch in enumerate(MISMATCHES):
        scale = mismatch.mass_scale
        if not np.isscalar(scale):
            mismatch = ModelMismatch(scale[: robot.nv], mismatch.viscous, mismatch.coulomb)
        log = rehearse(
            robot,
            free_motion(robot),
            1.0,
            substeps=5,
            mismatch=mismatch,
            noise=TorqueNoise(seed=i),
            hand=hand if with_hand else None,
        )
        est, estimates = run_estimator(robot, log, hand_noise=0.2, seed=i)
        detections = sum(e.detected for e in estimates)
        margin = np.max([np.abs(e.residual) / est.thresholds for e in estimates[-10:]])
        assert detections == 0, f"{name} {mismatch}: {detections} false detections"
        assert margin < 1.0


def test_the_hand_is_a_contact_when_the_estimator_is_not_told(robots):
    robot = robots["panda"]
    log = rehearse(robot, free_motion(robot), 0.6, substeps=5, hand=hand)
    _, estimates = run_estimator(robot, log, pass_hand=False)
    # The TCP lies on joint 7's axis, so the hand shows on joints 1-6 only.
    assert any(e.detected for e in estimates)


def test_known_friction_within_10_percent(robots):
    """The estimator compensates a nominal friction; the true one is 10 % off."""
    robot = robots["planar4"]
    config = EstimatorConfig(viscous=3.0, coulomb=2.0)
    for factor in (0.9, 1.1):
        mismatch = ModelMismatch(1.05, 3.0 * factor, 2.0 * factor)
        log = rehearse(
            robot, free_motion(robot), 1.0, substeps=5, mismatch=mismatch, noise=TorqueNoise(seed=3)
        )
        _, estimates = run_estimator(robot, log, config)
        assert not any(e.detected for e in estimates)
    # Uncompensated, that much friction is a (false) contact: the test can fail.
    _, estimates = run_estimator(robot, log)
    assert any(e.detected for e in estimates)


@pytest.mark.parametrize("name, link", [("planar4", 2), ("planar4", 4), ("panda", 4), ("panda", 7)])
def test_detection_with_mismatch_and_noise_is_fast_and_on_the_right_link(robots, name, link):
    robot = robots[name]
    touch = lever_touch(robot, link, magnitude=60.0)
    touch = Touch(
        touch.link,
        touch.local_point,
        touch.force,
        onset=0.3,
        rise=0.005,
        in_link_frame=touch.in_link_frame,
    )
    log = rehearse(
        robot,
        free_motion(robot),
        0.45,
        substeps=5,
        mismatch=ModelMismatch(1.1, 0.2, 0.3),
        noise=TorqueNoise(seed=7),
        touches=[touch],
    )
    _, estimates = run_estimator(robot, log)
    detected_at = [t for e, t in zip(estimates, log.t, strict=True) if e.detected]
    assert detected_at and detected_at[0] >= 0.3
    assert detected_at[0] - 0.3 <= 0.010
    assert estimates[-1].link == link


def test_estimator_refuses_what_it_cannot_do(robots):
    with pytest.raises(ValueError, match="serial chain"):
        ContactEstimator(wbc.load_robot("talos"))
    with pytest.raises(ValueError, match="calibrated detection thresholds"):
        ContactEstimator(wbc.load_robot("ur5"))
    est = ContactEstimator(robots["planar4"])
    with pytest.raises(ValueError, match="ee_force"):
        est.update(PLANAR_Q0, np.zeros(4), np.zeros(4), ee_force=[0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="NaN"):
        est.update(PLANAR_Q0, np.zeros(4), np.array([0.0, np.inf, 0.0, 0.0]))
    assert est.update(PLANAR_Q0, np.zeros(4), np.zeros(4)).contacts == []
