"""The reaction strategies after a sensorless detection (``wbc reproduce reflexes``)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.estimation.comparison import contact_episodes, observer_metrics
from wbc.estimation.sensed import ObserverSensing
from wbc.scenarios import collision, reflex_policy, reflexes


@pytest.fixture(scope="module")
def runs(planar4):
    robot = planar4
    setup = collision.collision_setup(robot)
    out = {
        s: reflexes.simulate_strategy(robot, setup, s, after_impact=0.2)
        for s in reflexes.STRATEGIES
    }
    return robot, setup, out


def test_every_strategy_detects_and_softens_the_first_strike(runs):
    robot, setup, out = runs
    for strategy, (log, policy) in out.items():
        arrays = log.arrays()
        first, last = contact_episodes(arrays["t"], arrays["contact_force_peak"])[0]
        assert arrays["contact_force_peak"][first : last + 1].max() < 60.0, strategy
        assert arrays["detected"].any(), strategy
        # No detection without a touch (the whole runs: test_no_false_detection_in_the_...).
        assert observer_metrics(arrays)["false_detections"] == 0, strategy
        if policy is not None:  # 8 ms printed (the drift test), within the 10 ms goal
            assert policy.detected_at - arrays["t"][first] <= 0.010 + 1e-9


def test_reflexes_run_on_the_panda():
    """The Panda's collision set-up (link 5 into the forearm, fitted capsules, gravity on)."""
    robot = collision.load_arm("panda")
    setup = collision.collision_setup(robot)
    log, _ = reflexes.simulate_strategy(robot, setup, "scheme", after_impact=0.2)
    arrays = log.arrays()
    first, last = contact_episodes(arrays["t"], arrays["contact_force_peak"])[0]
    detected = first + int(np.flatnonzero(arrays["detected"][first:])[0])
    assert arrays["t"][detected] - arrays["t"][first] <= 0.010 + 1e-9
    # 25.1 N printed; the Panda's unreacted strike is 62.9 N on this plant.
    assert arrays["contact_force_peak"][first : last + 1].max() < 45.0
    assert log.meta["task_velocity"] == [0.0, 1.5, 0.0]


@pytest.mark.parametrize("strategy", ["scheme", "stop"])
def test_reflexes_run_on_the_mujoco_plant(strategy):
    """``wbc reproduce reflexes --plant mujoco``: detected within 10 ms (2 ms printed), and
    the paper's scheme keeps the first strike well under the 67.78 N of no reaction."""
    pytest.importorskip("mujoco")
    robot = wbc.load_robot("planar4")
    setup = collision.collision_setup(robot, plant="mujoco")
    log, _ = reflexes.simulate_strategy(robot, setup, strategy, plant="mujoco", after_impact=0.2)
    arrays = log.arrays()
    assert log.meta["plant"] == "mujoco"
    first, last = contact_episodes(arrays["t"], arrays["contact_force_peak"])[0]
    detected = first + int(np.flatnonzero(arrays["detected"][first:])[0])
    assert arrays["t"][detected] - arrays["t"][first] <= 0.010 + 1e-9
    peak = arrays["contact_force_peak"][first : last + 1].max()
    assert peak < (45.0 if strategy == "scheme" else 67.78)


def test_stop_holds_still_after_detection(runs):
    _, _, out = runs
    log, policy = out["stop"]
    arrays = log.arrays()
    k = int(round(policy.detected_at / 1e-3))
    assert np.all(arrays["qdot_cmd"][k + 1 :] == 0.0)
    assert np.isnan(policy.resumed_at)


def test_torque_mode_through_the_velocity_servo_applies_the_torque():
    """``q̇_cmd = q̇ + (K_v M)⁻¹(τ_d − h)``: the servo's ``M K_v (q̇_cmd − q̇) + h`` is ``τ_d``."""
    robot = wbc.load_robot("panda")
    policy = reflexes.ReflexPolicy(
        robot,
        "reflex_torque",
        ObserverSensing(robot),
        collision.collision_controller(robot, "kkt", False),
        150.0,
    )
    rng = np.random.default_rng(0)
    q, qdot, tau = pin.randomConfiguration(robot.model), rng.normal(size=7), rng.normal(size=7)
    cmd = policy.torque_command(q, qdot, tau)
    model = policy.model
    data = model.createData()
    applied = pin.rnea(model, data, q, qdot, 150.0 * (cmd - qdot))
    assert np.allclose(applied, tau, atol=1e-9)


def test_unknown_strategy_and_robot(runs):
    robot, setup, _ = runs
    with pytest.raises(ValueError, match="unknown strategy"):
        reflexes.simulate_strategy(robot, setup, "pray")
    with pytest.raises(ValueError, match="planar4"):
        reflexes.reproduce(None, robot_name="ur5")


@pytest.mark.parametrize(
    ("robot_name", "plant"),
    [("planar4", "pinocchio"), ("planar4", "mujoco"), ("panda", "pinocchio")],
)
def test_the_joint_admittance_reflex_stays_within_the_drives_and_raises_no_false_detection(
    robot_name, plant
):
    """The whole shipped run (1 s after the impact, re-strikes included).

    Commanding the raw admittance state and restarting the task as a step saturated the
    computed-torque servo and whipped joints 3-4 to 41 rad/s (237 N on our plant), which
    raised false detections (1 on our plant, 2 on MuJoCo, 1 on the Panda). Shaped by the
    drives' limits the arm stays near its velocity limits and nothing is detected untouched.
    """
    if plant == "mujoco":
        pytest.importorskip("mujoco")
    robot = collision.load_arm(robot_name)
    setup = collision.collision_setup(robot, plant=plant)
    log, _ = reflexes.simulate_strategy(robot, setup, "admittance_reflex", plant=plant)
    arrays = log.arrays()
    assert observer_metrics(arrays)["false_detections"] == 0
    # The plant cannot hold the limits exactly while the contact pushes (4.2 rad/s printed
    # on our plant against a 6-8 rad/s limit).
    assert np.all(np.abs(arrays["qdot"]) <= 1.1 * robot.velocity_limit)
    # 33.7 / 23.8 / 31.4 N printed; the first version struck at 237.3 / 97.0 / 32.1 N.
    assert arrays["contact_force_peak"].max() < 45.0


@settings(max_examples=60, derandomize=True, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.floats(0.01, 100.0),
)
def test_drive_feasible_command_is_the_largest_step_within_the_effort_limits(seed, size):
    """``q̇ + s Δ``: on the segment to the command, the servo torque within the limits, and
    ``s`` as large as that allows (some joint at its limit, or the whole step)."""
    rng = np.random.default_rng(seed)
    n, gain = 4, 150.0
    A = rng.normal(size=(n, n))
    M = A @ A.T + 0.1 * np.eye(n)
    limit = rng.uniform(5.0, 150.0, n)
    h = rng.uniform(-0.5, 0.5, n) * limit
    qdot, target = rng.normal(size=n), size * rng.normal(size=n)
    cmd = reflex_policy.drive_feasible_command(M, h, qdot, target, gain, limit)
    step = target - qdot
    s = float((cmd - qdot) @ step / (step @ step))
    assert -1e-12 <= s <= 1.0 + 1e-12
    assert np.allclose(cmd, qdot + s * step)
    torque = M @ (gain * (cmd - qdot)) + h
    assert np.all(np.abs(torque) <= limit * (1 + 1e-9))
    if s < 1.0 - 1e-9:
        assert np.any(np.isclose(np.abs(torque), limit, rtol=1e-9))


def test_the_reflex_velocity_keeps_its_direction_within_the_speed_limits():
    limit = np.array([6.0, 6.0, 8.0, 8.0])
    qdot = np.array([12.0, -3.0, 4.0, 0.0])
    scaled = reflex_policy.within_speed_limit(qdot, limit)
    assert np.allclose(scaled, qdot / 2.0)
    slow = np.array([1.0, -1.0, 2.0, 0.5])
    assert np.array_equal(reflex_policy.within_speed_limit(slow, limit), slow)
