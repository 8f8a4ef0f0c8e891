"""The drift test: residual minus its slow baseline (wbc.estimation.drift)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.estimation.drift import ResidualBaseline, baseline_deviation
from wbc.estimation.estimator import ContactEstimator, EstimatorConfig
from wbc.estimation.isolation import ContactDetector


def test_a_constant_bias_is_absorbed_and_a_fast_step_is_not():
    baseline = ResidualBaseline(0.05, 1e-3)
    tau = np.zeros(2)
    for _ in range(1000):  # 1 s of a −2.5 N·m model-error bias on joint 1
        d, _ = baseline.deviation(np.array([-2.5, 0.0]), tau, frozen=False)
    assert np.abs(d).max() < 1e-6
    # A contact torque rising by 5 N·m in 8 ms: the deviation keeps all but ~8 % of it.
    for k in range(1, 9):
        d, _ = baseline.deviation(np.array([-2.5 + 5.0 * k / 8, 0.0]), tau, frozen=False)
    assert 0.9 * 5.0 < d[0] <= 5.0


@settings(derandomize=True, max_examples=30, deadline=None)
@given(st.floats(-10.0, 10.0), st.integers(1, 200))
def test_a_frozen_baseline_keeps_the_deviation_of_a_held_contact(step, ticks):
    baseline = ResidualBaseline(0.05, 1e-3)
    baseline.deviation(np.zeros(1), np.zeros(1), frozen=False)
    for _ in range(ticks):
        d, _ = baseline.deviation(np.array([step]), np.zeros(1), frozen=True)
    assert d[0] == pytest.approx(step, abs=1e-12)


def test_whole_history_matches_the_sample_by_sample_filter():
    rng = np.random.default_rng(0)
    r, tau = rng.standard_normal((50, 3)), rng.standard_normal((50, 3))
    d, dtau = baseline_deviation(r, tau, 0.02, 1e-3)
    one = ResidualBaseline(0.02, 1e-3)
    for k in range(50):
        dk, tk = one.deviation(r[k], tau[k], False)
        assert np.array_equal(dk, d[k]) and np.array_equal(tk, dtau[k])


def test_time_constant_must_exceed_the_period():
    with pytest.raises(ValueError, match="exceed the period"):
        ResidualBaseline(1e-3, 1e-3)
    with pytest.raises(ValueError, match="exceed the period"):
        ResidualBaseline(float("nan"), 1e-3)


def test_detector_fires_on_either_test_and_the_drift_test_has_no_hysteresis():
    detector = ContactDetector(np.array([5.0, 5.0]), release_ratio=0.5)
    drift_eps = np.array([1.5, 1.5])
    # Absolute test quiet, drift test above on joint 2: detected, link 2.
    assert detector.update(np.array([0.0, 2.0]), None, (np.array([0.0, 2.0]), drift_eps)) == 2
    # Drift deviation back under its full threshold, absolute under half its own: released.
    assert detector.update(np.array([0.0, 2.0]), None, (np.array([0.0, 1.4]), drift_eps)) == 0
    # Absolute test above on joint 1: detected there, then held down to half its threshold.
    assert detector.update(np.array([6.0, 0.0]), None, (np.zeros(2), drift_eps)) == 1
    assert detector.update(np.array([3.0, 0.0]), None, (np.zeros(2), drift_eps)) == 1


def test_the_baseline_restarts_when_a_detection_ends():
    """A light touch the absolute test misses rests on a still planar4 (the baseline absorbs
    it), a strike comes on top (detected, the baseline frozen), then both are gone. The
    baseline frozen at the strike's onset still holds the light touch; kept, it would read
    the release, and any motion after it, as a contact until it caught up. It restarts from
    the residual of the tick the detection ends."""
    robot = wbc.load_robot("planar4")
    estimator = ContactEstimator(robot, EstimatorConfig(mass_error=0.05))
    q, still = np.array([0.3, 0.6, 0.5, 0.4]), np.zeros(4)

    def feed(tau_ext, ticks):  # a still arm: the drives hold what the contact pushes
        return [estimator.update(q, still, -np.asarray(tau_ext, float)) for _ in range(ticks)]

    feed([0.0, 0.0, 0.0, 1.0], 300)  # the light touch, under the thresholds
    assert not estimator.last.detected
    assert estimator.baseline.residual[3] == pytest.approx(1.0, abs=0.01)
    assert feed([0.0, 0.0, 0.0, 8.0], 30)[-1].detected  # the strike
    for _ in range(50):  # released: until the detection ends
        if not feed(np.zeros(4), 1)[0].detected:
            break
    assert not estimator.last.detected
    # The tick the detection ended, the baseline restarted from its residual: no deviation
    # (the baseline frozen at the strike's onset would still read the light touch, −1 N·m).
    d, _ = estimator.baseline.deviation(estimator.last.residual, np.zeros(4), frozen=True)
    assert np.abs(d).max() < 1e-12
    assert not any(e.detected for e in feed(np.zeros(4), 200))


def _free_run_at_constant_torque(estimator: ContactEstimator, ticks: int) -> list[bool]:
    """planar4 (no gravity, frictionless) under a constant drive torque that reverses joint
    1 from −4 rad/s at 200 rad/s² (the Panda's saturated joint 3 after the reaction-1 strike,
    log of `collision --robot panda --sensing observer`, reversed −3 → +3 rad/s in 40 ms at
    87 N·m). Returns ``detected`` per tick."""
    model = pin.Model(estimator.robot.model)
    model.gravity.linear[:] = 0.0
    data = model.createData()
    q, qdot = np.array([0.3, 0.6, 0.5, 0.4]), np.array([-4.0, 0.0, 0.0, 0.0])
    tau = pin.crba(model, data, q) @ np.array([200.0, 0.0, 0.0, 0.0])
    estimator.observe(q, qdot)
    detected = []
    for _ in range(ticks):
        for _ in range(10):  # 0.1 ms semi-implicit Euler sub-steps
            qdot = qdot + 1e-4 * pin.aba(model, data, q, qdot, tau)
            q = pin.integrate(model, q, 1e-4 * qdot)
        estimator.hold(tau)
        detected.append(estimator.observe(q, qdot).detected)
    return detected


@pytest.mark.parametrize("friction_error", [True, False])
def test_the_drift_test_allows_for_the_friction_error_of_a_reversing_joint(friction_error):
    """The estimator compensates a friction (0.2 N·m·s/rad, 0.3 N·m) the arm lacks, so the
    residual carries ``f_v q̇ + f_c tanh(q̇/v_s)``; at a constant torque the ``ρ |Δτ̄|`` term is
    zero while joint 1 reverses and that error moves 1.5 N·m in 40 ms. The drift thresholds
    follow the friction error's change, ``|φ − φ_b|``: no detection. Without that term
    (``friction_error_* = 0``) the reversal is read as a contact."""
    f_v, f_c = (0.2, 0.3) if friction_error else (0.0, 0.0)
    config = EstimatorConfig(
        mass_error=0.0,  # masses exact: ρ = 0, only the friction is wrong
        thresholds=(5.0,) * 4,
        drift_thresholds=(1.0,) * 4,
        viscous=0.2,
        coulomb=0.3,
        friction_error_viscous=f_v,
        friction_error_coulomb=f_c,
    )
    detected = _free_run_at_constant_torque(ContactEstimator(wbc.load_robot("planar4"), config), 60)
    if friction_error:
        assert not any(detected)
    else:
        assert any(detected)


@pytest.mark.parametrize("allowance", [True, False])
def test_a_contact_still_fading_when_its_detection_ends_is_no_new_contact(allowance):
    """A still planar4, perfect model: r = τ_ext. A strike on joint 4 is detected (the
    baseline frozen at 0); while it is held the rest of the residual drifts by −0.6 N·m (the
    model error moving, as in the Panda's MuJoCo no-reaction log: frozen −2.16, end −0.90,
    after the release −2.75 N·m on joint 2). The strike fades to 1.5 N·m: r = 0.9, under the
    drift (1.0) and release (2.5) thresholds, so the detection ends with 1.5 N·m still on the
    arm and the baseline restarts at 0.9. The remaining 1.5 N·m then fades in 5 ms: against
    the restarted baseline a −1.5 N·m deviation, read as a new contact without the release
    allowance; with it, the way back to the frozen level (−0.9) is no deviation."""
    robot = wbc.load_robot("planar4")
    config = EstimatorConfig(mass_error=0.0, thresholds=(5.0,) * 4, drift_thresholds=(1.0,) * 4)
    estimator = ContactEstimator(robot, config)
    q, still = np.array([0.3, 0.6, 0.5, 0.4]), np.zeros(4)
    if not allowance:
        restart = estimator.baseline.restart

        def without_allowance(*args, **kwargs):
            restart(*args, **kwargs)
            estimator.baseline.release = None

        estimator.baseline.restart = without_allowance

    def feed(joint4):  # a still arm: the drives hold what the contact pushes
        return estimator.update(q, still, -np.array([0.0, 0.0, 0.0, joint4])).detected

    assert not any(feed(0.0) for _ in range(100))
    strike = [feed(6.0) for _ in range(30)]
    assert all(strike[5:])  # detected within the observer's lag
    assert all(feed(6.0 - 0.6 * k / 20) for k in range(1, 21))  # the model error drifts
    ends = [feed(1.5 - 0.6) for _ in range(30)]
    assert not ends[-1] and not any(ends[ends.index(False) :])  # the detection ended
    after = [feed((1.5 - 1.5 * min(k, 5) / 5) - 0.6) for k in range(1, 200)]
    if allowance:
        assert not any(after)
    else:
        assert any(after)


def _former_release_rule(baseline, residual, tau_bar, friction=None, band=None):
    """The release allowance before the band: the way back to the level frozen at the onset."""
    baseline.release = None if baseline.residual is None else baseline.residual - residual
    baseline.excursion = None
    baseline.residual, baseline.torque = residual.copy(), np.array(tau_bar, dtype=float)
    if friction is not None:
        baseline.friction = np.array(friction, dtype=float)


@pytest.mark.parametrize("band", [True, False])
def test_touches_bouncing_a_few_ms_apart_raise_no_detection_between_them(band, monkeypatch):
    """A still planar4, perfect model: r = τ_ext. A model-error level of −3 N·m on joint 1
    (under the 5 N·m absolute threshold, absorbed by the baseline), then touches of +30 N·m
    for 10 ms with 5 ms gaps, as MuJoCo's stiff ISO forearm bounces on the planar arm's link
    2 (`collision --sensing observer --plant mujoco`, no reaction: touches ending at 0.179 s
    and starting at 0.187 s, a detection at 0.184 s between them). Each detection ends with
    the touch still fading; the baseline frozen at the next onset is the restart's, still
    holding it, so the frozen level is no longer the free one. The release allowance across
    the model-error band, away from the contact, covers the way back: no detection in any
    gap, while every touch is seen within 2 ms. The former allowance (back to the frozen
    level only) reads the gaps as contacts."""
    if not band:
        monkeypatch.setattr(ResidualBaseline, "restart", _former_release_rule)
    robot = wbc.load_robot("planar4")
    config = EstimatorConfig(mass_error=0.0, thresholds=(5.0,) * 4, drift_thresholds=(1.0,) * 4)
    estimator = ContactEstimator(robot, config)
    q, still = np.array([0.3, 0.6, 0.5, 0.4]), np.zeros(4)
    level = [-3.0 * min(k / 200, 1.0) for k in range(400)]  # the model error, ramped in
    touches = [level[-1] + (30.0 if k % 15 < 10 else 0.0) for k in range(60)]
    quiet = [level[-1]] * 200
    profile = np.array(level + touches + quiet)
    detected = np.array(
        [estimator.update(q, still, -np.array([x, 0.0, 0.0, 0.0])).detected for x in profile]
    )
    touching = profile > level[-1] + 1e-9
    assert not detected[:400].any()
    onsets = [k for k in range(400, 460) if touching[k] and not touching[k - 1]]
    assert all(detected[k : k + 3].any() for k in onsets)  # each touch within 2 ms
    rising = np.flatnonzero(detected & ~np.concatenate(([False], detected[:-1])))
    false = [int(k) for k in rising if not touching[k]]
    if band:
        assert false == []
    else:
        assert false  # the fading of a bounce read as a new contact


@settings(derandomize=True, max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-50.0, 50.0), min_size=3, max_size=3),
    st.lists(st.floats(0.1, 10.0), min_size=3, max_size=3),
    st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3),
)
def test_the_release_allowance_only_excuses_the_way_away_from_the_contact(peak, band, end):
    """Whatever the contact's deviation, the band and the residual at the release: the
    allowance points away from the contact (a re-strike is never excused), is no larger than
    the contact's own deviation, and ends at the band's far edge at most."""
    baseline = ResidualBaseline(0.05, 1e-3)
    baseline.deviation(np.zeros(3), np.zeros(3), frozen=False)
    baseline.deviation(np.array(peak), np.zeros(3), frozen=True)  # the held contact
    end_r, eps = np.array(end), np.array(band)
    baseline.restart(end_r, np.zeros(3), band=eps)
    g, s = baseline.release, np.sign(peak)
    assert np.all(s * g <= 0.0)
    assert np.all(np.abs(g) <= np.abs(peak) + 1e-12)
    assert np.all(np.abs(end_r + g) <= np.maximum(eps, np.abs(end_r)) + 1e-9)
