"""Robustness of the collision claims: sensing noise and floor, control period, plant step."""

from __future__ import annotations

import pytest

from wbc.scenarios import collision
from wbc.scenarios import robustness as rb

#: The reaction peaks' bound against the unreacted one, per forearm: the fitted forearm's
#: claim (the paper's: "considerably lower"), and the predicted forearm's (lower at all; its
#: reactions stay far above 50 N, docs/collision.md).
REACTION_RATIO = {"paper-fit": 0.5, "iso": 1.0}


@pytest.fixture(scope="module")
def setup():
    robot = collision.load_arm("planar4")
    return robot, collision.collision_setup(robot)


@pytest.fixture(scope="module", params=rb.FOREARMS)
def forearm(request):
    return request.param


@pytest.fixture(scope="module")
def noise(setup, forearm):
    robot, placed = setup
    return rb.noise_study(robot, placed, "pinocchio", "kkt", seeds=(0,), forearm=forearm)


@pytest.fixture(scope="module")
def convergence(setup, forearm):
    robot, placed = setup
    return rb.convergence(robot, placed, "pinocchio", "kkt", forearm=forearm)


@pytest.fixture(scope="module")
def sweep(setup, forearm):
    robot, placed = setup
    return rb.period_sweep(robot, placed, "pinocchio", "kkt", forearm=forearm)


def test_both_forearms_run_the_predicted_one_first():
    assert rb.FOREARMS == ("iso", "paper-fit")
    assert rb.forearm_label("iso") == "ISO forearm"
    assert rb.forearm_label("paper-fit") == "paper-fit forearm, fitted to the paper's 67.78 N"


def test_sensing_floor_rule():
    sigma = rb.filtered_noise_std(0.5, 200.0, 0.001)
    assert 0.3 < sigma < 0.45  # the low-pass keeps ~3/4 of the 0.5 N
    assert rb.sensing_floor(0.5) == pytest.approx(rb.FLOOR_SIGMAS * sigma)
    assert rb.sensing_floor(0.0) == 1.0  # never under the controller's default onset
    assert rb.sensing_floor(0.5, sigmas=3.0) < rb.sensing_floor(0.5)
    with pytest.raises(ValueError):
        rb.sensing_floor(-0.1)


def test_noise_sets_off_false_reactions_and_the_floor_stops_them(noise):
    # Default levels (0.5 N report, 1 N onset): the reaction engages on noise before impact.
    assert noise["default"]["false_reactions_before_impact"][0] >= 1
    # Above the floor no reaction starts without a true contact ...
    assert noise["floor"]["false_reactions"] == [0]
    # ... and the impact is still met and reacted to like with ideal sensing.
    ideal = noise["ideal"]["peak_force"]
    assert ideal > 5.0
    assert noise["floor"]["peak_force"][0] == pytest.approx(ideal, rel=0.25)


def test_plant_integrator_converged(convergence):
    for name, c in convergence.items():
        assert c["relative_change"] < rb.CONVERGENCE_TOLERANCE, name


def test_control_period_sweep_keeps_the_reaction(sweep, forearm):
    assert list(sweep) == ["1 ms", "2 ms", "4 ms"]
    ratio = REACTION_RATIO[forearm]
    for period, peaks in sweep.items():
        assert peaks["reaction_1"] < ratio * peaks["no_reaction"], period
        assert peaks["reaction_2"] < ratio * peaks["no_reaction"], period
    base = sweep["1 ms"]["reaction_1"]
    assert all(abs(p["reaction_1"] - base) < 0.1 * base for p in sweep.values())


def test_every_row_names_its_plant_and_forearm(forearm, noise, sweep, convergence):
    label = rb.forearm_label(forearm)
    study = {"forearm": label, "noise": noise, "period_sweep": sweep, "convergence": convergence}
    summary = {
        "plant": "pinocchio",
        "forearms": {forearm: study, "other": dict(study, forearm="other forearm")},
        "convergence_tolerance": rb.CONVERGENCE_TOLERANCE,
    }
    rows = rb.table_rows(summary)
    each = 4 + len(sweep) + len(convergence)
    assert len(rows) == 2 * each
    assert all(r.quantity.startswith(f"[pinocchio · {label}]") for r in rows[:each])
    assert all(r.quantity.startswith("[pinocchio · other forearm]") for r in rows[each:])
    # The plant-step tolerance is the project's bound, not the paper's words (issue 13).
    steps = [r for r in rows if "plant dt" in r.quantity]
    assert steps and all(r.paper == "—" and r.target.startswith("moves <") for r in steps)
