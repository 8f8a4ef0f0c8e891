"""The MuJoCo plant: the same servo and the same free motion as our plant, MJCF loading (the
scenarios on it, closed loop: tests/integration/test_mujoco_scenarios.py)."""

import numpy as np
import pytest

import wbc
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
