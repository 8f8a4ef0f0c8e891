"""The MuJoCo plant in closed loop: same servo, same free motion, a reaction that helps."""

import re

import numpy as np
import pytest

import wbc
from wbc.cli import main
from wbc.scenarios import autonomous, collision
from wbc.simulation import Capsule, HuntCrossley, Obstacle, PlantConfig, make_plant

Q0 = np.array([0.3, 0.5, -0.2, 0.4])
#: Free motion: both plants integrate the same servo with the same semi-implicit Euler step,
#: MuJoCo's M and h equal Pinocchio's to rounding, so the trajectories agree to rounding too.
FREE_MOTION_TOLERANCE = 1e-9  # rad


def test_servo_tracks_and_saturates_at_urdf_limits(planar4):
    plant = make_plant("mujoco", planar4, Q0)
    cmd = np.array([1.0, -1.0, 0.5, 0.2])
    for _ in range(100):
        tick = plant.advance(cmd, 1e-3)
    assert np.allclose(plant.qdot, cmd, atol=1e-6)
    assert not tick.tau_saturated.any()
    assert np.array_equal(plant.joint_torque, tick.tau)
    hard = make_plant("mujoco", planar4, Q0, config=PlantConfig(servo_gain=5000.0))
    tick = hard.advance(np.array([6.0, -6.0, 8.0, -8.0]), 1e-3)
    assert tick.tau_saturated.all()
    assert np.allclose(np.abs(tick.tau), planar4.effort_limit)


def test_rk4_is_refused(planar4):
    with pytest.raises(ValueError, match="symplectic_euler"):
        make_plant("mujoco", planar4, Q0, config=PlantConfig(integrator="rk4"))


def test_obstacle_exists_only_in_its_time_window(planar4):
    data = planar4.model.createData()
    import pinocchio as pin

    pin.framesForwardKinematics(planar4.model, data, Q0)
    tip = data.oMi[3].translation  # end of link 2
    wall = Obstacle(
        "wall",
        Capsule(tip + [0.06, 0, -0.1], tip + [0.06, 0, 0.1], 0.04),
        HuntCrossley(1e4),
        active_from=0.005,
    )
    plant = make_plant("mujoco", planar4, Q0, obstacles=[wall])
    early = plant.advance(np.zeros(4), 1e-3)
    for _ in range(5):
        late = plant.advance(np.zeros(4), 1e-3)
    assert early.link_forces == () and early.contact_force_peak == 0.0
    assert late.link_forces and late.contact_force_peak > 1.0


def _compare_until_contact(a: dict, b: dict) -> tuple[int, float]:
    touching = np.flatnonzero((a["contact_force_peak"] > 0) | (b["contact_force_peak"] > 0))
    first = int(touching[0]) if touching.size else len(a["t"])
    return first, float(np.max(np.abs(a["q"][:first] - b["q"][:first])))


def test_free_motion_is_the_same_in_both_plants_until_first_contact(planar4):
    setup = collision.collision_setup(planar4)
    logs = {
        kind: collision.simulate_run(
            planar4, setup, "no_reaction", False, after_impact=0.05, plant_kind=kind
        ).arrays()
        for kind in ("pinocchio", "mujoco")
    }
    first, gap = _compare_until_contact(logs["pinocchio"], logs["mujoco"])
    assert first > 100  # ~0.1 s of free motion before the forearm
    assert gap <= FREE_MOTION_TOLERANCE
    # ...and contact is where the plants part: the contact laws differ.
    after = np.abs(logs["pinocchio"]["q"][first + 20] - logs["mujoco"]["q"][first + 20]).max()
    assert after > 1e3 * FREE_MOTION_TOLERANCE


def test_panda_free_motion_under_gravity_is_the_same_in_both_plants():
    panda = autonomous.load("panda")
    logs = [
        autonomous.simulate_motion(panda, 0.4, plant_kind=kind)[0].arrays()
        for kind in ("pinocchio", "mujoco")
    ]
    assert np.abs(logs[0]["qdot"]).max() > 0.05  # it moves
    assert np.abs(logs[0]["q"] - logs[1]["q"]).max() <= FREE_MOTION_TOLERANCE
    assert np.abs(logs[0]["tau"] - logs[1]["tau"]).max() <= 1e-6  # N·m, gravity included


def test_reaction_lowers_the_peak_in_mujoco(planar4):
    setup = collision.collision_setup(planar4, plant="mujoco")
    peaks = {}
    for name, react, (m_c, c_c) in (
        ("no_reaction", False, (1.0, 100.0)),
        ("reaction_1", True, collision.REACTION_SETS[0]),
    ):
        log = collision.simulate_run(
            planar4,
            setup,
            name,
            react,
            m_c,
            c_c,
            after_impact=0.12,
            plant_kind="mujoco",
            forearm="paper-fit",
        )
        peaks[name] = collision.run_metrics(log.arrays())["peak_force"]
    # The fitted surface gives the paper's unreacted peak, and reacting takes off over half.
    assert peaks["no_reaction"] == pytest.approx(collision.PAPER_PEAK_NO_REACTION, rel=0.03)
    assert peaks["reaction_1"] < 0.5 * peaks["no_reaction"]
    assert peaks["reaction_1"] < collision.PAIN_THRESHOLD


def _table(out: str) -> list[list[str]]:
    rows = [line for line in out.splitlines() if line.startswith("| ")]
    return [[c.strip() for c in re.split(r"\s\|\s", row.strip("| "))] for row in rows]


@pytest.mark.parametrize("run", ["reaction_1", "reaction_2"])
def test_no_restrike_in_mujoco_with_the_default_release_rule(planar4, run):
    """After the first contact has ended no later force exceeds min(50, max(peak, 10)) N."""
    setup = collision.collision_setup(planar4, plant="mujoco")
    m_c, c_c = collision.REACTION_SETS[int(run[-1]) - 1]
    log = collision.simulate_run(
        planar4, setup, run, True, m_c, c_c, plant_kind="mujoco", forearm="paper-fit"
    )
    r = collision.run_metrics(log.arrays(), planar4)
    assert r["logged_after_impact"] >= 2.0 - 1e-9
    assert r["first_contact_end"] < r["impact_time"] + 1.0
    limit = min(50.0, max(r["first_peak_force"], 10.0))
    assert r["restrike_force"] <= limit, f"{r['restrike_force']:.1f} N > {limit:.1f} N"


def test_reproduce_collision_prints_the_same_table_on_both_plants(tmp_path, capsys):
    tables = {}
    for kind in ("pinocchio", "mujoco"):
        code = main(
            [
                "reproduce",
                "collision",
                "--plant",
                kind,
                "--quick",
                "--no-progress",
                "--out",
                str(tmp_path / kind),
            ]
        )
        assert code == 0
        tables[kind] = _table(capsys.readouterr().out)
    # Every row names its plant: "[planar4, mujoco, iso] ..."; the rest is the same.
    quantities = {
        k: [row[0].replace(f", {k}, ", ", PLANT, ") for row in t] for k, t in tables.items()
    }
    assert quantities["pinocchio"] == quantities["mujoco"]
    assert all("PLANT" in q for q in quantities["mujoco"][1:])
    assert len(quantities["mujoco"]) == 18  # header + 17 rows (bound, re-strike, clip, saturation)
    import json

    summary = json.loads((tmp_path / "mujoco" / "collision" / "summary.json").read_text())
    assert summary["plant"] == "mujoco"


def test_an_mjcf_robot_is_loaded_by_pinocchio_and_simulated_as_is(planar4, tmp_path):
    from wbc.simulation.mjcf import robot_mjcf

    # A user's file: our generated arm plus a position actuator of their own on joint 1.
    text = robot_mjcf(planar4).replace(
        "</mujoco>", '<actuator><position joint="joint1" kp="500"/></actuator>\n</mujoco>'
    )
    path = tmp_path / "my_arm.xml"
    path.write_text(text)
    robot = wbc.load_robot(path)
    assert (robot.nv, robot.kind, robot.ee_frame) == (4, "planar", "ee")
    plant = make_plant("mujoco", robot, Q0)
    assert plant.mjcf_path == path  # the file itself, not a regenerated one
    # The generated file carries the URDF's limits (position, velocity, effort) back.
    assert np.array_equal(robot.effort_limit, planar4.effort_limit)
    assert np.array_equal(robot.velocity_limit, planar4.velocity_limit)
    reference = make_plant("pinocchio", robot, Q0)
    cmd = np.array([1.0, -1.0, 0.5, 0.2])
    for _ in range(100):
        plant.advance(cmd, 1e-3)
        reference.advance(cmd, 1e-3)
    # MuJoCo's own actuators are off: the servo alone drives the arm, as in our plant.
    assert np.abs(plant.q - reference.q).max() <= FREE_MOTION_TOLERANCE
    assert np.allclose(plant.qdot, cmd, atol=1e-6)


def test_a_broken_mjcf_file_is_a_clear_error(tmp_path):
    path = tmp_path / "broken.xml"
    path.write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(ValueError, match="MJCF"):
        wbc.load_robot(path)


@pytest.mark.parametrize("kind", ["pinocchio", "mujoco"])
def test_panda_collision_reaction_lowers_the_peak_in_both_plants(kind):
    panda = collision.load_arm("panda")
    setup = collision.collision_setup(panda, plant=kind)
    assert setup.impact_time > 0.05  # the forearm is placed ahead, not on the arm
    peaks = {}
    for name, react, (m_c, c_c) in (
        ("no_reaction", False, (1.0, 100.0)),
        ("reaction_2", True, collision.REACTION_SETS[1]),
    ):
        log = collision.simulate_run(
            panda,
            setup,
            name,
            react,
            m_c,
            c_c,
            after_impact=0.1,
            plant_kind=kind,
            forearm="paper-fit",
        )
        arrays = log.arrays()
        assert log.meta["link_shape"] == "fitted"
        peaks[name] = collision.run_metrics(arrays)["peak_force"]
    assert peaks["no_reaction"] > 40.0  # a real strike under gravity, on fitted capsules
    assert peaks["reaction_2"] < 0.5 * peaks["no_reaction"]


def test_contact_free_scenarios_print_the_same_table_on_both_plants(tmp_path, capsys):
    """``resume`` holds the EE by a spring (the EE-force path) and never touches an obstacle:
    both plants must print the very same numbers."""
    tables = {}
    for kind in ("pinocchio", "mujoco"):
        assert (
            main(
                [
                    "reproduce",
                    "resume",
                    "--plant",
                    kind,
                    "--quick",
                    "--no-progress",
                    "--out",
                    str(tmp_path / kind),
                ]
            )
            == 0
        )
        tables[kind] = _table(capsys.readouterr().out)
    # Every column but the set-up, which names the plant.
    same = {kind: [row[:4] for row in rows] for kind, rows in tables.items()}
    assert same["pinocchio"] == same["mujoco"]
