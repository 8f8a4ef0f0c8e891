"""A Panda collision with a 3-D contact on a 6-D task, in both plants: reaction lowers the peak."""

from __future__ import annotations

import pytest

from wbc.scenarios import panda_collision as pc


@pytest.fixture(scope="module")
def setup():
    robot = pc.load_panda()
    obstacle, speed = pc.place_forearm(robot)
    return robot, obstacle, speed


CASES = [(p, m) for m in ("kkt", "proxsuite") for p in ("pinocchio", "mujoco")]


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"{c[0]}-{c[1]}")
def run(request, setup):
    plant, method = request.param
    if plant == "mujoco":
        pytest.importorskip("mujoco")
    robot, obstacle, _ = setup
    return method, pc.run_all(robot, obstacle, plant, method)[0]


@pytest.fixture
def metrics(run):
    return run[1]


def test_the_task_is_six_dimensional_and_the_contact_three(setup, metrics):
    robot, _, speed = setup
    assert robot.m == 6
    assert speed > 0.2  # the forearm is struck, not brushed
    for name in ("reaction_1", "reaction_2"):
        assert metrics[name]["contact_axes"] == [0, 1, 2]


def test_the_forearm_link_strikes_first(metrics):
    for name in ("no_reaction", "reaction_1", "reaction_2"):
        assert metrics[name]["first_contact_link"] == pc.CONTACT_LINK, name


def test_reaction_lowers_the_peak(metrics):
    none = metrics["no_reaction"]["peak_force"]
    assert none > 30.0  # a real impact with the predicted 40 N/mm forearm
    for name in ("reaction_1", "reaction_2"):
        assert metrics[name]["peak_force"] < 0.95 * none, name


def test_the_admittance_is_met_where_the_joint_limits_allow(run):
    method, metrics = run
    for name in ("reaction_1", "reaction_2"):
        r = metrics[name]
        assert r["contact_ticks"] > 50, name
        # On ticks the solve did not scale into the joint bounds, Eq. 41 meets ṗ_c ...
        assert r["admittance_residual"] < 1e-6, name
        assert r["admittance_model_error"] < 1e-9, name
        if method == "proxsuite":
            # ... and the QP keeps the contact within the bounds on every tick (the task
            # gives way); the closed form scales the whole command instead (counted).
            assert r["limited_ticks"] == 0, name
