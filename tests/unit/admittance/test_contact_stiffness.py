"""The held contact stiffness (wbc/admittance/contact_stiffness.py) and the predicted first
impact (wbc/admittance/impact.py): what each must show, as promises."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wbc.admittance.contact_stiffness import RELEASE_TIME, ContactStiffness
from wbc.admittance.impact import predicted_first_impact
from wbc.admittance.stability import critical_damping

T = 1e-3
RESOLUTION = 0.5
DETERMINISTIC = settings(derandomize=True, max_examples=60, deadline=None)


def held(size: int = 1, ceiling: float = 1e6) -> ContactStiffness:
    return ContactStiffness(size, np.full(size, RESOLUTION), np.full(size, ceiling), T)


def wall_samples(k: float, speed: float, ticks: int, start: float = -0.55e-3):
    """An axis moving at ``speed`` into a unilateral spring ``k`` at 0: (position, force)."""
    for i in range(ticks):
        p = start + speed * T * i
        yield np.array([p]), np.array([-k * max(p, 0.0)])


@pytest.mark.parametrize("k", [1e4, 1e5, 1e6])
def test_a_wall_is_seen_exactly_from_the_second_sample_in_contact(k):
    shown = held()
    inside = []
    for p, f in wall_samples(k, 0.1, 12):
        value = float(shown.update(p, f)[0])
        if p[0] > 0.0:
            inside.append(value)
    assert inside[0] < k  # the first sample in contact: only part of its tick was in contact
    np.testing.assert_allclose(inside[1:], k, rtol=1e-9)


def test_it_is_held_at_rest_and_released_only_by_contradicting_motion():
    shown = held()
    for p, f in wall_samples(1e6, 0.1, 12):
        shown.update(p, f)
    p, f = p.copy(), f.copy()
    for _ in range(10_000):  # 10 s at rest on the wall: nothing contradicts it
        shown.update(p, f)
    assert shown.held[0] == pytest.approx(1e6)
    for _ in range(3):  # creeping into it by less than the resolution per tick
        p = p + 1e-7
        f = f - 1e6 * 1e-7
        shown.update(p, f)
    assert shown.held[0] == pytest.approx(1e6)
    ticks = 100  # then 0.1 s of free motion at 10 mm/s, the force constant
    for _ in range(ticks):
        p = p - 1e-5
        shown.update(p, f)
    assert shown.held[0] == pytest.approx(1e6 * math.exp(-ticks * T / RELEASE_TIME), rel=1e-9)


@DETERMINISTIC
@given(
    noise=st.floats(0.0, 0.499 * RESOLUTION / 2),
    speed=st.floats(-0.5, 0.5),
    seed=st.integers(0, 2**16),
)
def test_force_increments_below_the_resolution_show_no_stiffness(noise, speed, seed):
    rng = np.random.default_rng(seed)
    shown = held(2)
    for i in range(200):
        p = np.array([speed, -speed]) * T * i
        shown.update(p, rng.uniform(-noise, noise, 2) + 10.0)
    np.testing.assert_array_equal(shown.held, 0.0)


def test_a_force_along_the_motion_shows_no_stiffness_and_axes_stay_apart():
    shown = held(2, ceiling=5e5)
    for i in range(20):  # axis 0 pulled along its motion; axis 1 pushed back by a 1e6 wall
        p = np.array([1e-4 * i, 1e-4 * i])
        shown.update(p, np.array([5.0 * i, -1e6 * p[1]]))
    assert shown.held[0] == 0.0
    assert shown.held[1] == 5e5  # clamped to the ceiling


def test_reset_and_restore():
    shown = held()
    saved = shown.snapshot()
    for p, f in wall_samples(1e5, 0.1, 12):
        shown.update(p, f)
    assert shown.held[0] > 0.0
    shown.restore(saved)
    assert shown.held[0] == 0.0
    for p, f in wall_samples(1e5, 0.1, 12):
        shown.update(p, f)
    shown.reset()
    assert shown.held[0] == 0.0


# ---------------------------------------------------------------------------- first impact
@DETERMINISTIC
@given(
    k=st.floats(1e4, 1e7),
    speed=st.floats(0.01, 0.5),
    delay=st.integers(0, 3),
)
def test_no_controller_beats_the_delay_and_the_reaction_lowers_the_impact(k, speed, delay):
    """The prediction is never below ``k v T (d + 1)`` (the commands already sent, from a
    first sample a whole tick deep), and damping the wall's ``C_s`` from the second tick in
    contact never gives a larger impact than keeping the free damping."""
    stable = 1.5 * critical_damping(5.0, k, T, 0.0, max(delay, 1))
    reacting = predicted_first_impact(k, speed, 5.0, T, delay, 5.0, stable)
    assert reacting >= k * speed * T * (delay + 1) * (1.0 - 1e-9)
    assert reacting <= predicted_first_impact(k, speed, 5.0, T, delay, 5.0, 5.0) * (1 + 1e-9)


def test_without_a_reaction_the_impact_is_the_virtual_mass_on_the_spring():
    """Continuous limit, no delay, no damping: the mass–spring impact ``v √(k M)``."""
    k, v, mass = 1e4, 0.1, 5.0
    peak = predicted_first_impact(k, v, mass, 1e-5, 0, 0.0, 0.0, phases=4, ticks=100_000)
    assert peak == pytest.approx(v * math.sqrt(k * mass), rel=1e-3)


def test_bad_inputs_are_value_errors():
    with pytest.raises(ValueError):
        predicted_first_impact(0.0, 0.1, 5.0, T, 1, 5.0, 100.0)
    with pytest.raises(ValueError):
        predicted_first_impact(1e5, 0.1, 5.0, T, -1, 5.0, 100.0)
