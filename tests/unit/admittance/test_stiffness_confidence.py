"""The upper confidence bound of the ``k_h`` estimate (docs/cooperative.md §3).

``clip(k̂ + β σ_f √P, k_min, k_max)``: monotone in the covariance, clamped, never NaN; it
rises to the ceiling without excitation and falls to the stiffness a displaced spring
shows.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wbc.admittance.cooperative import HumanStiffnessEstimator, stiffness_upper_bound
from wbc.admittance.stiffness_belief import StiffnessBelief
from wbc.controller.config import ControllerConfig, CooperativeConfig
from wbc.errors import ConfigError, InvalidInputError

LOWER, UPPER = 100.0, 1e6
stiffness = st.floats(0.0, 2e6)
covariance = st.floats(0.0, 1e14) | st.just(np.inf)
positive = st.floats(0.0, 10.0)


@settings(derandomize=True, max_examples=200, deadline=None)
@given(stiffness, covariance, covariance, positive, positive)
def test_the_bound_is_monotone_in_the_covariance_clamped_and_finite(k, p1, p2, beta, noise):
    low_p, high_p = sorted((p1, p2))
    low = stiffness_upper_bound(np.array([k]), np.array([low_p]), beta, noise, LOWER, UPPER)
    high = stiffness_upper_bound(np.array([k]), np.array([high_p]), beta, noise, LOWER, UPPER)
    for bound in (low, high):
        assert np.all(np.isfinite(bound))
        assert LOWER <= bound[0] <= UPPER
        assert bound[0] >= min(max(k, LOWER), UPPER)  # never below the clamped estimate
    assert high[0] >= low[0]


@settings(derandomize=True, max_examples=100, deadline=None)
@given(stiffness, st.floats(0.0, 1e12), positive, positive, positive)
def test_the_bound_grows_with_the_confidence_and_the_noise(k, p, beta, noise, extra):
    base = stiffness_upper_bound(np.array([k]), np.array([p]), beta, noise, LOWER, UPPER)
    wider = stiffness_upper_bound(np.array([k]), np.array([p]), beta + extra, noise, LOWER, UPPER)
    noisier = stiffness_upper_bound(np.array([k]), np.array([p]), beta, noise + extra, LOWER, UPPER)
    assert wider[0] >= base[0] and noisier[0] >= base[0]
    if k <= UPPER and p == 0.0:  # no uncertainty left: the (clamped) estimate itself
        assert base[0] == max(k, LOWER)


def test_bad_inputs_are_refused_not_nan():
    one = np.array([1000.0])
    with pytest.raises(InvalidInputError):
        stiffness_upper_bound(one, one, -1.0, 0.5, LOWER, UPPER)
    with pytest.raises(InvalidInputError):
        stiffness_upper_bound(one, one, 3.0, np.nan, LOWER, UPPER)
    with pytest.raises(InvalidInputError):
        stiffness_upper_bound(np.array([np.nan]), one, 3.0, 0.5, LOWER, UPPER)
    # An infinite covariance with no width (β σ_f = 0) adds nothing, not 0·∞ = NaN.
    assert stiffness_upper_bound(one, np.array([np.inf]), 0.0, 0.5, LOWER, UPPER)[0] == 1000.0


def _spring_samples(belief, k, steps, rng, x=0.0, f=0.0, scale=1e-4):
    """A spring displaced by ~``scale`` per tick: the force answers every motion."""
    for _ in range(steps):
        dx = rng.normal(scale=scale)
        x, f = x + dx, f - k * dx
        belief.update(np.array([x]), np.array([f]))
    return x, f


def test_a_hand_moving_with_the_ee_raises_the_belief_where_the_least_squares_lower_it():
    """``Δp ≠ 0`` but ``Δf ≈ 0`` (the hand moves along): the RLS of the estimate takes it as
    a soft hand, the belief as no evidence: its bound rises to the ceiling, monotonically."""
    rls = HumanStiffnessEstimator(1, LOWER, UPPER, 2000.0, forgetting=0.99)
    belief = StiffnessBelief(1, LOWER, UPPER, 1e5, 2000.0, 3.0, 0.5, forgetting=0.99)
    rng = np.random.default_rng(0)
    x, f = _spring_samples(belief, 5000.0, 300, rng)  # first an informative spring
    assert belief.estimate[0] == pytest.approx(5000.0, rel=1e-6)
    assert belief.bound[0] < 1e4  # the data pin it down, well under the ceiling
    rls_x, rls_f = 0.0, 0.0
    for _ in range(300):
        rls_x -= 1e-4
        rls_f -= 5000.0 * 1e-4
        rls.update(np.array([rls_x]), np.array([rls_f]))
    bounds = []
    for _ in range(2000):  # then 0.3 mm per tick with the EE, force within 0.01 N
        x += 3e-4
        f += 0.01 * rng.uniform(-1.0, 1.0)
        rls.update(np.array([x]), np.array([f]))
        bounds.append(belief.update(np.array([x]), np.array([f]))[0])
    assert rls.estimate[0] < 500.0  # read as soft
    assert np.all(np.diff(bounds) >= 0.0) and bounds[-1] == 1e5  # no evidence: the ceiling
    assert belief.estimate[0] == pytest.approx(5000.0, rel=1e-6)  # the fit itself stays


def test_evidence_lowers_the_belief_to_the_spring_and_a_stiffer_one_lifts_it_over_the_ceiling():
    rng = np.random.default_rng(1)
    belief = StiffnessBelief(1, LOWER, UPPER, 1e5, 2000.0, 3.0, 0.5)
    assert belief.bound[0] == 1e5  # before any sample: the ceiling
    x, f = _spring_samples(belief, 2e4, 200, rng)
    assert 2e4 <= belief.bound[0] < 2.5e4
    _spring_samples(belief, 4e5, 200, rng, x, f)  # a surface stiffer than the ceiling
    assert belief.bound[0] >= 0.99 * 4e5
    belief.reset()
    assert belief.bound[0] == 1e5 and belief.estimate[0] == 2000.0


@settings(derandomize=True, max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-1e-2, 1e-2), st.floats(-50.0, 50.0)), min_size=1, max_size=60),
    st.floats(1e3, 1e6),
)
def test_the_belief_stays_finite_and_clamped_on_any_samples(samples, ceiling):
    belief = StiffnessBelief(1, LOWER, UPPER, ceiling, 2000.0, 3.0, 0.5)
    x = f = 0.0
    for dx, df in samples:
        x, f = x + dx, f + df
        bound = belief.update(np.array([x]), np.array([f]))[0]
        assert np.isfinite(bound) and np.isfinite(belief.estimate[0])
        assert LOWER <= belief.estimate[0] <= UPPER
        assert belief.estimate[0] <= bound <= max(ceiling, belief.estimate[0])


def test_the_config_checks_the_bound_and_the_default_is_off():
    assert CooperativeConfig().stiffness_confidence is None
    with pytest.raises(ConfigError):
        CooperativeConfig(stiffness_confidence=-1.0)
    with pytest.raises(ConfigError):
        CooperativeConfig(stiffness_noise=0.0)
    with pytest.raises(ConfigError):
        CooperativeConfig(stiffness_bound_max=0.0)
    ControllerConfig(cooperative=CooperativeConfig(stiffness_confidence=3.0))
