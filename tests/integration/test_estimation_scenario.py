"""The observer as the collision scenario's contact sensor, in both plants."""

from __future__ import annotations

import numpy as np
import pytest

import wbc
from wbc.estimation.comparison import (
    STRIKE_WINDOW,
    compare_sensing,
    contact_episodes,
    observer_metrics,
)
from wbc.estimation.sensed import ObserverSensing, SensingConfig
from wbc.scenarios import collision
from wbc.simulation import Plant


def observed_run(robot, placed, name, react, *admittance, plant="pinocchio", **kwargs):
    """``collision.simulate_run`` sensed by the momentum observer (``SensingConfig()``), on the
    paper-fit forearm (the fitted surface this file's bounds were set on)."""
    return collision.simulate_run(
        robot,
        placed,
        name,
        react,
        *admittance,
        plant_kind=plant,
        sensing=SensingConfig(),
        forearm="paper-fit",
        **kwargs,
    )


@pytest.fixture(scope="module")
def setup(planar4):
    return planar4, collision.collision_setup(planar4)


@pytest.mark.parametrize("plant", ["pinocchio", "mujoco"])
def test_observer_sensed_collision_logs_and_reacts(setup, plant):
    robot, placed = setup
    name, react, m_c, c_c = "reaction_1", True, *collision.REACTION_SETS[0]
    fit = "paper-fit"  # the forearm fitted to the paper's 67.78 N (the bounds below)
    ideal = collision.simulate_run(
        robot, placed, name, react, m_c, c_c, after_impact=0.15, plant_kind=plant, forearm=fit
    ).arrays()
    log = observed_run(robot, placed, name, react, m_c, c_c, plant=plant, after_impact=0.15)
    arrays = log.arrays()
    T = len(arrays["t"])
    assert arrays["estimated_force"].shape == (T, 3)
    assert arrays["estimated_link"].shape == (T,) and arrays["detected"].dtype == bool
    assert arrays["contact_force"].shape == (T, 3)
    assert set(np.unique(arrays["estimated_link"][~arrays["detected"]])) <= {-1}
    assert "estimated_force" not in ideal  # ideal sensing keeps its log as it was
    c = compare_sensing(ideal, arrays)
    assert c["false_detections"] == 0
    # Within 10 ms of the true onset with the 5 % mass error, friction and noise (printed: 8 ms
    # on our plant, 2 ms on MuJoCo's stiffer forearm), thanks to the drift test.
    assert c["detection_delay"] <= 0.010 + 1e-9
    # The strike (its first 120 ms) is isolated and located well. The 30 ms after it, at
    # about 5 N, joint 3 spins at 7 rad/s: its residual is then mostly the friction error
    # the estimator believes in (0.2 |q̇| + 0.3 ≈ 1.8 N·m), which the thresholds allow for
    # above the calibration's speeds, so the touch at the joint-3 sphere is put on link 2
    # (printed: right link 80 % / 73 % over the whole 0.15 s; 98 % / 99 % before that
    # allowance, the friction error crossing the threshold of joint 3 for the touch).
    assert c["right_link_share"] > 0.6
    assert c["right_link_share_strike"] > 0.9 and c["point_error_median_strike"] < 0.05
    # The observer does react: far below the no-reaction peak of 67.78 N.
    assert c["observer_peak_force"] < 45.0
    assert log.meta["sensing"] == "observer" and log.meta["observer"]["mass_error"] == 0.05


def test_without_the_drift_test_detection_is_later(setup):
    """The absolute test alone must wait for the contact to cancel the model-error bias."""
    robot, placed = setup
    name, react, m_c, c_c = "reaction_1", True, *collision.REACTION_SETS[0]
    runs = {}
    for baseline in (None, wbc.estimation.DEFAULT_BASELINE_TIME):
        estimator = wbc.EstimatorConfig(mass_error=0.05, baseline_time=baseline)
        runs[baseline] = collision.simulate_run(
            robot,
            placed,
            name,
            react,
            m_c,
            c_c,
            after_impact=0.05,
            sensing=SensingConfig(estimator=estimator),
            forearm="paper-fit",  # the soft fitted surface: its bias cancels slowly
        ).arrays()
    delays = {}
    for baseline, arrays in runs.items():
        onset = int(np.flatnonzero(arrays["contact_force_peak"] > 0.0)[0])
        delays[baseline] = int(np.flatnonzero(arrays["detected"][onset:])[0])
    assert delays[None] > 10 >= delays[wbc.estimation.DEFAULT_BASELINE_TIME]


@pytest.mark.parametrize("error, level", [(0.10, 0.10), (-0.10, 0.10), (0.05, 0.05), (-0.05, 0.05)])
def test_free_motion_of_the_collision_task_raises_no_detection(setup, error, level):
    """The collision run's arm motion, no forearm: with ±5/±10 % model masses, nothing."""
    robot, placed = setup
    sensing = ObserverSensing(
        robot, SensingConfig(mass_error=error, estimator=wbc.EstimatorConfig(mass_error=level))
    )
    plant = Plant(robot, collision.START_Q, collision.initial_velocity(robot, "kkt"))
    controller = collision.collision_controller(robot, "kkt", True)
    sensing.start(plant.q, plant.qdot)
    for _ in range(300):
        cmd = controller.step(
            plant.q,
            plant.qdot,
            contacts=sensing.contacts(),
            task_velocity=collision.TASK_VELOCITY,
        )
        tick = plant.advance(cmd.qdot, 1e-3)
        estimate = sensing.after_tick(tick.tau_mean, None, plant.q, plant.qdot)
        assert not estimate.detected


@pytest.mark.parametrize("plant", ["pinocchio", "mujoco"])
def test_the_no_reaction_run_raises_no_false_detection(setup, plant):
    """The whole no-reaction run (2 s past the impact): the arm, pushed on out of reach,
    stretches out and rests. Before the controller damped singular configurations it
    chattered there, the servo whipped the joints to 29 rad/s and the observer took that for
    contacts (2 false detections on our plant, 3 on MuJoCo)."""
    robot, placed = setup
    log = observed_run(robot, placed, "no_reaction", False, plant=plant)
    arrays = log.arrays()
    assert observer_metrics(arrays)["false_detections"] == 0
    after = arrays["t"] > arrays["t"][-1] - 0.5  # the last 0.5 s: stretched, at rest
    assert np.abs(arrays["qdot"][after]).max() < 1.0
    assert np.abs(np.diff(arrays["qdot_cmd"], axis=0)).max() < 2.0


def test_the_panda_releasing_a_light_touch_raises_no_false_detection():
    """The Panda's reaction 2 on MuJoCo (the whole run): a light touch the absolute test
    missed rests on the arm when a detection freezes the drift baseline; the touch ends, the
    arm speeds up, and against the stale baseline the slowing arm read as new contacts (4
    false detections, 1.111–1.142 s) until the baseline restarted where a detection ends."""
    pytest.importorskip("mujoco")
    robot = collision.load_arm("panda")
    placed = collision.collision_setup(robot, plant="mujoco")
    name, react, m_c, c_c = "reaction_2", True, *collision.REACTION_SETS[1]
    log = observed_run(robot, placed, name, react, m_c, c_c, plant="mujoco")
    assert observer_metrics(log.arrays())["false_detections"] == 0


@pytest.mark.parametrize(
    ("plant", "name"), [("pinocchio", "reaction_1"), ("mujoco", "no_reaction")]
)
def test_the_panda_runs_that_raised_false_detections_after_a_detection_ended(plant, name):
    """The two false detections the Panda's `collision --sensing observer` printed, each just
    after a detection ended (whole runs, paper-fit forearm):

    * reaction 1 on our plant, 0.800 s: the saturated joint 3 reversed from −3 to +3 rad/s
      at a constant 87 N·m; the estimator's friction error (it compensates a friction the
      plant lacks) moved 1.7 N·m against a drift threshold that only followed the torque;
    * no reaction on MuJoCo, 1.435 s: the detection ended with 2.6 N still on the arm, and
      the rest of the fading contact read, against the restarted baseline, as a new one.

    Both are gone: the drift thresholds follow the friction error's change and the
    baseline restarts with a release allowance (wbc.estimation.drift). Detection stays
    within 10 ms of the onset."""
    if plant == "mujoco":
        pytest.importorskip("mujoco")
    robot = collision.load_arm("panda")
    placed = collision.collision_setup(robot, plant=plant)
    react = name != "no_reaction"
    m_c, c_c = collision.REACTION_SETS[0] if react else (1.0, 100.0)
    log = observed_run(robot, placed, name, react, m_c, c_c, plant=plant)
    metrics = observer_metrics(log.arrays())
    assert metrics["false_detections"] == 0
    assert metrics["detection_delay"] <= 0.010 + 1e-9


@pytest.mark.parametrize(
    ("robot_name", "name", "mass_error", "after"),
    [
        ("planar4", "no_reaction", 0.05, 0.1),
        ("planar4", "reaction_1", -0.02, 0.08),
        ("planar4", "reaction_1", 0.0, 0.85),
        ("panda", "no_reaction", 0.05, 0.05),
    ],
)
def test_the_default_forearm_runs_that_raised_false_detections_on_mujoco(
    robot_name, name, mass_error, after
):
    """The four false detections `collision --sensing observer --plant mujoco [--robot
    panda --quick]` printed with the default forearm (ISO/TS 15066, predicted), each run
    only as long as it took to make its false detection:

    * planar no reaction (0.184 s), planar reaction 1 with −2 % masses (0.164 s) and the
      Panda's no reaction (0.104 s): the stiff forearm bounces, a detection ends with the
      touch still fading, and against a baseline frozen at a restart's level the way back
      to the model error read as a contact of the opposite sign. The release allowance now
      spans the model-error band (wbc.estimation.drift);
    * planar reaction 1 with exact masses (0.924 s): the task resumed at full speed, the
      saturated servo whipped joint 3 to 9.4 rad/s, and the friction error the estimator
      believes in (2.1 N·m) crossed ε_0 (2.06 N·m), calibrated up to 3.14 rad/s. The
      thresholds now grow with the speed above the calibration's (wbc.estimation.estimator).

    No false detection, detection within 10 ms."""
    pytest.importorskip("mujoco")
    robot = collision.load_arm(robot_name)
    placed = collision.collision_setup(robot, plant="mujoco")
    react = name != "no_reaction"
    m_c, c_c = collision.REACTION_SETS[0] if react else (1.0, 100.0)
    sensing = SensingConfig(
        mass_error=mass_error, estimator=wbc.EstimatorConfig(mass_error=abs(mass_error))
    )
    arrays = collision.simulate_run(
        robot,
        placed,
        name,
        react,
        m_c,
        c_c,
        after_impact=after,
        plant_kind="mujoco",
        sensing=sensing,
        forearm="iso",
    ).arrays()
    metrics = observer_metrics(arrays)
    assert metrics["false_detections"] == 0
    assert metrics["detection_delay"] <= 0.010 + 1e-9


def test_the_strike_is_measured_apart_from_a_lingering_contact():
    """A strike isolated right, then a light contact put on the wrong link for longer: the
    whole-run share is low, the strike's (its first STRIKE_WINDOW) is not."""
    n = 400
    t = np.arange(n) * 1e-3
    point = np.tile([0.5, 0.2, 0.0], (n, 1))
    force = np.tile([10.0, 0.0, 0.0], (n, 1))
    touching = (t >= 0.05) & (t < 0.35)
    arrays = {
        "t": t,
        "contact_force_peak": np.where(touching, 10.0, 0.0),
        "contact_force": np.where(touching[:, None], force, 0.0),
        "contact_link": np.where(touching, 2, 0),
        "contact_point": np.where(touching[:, None], point, np.nan),
        "detected": touching,
        "estimated_link": np.where(touching, 2, -1),
        "estimated_point": np.where(touching[:, None], point, np.nan),
        "estimated_force": np.where(touching[:, None], force, 0.0),
    }
    late = t >= 0.05 + STRIKE_WINDOW + 0.01
    arrays["estimated_link"][late & touching] = 1
    arrays["estimated_point"][late & touching] = [0.1, 0.0, 0.0]
    m = observer_metrics(arrays)
    assert m["right_link_share_strike"] == 1.0 and m["point_error_median_strike"] == 0.0
    assert m["right_link_share"] < 0.5 and m["point_error_median"] > 0.4
    assert m["ticks_detected_in_strike"] == round(STRIKE_WINDOW * 1e3) + 1


def test_contact_episodes_and_restrikes():
    t = np.arange(100) * 1e-3
    peak = np.zeros(100)
    peak[10:20] = 5.0
    peak[25:27] = 1.0  # 5 ms gap: the same episode
    peak[60:70] = 8.0  # a re-strike
    assert contact_episodes(t, peak) == [(10, 26), (60, 69)]


def test_sensing_is_collision_only_and_ideal_by_default(tmp_path, capsys):
    from wbc.cli import main

    # A CLI usage error: one line, exit code 2, before anything runs or is written.
    out = tmp_path / "out"
    code = main(
        [
            "reproduce",
            "autonomous",
            "--sensing",
            "observer",
            "--quick",
            "--no-progress",
            "--out",
            str(out),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "collision only" in err[0]
    assert not out.exists()
    with pytest.raises(ValueError, match="unknown sensing"):
        collision.reproduce(tmp_path, sensing="skin")


def test_reproduce_collision_with_observer_sensing_end_to_end(tmp_path, capsys):
    """The command as users type it: the three Fig. 6 runs again, observer-sensed."""
    from wbc.cli import main

    code = main(
        [
            "reproduce",
            "collision",
            "--sensing",
            "observer",
            "--quick",
            "--no-progress",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    folder = tmp_path / "collision"
    for name in ("no_reaction", "reaction_1", "reaction_2"):
        assert (folder / f"{name}_observer.npz").is_file()
    assert not (folder / "reaction_1_clip_observer.npz").exists()  # only Fig. 6's runs
    assert "observer, reaction 1: detection delay (ms)" in printed
