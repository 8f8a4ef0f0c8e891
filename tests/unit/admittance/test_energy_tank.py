"""The passivity monitor: the tank's balance, and the stiffness it makes the frontier assume."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from wbc.admittance.energy_tank import TANK_RISE, EnergyTank, TankStiffness
from wbc.defaults import DEFAULT_PERIOD

T = DEFAULT_PERIOD  # the controller's default T_s
CAPACITY = 0.01


def drained_tank() -> EnergyTank:
    tank = EnergyTank(2, CAPACITY, 0.5, T)
    # 100 N along x while the arm lags the command by 1 m/s: 0.1 J created per tick.
    tank.update(np.array([100.0, 0.0]), np.array([1.0, 0.0]), np.zeros(2), np.zeros(2), np.ones(2))
    return tank


def test_the_balance_is_creation_minus_a_share_of_the_dissipation():
    tank = EnergyTank(2, CAPACITY, 0.5, T)
    tank.energy = 0.0
    net = tank.update(
        force=np.array([10.0, -2.0]),
        sent=np.array([0.2, 0.1]),
        measured=np.array([0.1, 0.3]),
        state=np.array([0.3, 0.0]),
        damping=np.array([40.0, 40.0]),
    )
    # x: 10·0.1 − 0.5·40·0.09 = 1 − 1.8; y: −2·(−0.2) = 0.4 (per T).
    assert np.allclose(net, T * np.array([1.0 - 1.8, 0.4]))
    assert math.isclose(tank.energy, -net.sum())


def test_the_tank_is_bounded_both_ways():
    tank = drained_tank()
    assert tank.empty and tank.energy == -CAPACITY  # an old deficit is remembered, boundedly
    for _ in range(1000):  # dissipation only: 0.5·T·c·ṗ² = 5e-4 J per tick
        tank.update(np.zeros(2), np.zeros(2), np.zeros(2), np.ones(2), np.ones(2))
    assert tank.full and tank.energy == CAPACITY


@given(
    st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=2),
    st.lists(st.floats(-10.0, 10.0), min_size=2, max_size=2),
    st.lists(st.floats(-10.0, 10.0), min_size=2, max_size=2),
)
def test_without_creation_the_tank_never_drains(force, state, damping_seed):
    """``u = v`` (the arm did what it was sent): only dissipation, so E never falls."""
    tank = EnergyTank(2, CAPACITY, 0.5, T)
    tank.energy = 0.0
    velocity, damping = np.array(state), np.abs(np.array(damping_seed))
    tank.update(np.array(force), velocity, velocity, velocity, damping)
    assert tank.energy >= 0.0


def test_the_assumed_stiffness_rises_only_on_the_axis_that_creates_energy():
    tank = drained_tank()
    stiffness = TankStiffness(2, np.array([1e6, 1e6]), release_time=1.0, period=T)
    estimate = np.array([2000.0, 2000.0])
    net = np.array([1e-3, -1e-3])  # x creates, y dissipates
    assumed = stiffness.update(estimate, net, tank)
    assert assumed[0] == 2000.0 * TANK_RISE and assumed[1] == 2000.0
    for _ in range(100):
        assumed = stiffness.update(estimate, net, tank)
    assert assumed[0] == 1e6  # capped at the ceiling (the top of the k_h clamp)


def test_the_assumed_stiffness_is_held_at_rest_and_released_once_the_tank_is_full():
    tank = drained_tank()
    stiffness = TankStiffness(1, np.array([1e6]), release_time=0.1, period=T)
    estimate = np.array([2000.0])
    for _ in range(20):
        stiffness.update(estimate, np.array([1e-3]), tank)
    raised = stiffness.assumed.copy()
    assert raised[0] > 1e5
    # At rest: nothing created, nothing dissipated, the tank stays empty: held.
    for _ in range(1000):
        assert np.array_equal(stiffness.update(estimate, np.zeros(1), tank), raised)
    # Refilled (by dissipation in motion): it relaxes with the release time, down to k̂.
    tank.energy = CAPACITY
    assert math.isclose(
        stiffness.update(estimate, np.zeros(1), tank)[0], raised[0] * math.exp(-T / 0.1)
    )
    for _ in range(3000):
        assumed = stiffness.update(estimate, np.zeros(1), tank)
    assert assumed[0] == 2000.0
    # Never below the estimate.
    assert stiffness.update(np.array([5e4]), np.zeros(1), tank)[0] == 5e4
