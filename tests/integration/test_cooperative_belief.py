"""The stiffness belief (``stiffness_confidence``) against the frontier at the TRUE ``k_h``.

Issue 13: damping must never drop below the frontier on any axis. The hand of the
cooperative scenario moves with the EE, so its stiffness never shows in the force; the
belief does not fall without evidence and sits at its ceiling. docs/cooperative.md §3 has
the whole grid (``examples/cooperative_frontier.py``); these are its corners.
"""

from functools import cache

import numpy as np
import pytest

import wbc
from wbc.scenarios import cooperative

BELIEF = {"stiffness_confidence": 3.0, "stiffness_bound_max": 1e5}
HUMAN_CEILING = {"stiffness_confidence": 3.0, "stiffness_bound_max": 1e4}


@cache
def _run(kind: str, k_h: float, delay: int, overrides: tuple = ()) -> dict:
    robot = wbc.load_robot("planar4")
    log, hand = cooperative.simulate(
        robot, kind, k_h, delay=delay, cooperative_overrides=dict(overrides) or None
    )
    arrays = log.arrays()
    run = cooperative.energy_and_effort(robot, arrays, hand, delay)
    return run | {"min_damping_per_axis": np.min(arrays["damping"], axis=0)}


def belief(k_h: float, delay: int, overrides: dict = BELIEF) -> dict:
    return _run("scheme", k_h, delay, tuple(sorted(overrides.items())))


@pytest.mark.parametrize("delay", [1, 2])
@pytest.mark.parametrize("k_h", [5000.0, 100000.0])
def test_the_belief_keeps_every_axis_above_the_true_frontier(k_h, delay):
    """Soft and stiff hands, one and two ticks of delay: 0 ticks under ``C_c(true k_h)``
    on every axis, and back to rest (the default is under it on 2500 ticks at 1e5 N/m)."""
    run = belief(k_h, delay)
    assert run["ticks_below_true_frontier"] == 0
    assert np.all(run["min_damping_per_axis"] > run["true_frontier"])
    assert run["energy_final"] < 1e-3 and run["energy_peak"] < 10.0
    if k_h == 100000.0 and delay == 1:
        assert _run("scheme", k_h, delay)["ticks_below_true_frontier"] > 2000  # the default


def test_the_beliefs_energy_is_bounded_where_the_fixed_low_damping_grows():
    low, run = _run("fixed_low", 100000.0, 1), belief(100000.0, 1)
    assert not cooperative.stable(low)  # a limit cycle after the hand stopped
    assert run["energy_final"] < 1e-6 * low["energy_final"]
    assert run["energy_peak"] < 0.1 * low["energy_peak"]


def test_with_one_tick_of_delay_the_hand_works_less_than_against_fixed_high_damping():
    """It pays ``C_s`` at its ceiling (195 N·s/m at 1e5 N/m, 1 tick), not 300 N·s/m: the hand's
    work is under 0.75 × the fixed high damping's (measured 0.69 ×). With two ticks its
    ``C_s`` (326 N·s/m) is above 300, and so is the work: docs/cooperative.md §3."""
    high = _run("fixed_high", 100000.0, 1)
    for k_h in (5000.0, 100000.0):
        assert belief(k_h, 1)["human_work"] < 0.75 * high["human_work"]


def test_a_human_ceiling_covers_human_hands_only():
    """With the ceiling at a plausible human arm (1e4 N/m), a 5e3 N/m hand with two ticks of
    delay is never under its frontier (the default is, on 67 ticks), at the default's cost
    in work; a 2e4 N/m "hand" is above that ceiling and goes under its frontier."""
    human, default = belief(5000.0, 2, HUMAN_CEILING), _run("scheme", 5000.0, 2)
    assert default["ticks_below_true_frontier"] > 0
    assert human["ticks_below_true_frontier"] == 0
    assert human["human_work"] < 1.3 * default["human_work"]
    assert belief(20000.0, 1, HUMAN_CEILING)["ticks_below_true_frontier"] > 0
