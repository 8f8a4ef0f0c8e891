"""Discrete admittance (Eqs. 21–22): exact ZOH vs the paper's forward Euler, and the spring."""

import sys

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from wbc.admittance.discrete import (
    closed_loop_matrix,
    euler_coefficients,
    spring_euler_coefficients,
    spring_step,
    spring_zoh_coefficients,
    spring_zoh_scalar,
    zoh_coefficients,
)
from wbc.defaults import DEFAULT_PERIOD

T = DEFAULT_PERIOD  # the controller's default T_s
masses = st.floats(1e-3, 1e3)
dampings = st.floats(0.0, 1e5)


def simulate(A, b, force, steps):
    v, peak = 0.0, 0.0
    for _ in range(steps):
        v = A * v + b * force
        peak = max(peak, abs(v))
    return v, peak


@settings(max_examples=60)
@given(masses, dampings)
def test_exact_zoh_is_stable_for_every_positive_mass_and_damping(m, c):
    A, b = zoh_coefficients(m, c, T)
    assert 0.0 < A <= 1.0 or (A == 0.0 and T * c / m > 700)
    # Constant force: the velocity rises monotonically to f/c and never beyond.
    v, peak = simulate(float(A), float(b), 10.0, 400)
    if c > 0:
        assert peak <= 10.0 / c * (1 + 1e-9)
    assert np.isfinite(v)


def test_paper_euler_diverges_where_zoh_is_stable():
    m, c = 0.5, 1500.0  # T_s c/m = 3 > 2: the low-mass / high-damping corner of Fig. 7
    A_e, b_e = euler_coefficients(m, c, T)
    assert float(A_e) == pytest.approx(-2.0)
    _, peak_e = simulate(float(A_e), float(b_e), 10.0, 60)
    A_z, b_z = zoh_coefficients(m, c, T)
    v_z, peak_z = simulate(float(A_z), float(b_z), 10.0, 60)
    assert peak_e > 1e10
    assert peak_z <= 10.0 / c + 1e-12
    assert v_z == pytest.approx(10.0 / c, rel=1e-9)


@settings(max_examples=60)
@given(masses, st.floats(1e-6, 1e-2))
def test_zoh_and_euler_agree_for_small_ts_c_over_m(m, x):
    c = x * m / T  # T_s c/m = x small
    A_z, b_z = zoh_coefficients(m, c, T)
    A_e, b_e = euler_coefficients(m, c, T)
    assert abs(A_z - A_e) <= 0.5 * x * x * (1 + 1e-9) + 1e-15
    assert abs(b_z - b_e) <= 0.5 * x * (T / m) * (1 + 1e-9)


def test_zero_damping_limit_is_ts_over_m():
    A, b = zoh_coefficients(2.0, 0.0, T)
    assert A == 1.0 and b == pytest.approx(T / 2.0, rel=1e-15)
    _, b_tiny = zoh_coefficients(2.0, 1e-12, T)
    assert b_tiny == pytest.approx(T / 2.0, rel=1e-12)


def expm_velocity_row(m, c, k):
    F = np.array([[0.0, 1.0, 0.0], [-k / m, -c / m, 1.0 / m], [0.0, 0.0, 0.0]])
    return scipy.linalg.expm(F * T)[1]


@settings(max_examples=80)
@given(masses, dampings, st.floats(0.0, 1e7), st.sampled_from([None, 0.5, 1.0, 2.0]))
def test_spring_zoh_matches_matrix_exponential(m, c, k, zeta):
    if zeta is not None:  # exercise exact critical damping (d = 0), under- and over-damping
        c = 2.0 * zeta * np.sqrt(k * m)
    a_x, a_v, b = spring_zoh_coefficients(m, c, k, T)
    ref = expm_velocity_row(m, c, k)
    scale = 1.0 + abs(ref[0]) * T
    # The floor: below the smallest normal float (k = 5e-324 gives a_x = -5e-324 here and
    # -0.0 from expm) rounding is not relative any more, and k·T²/m underflows to 0.
    floor = sys.float_info.min
    assert float(a_x) == pytest.approx(ref[0], rel=1e-7, abs=1e-9 * scale * k / m + floor)
    assert float(a_v) == pytest.approx(ref[1], rel=1e-7, abs=1e-12)
    assert float(b) == pytest.approx(ref[2], rel=1e-7, abs=1e-15)
    assert spring_zoh_scalar(m, c, k, T) == pytest.approx((a_x, a_v, b), rel=1e-9, abs=1e-15)


def test_spring_zoh_at_a_denormal_stiffness_matches_the_matrix_exponential():
    # The case hypothesis found (k = 5e-324): must not depend on the random seed.
    test_spring_zoh_matches_matrix_exponential.hypothesis.inner_test(2.0, 10.0, 5e-324, None)


def test_spring_with_zero_stiffness_is_first_order_zoh():
    m, c = np.array([0.5, 3.0, 10.0]), np.array([1500.0, 0.0, 40.0])
    a_x, a_v, b = spring_zoh_coefficients(m, c, 0.0, T)
    A, b1 = zoh_coefficients(m, c, T)
    np.testing.assert_array_equal(a_x, 0.0)
    np.testing.assert_allclose(a_v, A, rtol=1e-12)
    np.testing.assert_allclose(b, b1, rtol=1e-12)


def test_spring_step_matches_coefficients():
    rng = np.random.default_rng(0)
    m, c, k = rng.uniform(0.5, 5, 4), rng.uniform(0, 200, 4), rng.uniform(0, 5e4, 4)
    x, v, f = rng.normal(size=(3, 4))
    a_x, a_v, b = spring_zoh_coefficients(m, c, k, T)
    out = spring_step(*(a.tolist() for a in (m, c, k)), T, x.tolist(), v.tolist(), f.tolist())
    np.testing.assert_allclose(out, a_x * x + a_v * v + b * f, rtol=1e-12, atol=1e-15)
    e_x, e_v, e_b = spring_euler_coefficients(m, c, k, T)
    out_e = spring_step(
        *(a.tolist() for a in (m, c, k)), T, x.tolist(), v.tolist(), f.tolist(), euler=True
    )
    np.testing.assert_allclose(out_e, e_x * x + e_v * v + e_b * f, rtol=1e-12, atol=1e-15)


@settings(max_examples=60)
@given(st.floats(0.05, 50.0), st.floats(1e-2, 1e8), st.floats(1.0, 3.0))
def test_spring_zoh_on_kinematic_plant_is_stable_up_to_any_cap(m, k, zeta):
    """The autonomous loop (measured p, plant x⁺ = x + T v⁺) stays stable for any K ≤ K_max.

    The default cap (4ζ² m v_max²/r_cap², v_max = 0.25, r_cap = 0.02 → 625 m N/m) is far
    inside the range tested here.
    """
    c = 2.0 * zeta * np.sqrt(k * m)
    a_x, a_v, _ = spring_zoh_coefficients(m, c, k, T)
    rho = max(abs(np.linalg.eigvals(closed_loop_matrix(float(a_x), float(a_v), T))))
    assert rho < 1.0


def test_euler_spring_loses_stability_where_zoh_keeps_it():
    m, k = 0.5, 2e6  # ω T = 2: Euler's spectral radius exceeds 1
    c = 2.0 * np.sqrt(k * m)
    e_x, e_v, _ = spring_euler_coefficients(m, c, k, T)
    z_x, z_v, _ = spring_zoh_coefficients(m, c, k, T)
    rho_e = max(abs(np.linalg.eigvals(closed_loop_matrix(float(e_x), float(e_v), T))))
    rho_z = max(abs(np.linalg.eigvals(closed_loop_matrix(float(z_x), float(z_v), T))))
    assert rho_e > 1.0 > rho_z


@pytest.mark.parametrize(
    ("mass", "damping", "period", "word"),
    [
        (0.0, 1.0, T, "mass"),
        (-1.0, 1.0, T, "mass"),
        (1.0, -1.0, T, "damping"),
        (1.0, np.nan, T, "damping"),
        (1.0, 1.0, 0.0, "period"),
    ],
)
def test_bad_parameters_raise(mass, damping, period, word):
    with pytest.raises(ValueError, match=word):
        zoh_coefficients(mass, damping, period)
    with pytest.raises(ValueError, match=word):
        spring_zoh_coefficients(mass, damping, 1.0, period)
