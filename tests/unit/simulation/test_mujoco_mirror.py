"""Mirror tests: the generated MuJoCo model is the Pinocchio model, and its contact reports
are MuJoCo's own constraint forces (sign and frame)."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.kinematics import point_linear_jacobian
from wbc.simulation import Capsule, HuntCrossley, Obstacle, PlantConfig
from wbc.simulation.mujoco_plant import MujocoPlant

ROBOTS = {name: wbc.load_robot(name) for name in ("planar4", "panda")}
SETTINGS = settings(max_examples=25, derandomize=True, deadline=None)
unit = st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7).map(np.array)


def _q(robot: wbc.Robot, u: np.ndarray) -> np.ndarray:
    lo, hi = robot.position_lower, robot.position_upper
    return lo + (hi - lo) * (0.05 + 0.9 * u[: robot.nv])


def _plant(
    robot: wbc.Robot,
    q: np.ndarray,
    v: np.ndarray | None = None,
    obstacles=(),
    shape: str = "joints",
):
    return MujocoPlant(robot, q, v, PlantConfig(link_shape=shape), obstacles=obstacles)


@pytest.mark.parametrize("name", list(ROBOTS))
@given(u=unit)
@SETTINGS
def test_forward_kinematics_mirror_pinocchio(name, u):
    robot = ROBOTS[name]
    q = _q(robot, u)
    plant = _plant(robot, q)
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q)
    for j in range(1, model.njoints):
        body = plant.model.jnt_bodyid[
            mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_JOINT, model.names[j])
        ]
        assert np.abs(plant.data.xpos[body] - data.oMi[j].translation).max() <= 1e-9
        assert np.abs(plant.data.xmat[body].reshape(3, 3) - data.oMi[j].rotation).max() <= 1e-9
    site = mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_SITE, robot.ee_frame)
    ee = data.oMf[model.getFrameId(robot.ee_frame)].translation
    assert np.abs(plant.data.site_xpos[site] - ee).max() <= 1e-9


@pytest.mark.parametrize("name", list(ROBOTS))
@given(u=unit, w=unit)
@SETTINGS
def test_mass_matrix_and_bias_forces_mirror_pinocchio(name, u, w):
    robot = ROBOTS[name]
    q, v = _q(robot, u), 4.0 * (w[: robot.nv] - 0.5)
    plant = _plant(robot, q, v)
    M = np.zeros((plant.model.nv, plant.model.nv))
    mujoco.mj_fullM(plant.model, plant.data, M)
    model = pin.Model(robot.model)
    model.gravity.linear = plant.model.opt.gravity.copy()
    data = model.createData()
    M_pin = pin.crba(model, data, q)
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    assert np.abs(M - M_pin).max() <= 1e-9
    assert np.abs(plant.data.qfrc_bias - pin.nle(model, data, q, v)).max() <= 1e-9
    if name == "panda":  # gravity is on: the comparison is not a trivial zero
        assert np.abs(plant.data.qfrc_bias).max() > 1.0


def _touching_obstacle(
    robot: wbc.Robot, q: np.ndarray, link: int, s: float, angle: float, shape: str = "joints"
) -> Obstacle:
    """A fixed 4 cm capsule whose axis is 1 cm inside a point on ``link``'s capsule."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    geometry = PlantConfig(link_shape=shape).link_geometry(robot)
    a, b = geometry.segments(data)[link - 1]
    reach = geometry.radii[link - 1] + 0.04 - 0.01
    p = a + s * (b - a)
    axis = (b - a) / np.linalg.norm(b - a)
    side = np.cross(axis, [0.0, 0.0, 1.0])
    if np.linalg.norm(side) < 1e-6:
        side = np.cross(axis, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    normal = np.cos(angle) * side + np.sin(angle) * np.cross(axis, side)
    centre = p + reach * normal
    # The obstacle's axis crosses the link's at right angles: one contact point.
    other = np.cross(axis, normal)
    return Obstacle(
        "wall", Capsule(centre - 0.15 * other, centre + 0.15 * other, 0.04), HuntCrossley(1e4)
    )


@pytest.mark.parametrize(
    "name,link,shape",
    [
        ("planar4", 2, "joints"),
        ("planar4", 4, "joints"),
        ("panda", 4, "joints"),
        ("panda", 6, "joints"),
        ("panda", 3, "fitted"),
        ("panda", 5, "fitted"),
        ("panda", 7, "fitted"),
    ],
)
@given(u=unit, s=st.floats(0.3, 0.7), angle=st.floats(0.0, 2 * np.pi))
@SETTINGS
def test_summed_contact_jacobian_transpose_forces_are_qfrc_constraint(
    name, link, shape, u, s, angle
):
    robot = ROBOTS[name]
    q = _q(robot, u)
    plant = _plant(
        robot, q, obstacles=[_touching_obstacle(robot, q, link, s, angle, shape)], shape=shape
    )
    reports = plant.contact_reports()
    assert reports, "the obstacle overlaps the link: MuJoCo must report a contact"
    model, data = robot.model, robot.model.createData()
    pin.computeJointJacobians(model, data, q)
    tau = sum(
        point_linear_jacobian(model, data, r.link, r.point, "local_world_aligned").T @ r.force
        for r in reports
    )
    generalised = plant.data.qfrc_constraint[plant.dof_addresses]
    assert np.abs(tau - generalised).max() <= 1e-9 * max(1.0, np.abs(generalised).max())
    assert np.abs(generalised).max() > 1e-3  # a real force, not two zeros
    ob = plant.obstacles[0].capsule
    centre = 0.5 * (ob.a + ob.b)
    # The placed link, 1 cm inside, is pushed away from the obstacle's axis. (A folded arm or
    # a bulky fitted capsule may bring other links in deeper, past the axis, so their
    # direction is checked by the Jᵀf identity above, not here.)
    # When other links touch too MuJoCo may carry the load on them, leaving this one at zero.
    placed = [float(r.force @ (r.point - centre)) for r in reports if r.link == link]
    assert placed and min(placed) >= 0.0
    if {r.link for r in reports} == {link}:
        assert max(placed) > 0.0
