"""Cooperative motion (Section 2, Eqs. 2–6; the reconstruction of docs/cooperative.md)."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import wbc
from wbc.admittance.cooperative import (
    ForceRateFilter,
    HumanStiffnessEstimator,
    diagonal_switch_index,
    intention_damping,
    lu_pivot_indices,
    switch_index,
    switched_damping,
)
from wbc.admittance.stability import (
    StabilityDampingTable,
    critical_damping,
    loop_matrix,
    spectral_radius,
)
from wbc.controller.config import ControllerConfig, CooperativeConfig
from wbc.defaults import DEFAULT_PERIOD

T = DEFAULT_PERIOD  # the controller's default T_s


# ---------------------------------------------------------------- intention damping
def test_intention_damping_drops_when_force_rises_along_motion_and_rises_when_it_falls():
    args = dict(
        nominal=np.array([30.0]),
        gain=np.array([0.5]),
        lower=np.array([5.0]),
        upper=np.array([100.0]),
    )
    moving = np.array([0.1])
    rising = intention_damping(velocity=moving, force_rate=np.array([20.0]), **args)
    falling = intention_damping(velocity=moving, force_rate=np.array([-20.0]), **args)
    assert rising[0] == pytest.approx(20.0) and falling[0] == pytest.approx(40.0)
    # Moving the other way, a rising (positive) force opposes the motion: more damping.
    backward = intention_damping(velocity=-moving, force_rate=np.array([20.0]), **args)
    assert backward[0] == pytest.approx(40.0)
    clamped = intention_damping(velocity=moving, force_rate=np.array([1e4]), **args)
    assert clamped[0] == 5.0
    assert intention_damping(velocity=moving, force_rate=np.array([-1e4]), **args)[0] == 100.0


def test_force_rate_filter_recovers_a_ramp_slope():
    filt = ForceRateFilter(2, T, 0.01)
    slope = np.array([40.0, -15.0])
    for k in range(200):
        rate = filt.update(slope * k * T)
    np.testing.assert_allclose(rate, slope, rtol=1e-6)
    filt.reset()
    assert np.all(filt.update(np.array([5.0, 5.0])) == 0.0)  # first sample: no rate


# ---------------------------------------------------------------- human stiffness
@settings(max_examples=20)
@given(st.floats(200.0, 15000.0), st.integers(0, 2**31 - 1))
def test_rls_converges_to_the_human_stiffness(k_true, seed):
    rng = np.random.default_rng(seed)
    est = HumanStiffnessEstimator(1, 100.0, 20000.0, 2000.0, forgetting=0.98)
    x, f = 0.0, 0.0
    for _ in range(400):
        dx = rng.normal(scale=1e-4)
        x += dx
        f += -k_true * dx + rng.normal(scale=1e-4 * k_true * 0.01)
        k_hat = est.update(np.array([x]), np.array([f]))
    assert k_hat[0] == pytest.approx(k_true, rel=0.02)


def test_rls_estimate_is_clamped():
    est = HumanStiffnessEstimator(1, 100.0, 20000.0, 2000.0)
    for k in range(100):
        k_hat = est.update(np.array([k * 1e-4]), np.array([-1e6 * k * 1e-4]))
    assert k_hat[0] == 20000.0
    est.reset()
    for k in range(100):
        k_hat = est.update(np.array([k * 1e-4]), np.array([k * 1e-4]))  # "negative stiffness"
    assert k_hat[0] == 100.0


# ---------------------------------------------------------------- LU pivot indices
def random_symmetric(seed, n, negative):
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    eig = rng.uniform(0.1, 10.0, n)
    if negative:
        eig[rng.integers(n)] *= -1.0
    return Q @ np.diag(eig) @ Q.T


def cholesky_ok(D):
    try:
        np.linalg.cholesky(D)
        return True
    except np.linalg.LinAlgError:
        return False


@settings(max_examples=100)
@given(st.integers(0, 2**31 - 1), st.integers(1, 6), st.booleans())
def test_pivot_indices_equal_exactly_when_cholesky_succeeds(seed, n, negative):
    D = random_symmetric(seed, n, negative)
    e, e_star = lu_pivot_indices(D)
    assert (e == e_star) == cholesky_ok(D) == (not negative)
    assert switch_index(e, e_star) == int(not negative)


@settings(max_examples=40)
@given(st.integers(0, 2**31 - 1), st.integers(2, 6))
def test_semidefinite_matrices_give_equal_indices(seed, n):
    rng = np.random.default_rng(seed)
    # Rank n − 1 (positive semi-definite, singular) with a well-conditioned leading
    # (n − 1) × (n − 1) block R Rᵀ, so that the LU without row exchanges computes the zero
    # last pivot to round-off. For a plain Gaussian A that block can be nearly singular, and
    # the zero pivot's error then exceeds the LU's zero tolerance (seed 200, n = 6: about
    # −3.6e-11): the indices read "not semi-definite", the conservative side of Eq. 6
    # (stability damping), which is not what this test is about.
    R = np.diag(rng.uniform(0.5, 2.0, size=n - 1)) + 0.1 * np.triu(
        rng.normal(size=(n - 1, n - 1)), 1
    )
    A = np.vstack([R, rng.normal(size=(1, n - 1))])
    e, e_star = lu_pivot_indices(A @ A.T)
    assert e == e_star
    e, e_star = lu_pivot_indices(-(A @ A.T))  # negative semi-definite, not zero
    assert e != e_star


def test_indefinite_with_zero_leading_pivot_is_detected():
    e, e_star = lu_pivot_indices(np.array([[0.0, 1.0], [1.0, 0.0]]))
    assert e != e_star
    e, e_star = lu_pivot_indices(np.diag([0.0, 2.0]))
    assert e == e_star


@settings(max_examples=40)
@given(st.lists(st.floats(0.0, 200.0), min_size=1, max_size=6), st.floats(0.0, 200.0))
def test_diagonal_switch_equals_lu_test(c_vi, c_c):
    c_vi = np.array(c_vi)
    assume(np.all(np.abs(c_vi - c_c) > 1e-9))  # away from the LU zero-pivot tolerance
    critical = np.full_like(c_vi, c_c)
    e, e_star = lu_pivot_indices(np.diag(c_vi) - np.diag(critical))
    assert diagonal_switch_index(c_vi, critical) == switch_index(e, e_star)


@settings(max_examples=40)
@given(
    st.lists(st.tuples(st.floats(0.0, 200.0), st.floats(0.0, 200.0)), min_size=1, max_size=6),
    st.booleans(),
)
def test_the_switch_keeps_the_damping_or_raises_it_to_the_stable_floor(pairs, per_axis):
    """Eq. 6 as the tick uses it: never below ``C_s`` nor below ``c``; ``δ`` by Eqs. 2–5."""
    damping, stable = (np.array(column) for column in zip(*pairs, strict=True))
    used, delta = switched_damping(damping, stable, per_axis)
    np.testing.assert_array_equal(used, np.maximum(damping, stable))
    if per_axis:
        np.testing.assert_array_equal(delta, (damping >= stable).astype(int))
    else:
        assert delta == diagonal_switch_index(damping, stable)
        if delta:
            np.testing.assert_array_equal(used, damping)  # δ = 1: the damping as it was


# ---------------------------------------------------------------- stability frontier
@settings(max_examples=25)
@given(
    st.floats(0.5, 20.0),
    st.floats(100.0, 3e4),
    st.one_of(st.just(0.0), st.floats(1e-3, 0.02)),
    st.integers(0, 2),
)
def test_critical_damping_is_the_stability_frontier(m, k_h, tau, delay):
    c_c = critical_damping(m, k_h, T, tau, delay)
    if c_c == 0.0:
        assert delay == 0 and tau == 0.0
        return
    above = spectral_radius(loop_matrix(m, c_c * 1.01, k_h, T, tau, delay))
    below = spectral_radius(loop_matrix(m, c_c * 0.99, k_h, T, tau, delay))
    assert above < 1.0 < below


@settings(max_examples=25)
@given(st.floats(0.5, 20.0), st.floats(100.0, 3e4))
def test_one_sample_delay_frontier_is_k_h_times_period(m, k_h):
    # Kinematic plant, command applied one tick late: C_c = k_h T_s (found numerically).
    assert critical_damping(m, k_h, T, 0.0, 1) == pytest.approx(k_h * T, rel=1e-4)


def test_frontier_scales_with_mass_and_table_interpolates():
    c1 = critical_damping(1.0, 3000.0 / 4.0, T, 0.005, 1)
    c4 = critical_damping(4.0, 3000.0, T, 0.005, 1)
    assert c4 == pytest.approx(4.0 * c1, rel=1e-5)
    table = StabilityDampingTable.build((10.0, 1e4), T, 0.005, 1)
    k = np.array([150.0, 2500.0, 3900.0])
    m = np.array([2.0, 5.0, 0.4])
    direct = [critical_damping(mi, ki, T, 0.005, 1) for mi, ki in zip(m, k, strict=True)]
    np.testing.assert_allclose(table(m, k), direct, rtol=0.01)


# ---------------------------------------------------------------- the simulated hand
def minimum_jerk(t, duration, distance):
    s = min(max(t / duration, 0.0), 1.0)
    return (
        distance * (10 * s**3 - 15 * s**4 + 6 * s**5),
        distance * (30 * s**2 - 60 * s**3 + 30 * s**4) / duration,
    )


def guide(cooperative, k_h=10000.0, mass=2.0, duration=5.0):
    """A hand pulls the EE 0.3 m along x (minimum jerk, 2 s) through a spring ``k_h``.

    Plant: kinematic, the command applied one tick late (the loop of docs/cooperative.md §4 with
    ``delay_samples = 1``). Returns the spring energy per 0.5 s window and the human work.
    """
    robot = wbc.load_robot("planar4")
    ctrl = wbc.UnifiedController(
        robot, ControllerConfig(mass=mass, cooperative=cooperative, joint_limits=False)
    )
    q = np.array([0.3, 0.6, 0.5, 0.4])
    p0 = robot.ee_pose(q)
    pending, measured = np.zeros(4), np.zeros(4)
    energy, work = [], 0.0
    for k in range(int(duration / T)):
        x_h, v_h = minimum_jerk(k * T, 2.0, 0.3)
        force = k_h * (p0 + np.array([x_h, 0.0]) - robot.ee_pose(q))
        command = ctrl.step(q, measured, ee_force=force)
        q, measured, pending = q + T * pending, pending, command.qdot
        energy.append(0.5 * force @ force / k_h)
        work += force[0] * v_h * T
    return np.array(energy).reshape(10, -1).max(axis=1), work


def test_stiff_hand_low_damping_grows_the_switch_keeps_it_bounded():
    low = CooperativeConfig(nominal_damping=2.0, min_damping=2.0, max_damping=2.0)
    grows, _ = guide(CooperativeConfig(**{**low.__dict__, "stability": False}))
    switched, _ = guide(low)
    assert grows[-1] > 1e3 * grows[0]  # C = 2 < C_c = k_h T_s = 10: energy builds up
    # Switched: bounded, and decaying in every window once the hand has stopped (t ≥ 2 s).
    # Slowly: with the k_h estimate right, C_s = 1.1 C_c leaves the loop just inside the
    # frontier (an estimate 10× too soft, fed displacements, once made this look faster).
    assert switched.max() < 0.05
    assert np.all(np.diff(switched[4:]) < 0.0) and switched[-1] < 0.5 * switched.max()


def test_scheme_is_stable_with_less_human_work_than_high_damping():
    high = CooperativeConfig(
        nominal_damping=100.0, min_damping=100.0, max_damping=100.0, stability=False
    )
    energy_high, work_high = guide(high)
    energy, work = guide(CooperativeConfig(nominal_damping=20.0, min_damping=2.0))
    assert energy.max() < 0.01 and energy[-1] < 1e-6
    assert energy_high[-1] < 1e-6  # high damping is stable too ...
    assert work < 0.3 * work_high  # ... but the human works much harder
