"""Robustness of the collision claims: sensing noise and floor, control period, plant step."""

from __future__ import annotations

import pytest

from wbc.scenarios import collision
from wbc.scenarios import robustness as rb


@pytest.fixture(scope="module")
def setup():
    robot = collision.load_arm("planar4")
    return robot, collision.collision_setup(robot)


def test_sensing_floor_rule():
    sigma = rb.filtered_noise_std(0.5, 200.0, 0.001)
    assert 0.3 < sigma < 0.45  # the low-pass keeps ~3/4 of the 0.5 N
    assert rb.sensing_floor(0.5) == pytest.approx(rb.FLOOR_SIGMAS * sigma)
    assert rb.sensing_floor(0.0) == 1.0  # never under the controller's default onset
    assert rb.sensing_floor(0.5, sigmas=3.0) < rb.sensing_floor(0.5)
    with pytest.raises(ValueError):
        rb.sensing_floor(-0.1)


def test_noise_sets_off_false_reactions_and_the_floor_stops_them(setup):
    robot, placed = setup
    noise = rb.noise_study(robot, placed, "pinocchio", "kkt", seeds=(0,))
    # Default levels (0.5 N report, 1 N onset): the reaction engages on noise before impact.
    assert noise["default"]["false_reactions_before_impact"][0] >= 1
    # Above the floor no reaction starts without a true contact ...
    assert noise["floor"]["false_reactions"] == [0]
    # ... and the impact is still met and reacted to like with ideal sensing.
    ideal = noise["ideal"]["peak_force"]
    assert ideal > 5.0
    assert noise["floor"]["peak_force"][0] == pytest.approx(ideal, rel=0.25)


def test_plant_integrator_converged(setup):
    robot, placed = setup
    for name, c in rb.convergence(robot, placed, "pinocchio", "kkt").items():
        assert c["relative_change"] < rb.CONVERGENCE_TOLERANCE, name


def test_control_period_sweep_keeps_the_reaction(setup):
    robot, placed = setup
    sweep = rb.period_sweep(robot, placed, "pinocchio", "kkt")
    assert list(sweep) == ["1 ms", "2 ms", "4 ms"]
    for period, peaks in sweep.items():
        assert peaks["reaction_1"] < 0.5 * peaks["no_reaction"], period
        assert peaks["reaction_2"] < 0.5 * peaks["no_reaction"], period
    base = sweep["1 ms"]["reaction_1"]
    assert all(abs(p["reaction_1"] - base) < 0.1 * base for p in sweep.values())
