"""The effective mass m_u = (uᵀ J M⁻¹ Jᵀ u)⁻¹: analytic, frame-free, what an impulse sees."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.robot import Robot
from wbc.safety import effective_mass, mobility, point_linear_jacobian, worst_case_effective_mass
from wbc.simulation.plant import Plant, PlantConfig

PENDULUM_MASS = 2.0
PENDULUM_LENGTH = 0.5
#: Inertia about the joint of a uniform rod: m L² / 12 about its centre + m (L/2)².
PENDULUM_INERTIA = PENDULUM_MASS * PENDULUM_LENGTH**2 / 3.0

PENDULUM_URDF = f"""<?xml version="1.0"?>
<robot name="pendulum">
  <link name="base_link"/>
  <link name="rod">
    <inertial><origin xyz="{PENDULUM_LENGTH / 2} 0 0"/><mass value="{PENDULUM_MASS}"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="{PENDULUM_MASS * PENDULUM_LENGTH**2 / 12}"
               iyz="0" izz="{PENDULUM_MASS * PENDULUM_LENGTH**2 / 12}"/></inertial>
  </link>
  <joint name="hinge" type="revolute">
    <parent link="base_link"/><child link="rod"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="50" velocity="5"/>
  </joint>
  <link name="tip"/>
  <joint name="tip_joint" type="fixed">
    <parent link="rod"/><child link="tip"/><origin xyz="{PENDULUM_LENGTH} 0 0"/>
  </joint>
</robot>
"""

DERANDOMIZED = settings(derandomize=True, deadline=None, max_examples=40)


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory: pytest.TempPathFactory) -> Robot:
    # Built directly: a 1-DOF model is a planar arm with m = 2 (load_robot's kind guess wants
    # a 6 × n Jacobian, which Pinocchio hands back flattened when n = 1).
    path = Path(tmp_path_factory.mktemp("pendulum")) / "pendulum.urdf"
    path.write_text(PENDULUM_URDF)
    model = pin.buildModelFromUrdf(str(path))
    return Robot(model, model.createData(), "tip", 2, "planar", "pendulum", path)


@pytest.fixture(scope="module")
def panda() -> Robot:
    return wbc.load_robot("panda")


def _rotation_z(angle: float) -> np.ndarray:
    return pin.utils.rotate("z", angle)


@DERANDOMIZED
@given(
    q=st.floats(-3.0, 3.0),
    r=st.floats(0.05, 1.0),
    phi=st.floats(-1.3, 1.3),
)
def test_single_link_matches_the_analytic_mass(pendulum: Robot, q: float, r: float, phi: float):
    """A rod on a hinge: a push at radius r, at angle φ to the tangent, meets I / (r cos φ)²."""
    R = _rotation_z(q)
    point = R @ np.array([r, 0.0, 0.0])
    u = R @ np.array([math.sin(phi), math.cos(phi), 0.0])
    expected = PENDULUM_INERTIA / (r * math.cos(phi)) ** 2
    got = effective_mass(pendulum, np.array([q]), 1, point, u)
    assert got == pytest.approx(expected, rel=1e-9)


def test_single_link_radial_and_axial_pushes_meet_an_infinite_mass(pendulum: Robot):
    q = np.array([0.4])
    point = _rotation_z(0.4) @ np.array([0.3, 0.0, 0.0])
    assert effective_mass(pendulum, q, 1, point, point) == math.inf
    assert effective_mass(pendulum, q, 1, point, [0.0, 0.0, 1.0]) == math.inf


def test_the_mass_matrix_is_never_inverted(pendulum: Robot, monkeypatch: pytest.MonkeyPatch):
    """The Cholesky solve is the only route to M⁻¹ Jᵀ u (no explicit inverse)."""

    def forbidden(*_args, **_kwargs):
        raise AssertionError("explicit inverse of M")

    monkeypatch.setattr(pin, "computeMinverse", forbidden)
    monkeypatch.setattr(pin.cholesky, "computeMinv", forbidden)
    monkeypatch.setattr(np.linalg, "inv", forbidden)
    assert effective_mass(pendulum, np.array([0.0]), 1, [0.5, 0, 0], [0, 1, 0]) == pytest.approx(
        PENDULUM_INERTIA / 0.25
    )


def _random_case(robot: Robot, seed: int) -> tuple[np.ndarray, int, np.ndarray, np.ndarray]:
    """A configuration, a link, a world point on it and a unit direction."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.position_lower, robot.position_upper)
    link = int(rng.integers(2, robot.nv + 1))
    robot.update(q)
    placement = robot.data.oMi[link]
    point = placement.act(rng.uniform(-0.1, 0.1, 3))
    u = rng.normal(size=3)
    if robot.kind == "planar":
        u[2] = 0.0
    return q, link, point, u / np.linalg.norm(u)


@DERANDOMIZED
@given(seed=st.integers(0, 10**6))
def test_the_mass_does_not_depend_on_the_frame(panda: Robot, seed: int):
    """World, world-aligned and link-local coordinates, and a moved and turned base: one m_u."""
    q, link, point, u = _random_case(panda, seed)
    world = effective_mass(panda, q, link, point, u, frame="world")
    aligned = effective_mass(panda, q, link, point, u, frame="local_world_aligned")
    panda.update(q)
    placement = panda.data.oMi[link]
    local = effective_mass(
        panda, q, link, placement.actInv(point), placement.rotation.T @ u, frame="local"
    )
    assert aligned == pytest.approx(world, rel=1e-9)
    assert local == pytest.approx(world, rel=1e-9)
    # The same arm mounted elsewhere: base moved and turned by X, point and direction with it.
    rng = np.random.default_rng(seed + 1)
    X = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
    model = pin.Model(panda.model)
    model.jointPlacements[1] = X * model.jointPlacements[1]
    moved = Robot(
        model, model.createData(), panda.ee_frame, panda.m, panda.kind, "moved", panda.urdf_path
    )
    rebased = effective_mass(moved, q, link, X.act(point), X.rotation @ u)
    assert rebased == pytest.approx(world, rel=1e-9)


def _impulse_response(
    robot: Robot,
    q: np.ndarray,
    link: int,
    point: np.ndarray,
    u: np.ndarray,
    force: float = 10.0,
    duration: float = 1e-5,
    steps: int = 20,
) -> float:
    """F δt / δ(uᵀ ṗ): push the resting, unactuated arm at the point, measure its speed change.

    Forward dynamics (ABA) with zero gravity, symplectic Euler sub-steps; the point is fixed
    on the link (its link-frame coordinates are kept while the arm moves).
    """
    model = pin.Model(robot.model)
    model.gravity.linear = np.zeros(3)
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    local = data.oMi[link].actInv(point)
    q, v, dt = q.copy(), np.zeros(robot.nv), duration / steps
    for _ in range(steps):
        pin.computeJointJacobians(model, data, q)
        J = point_linear_jacobian(model, data, link, data.oMi[link].act(local))
        v = v + dt * pin.aba(model, data, q, v, J.T @ (force * u))
        q = q + dt * v
    pin.computeJointJacobians(model, data, q)
    J = point_linear_jacobian(model, data, link, data.oMi[link].act(local))
    return force * duration / float(u @ (J @ v))


@pytest.mark.parametrize("name", ["planar4", "panda"])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_mass_equals_the_impulse_response(name: str, seed: int, request):
    robot = request.getfixturevalue(name)
    q, link, point, u = _random_case(robot, seed)
    expected = effective_mass(robot, q, link, point, u)
    assert _impulse_response(robot, q, link, point, u) == pytest.approx(expected, rel=1e-3)


@pytest.mark.parametrize("name", ["planar4", "panda"])
def test_the_mass_equals_the_plants_response_to_an_ee_push(name: str, request):
    """The simulated plant, unactuated, pushed at the EE for 0.1 ms: the same m_u."""
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(7)
    q = rng.uniform(robot.position_lower, robot.position_upper) * 0.5
    u = np.array([0.6, 0.8, 0.0])
    force, duration = 5.0, 1e-4
    plant = Plant(
        robot,
        q,
        config=PlantConfig(dt=1e-6, gravity=(0.0, 0.0, 0.0)),
        ee_force=lambda t, p, v: force * u if t < duration else np.zeros(3),
    )
    plant.advance(None, duration)
    measured = force * duration / float(u @ plant.ee_velocity())
    expected = effective_mass(robot, q, robot.ee_frame, robot.ee_position(q), u)
    assert measured == pytest.approx(expected, rel=2e-3)


def test_worst_case_mass_bounds_every_direction(planar4: Robot):
    """The worst case over directions is ≥ the mass along any in-plane direction, and reached."""
    q = np.array([0.3, 0.6, 0.5, 0.4])
    planar4.update(q)
    point = planar4.equivalent_point(2)
    J = point_linear_jacobian(planar4.model, planar4.data, 2, point)
    worst = worst_case_effective_mass(mobility(planar4.model, planar4.data, q, J))
    angles = np.linspace(0.0, math.pi, 721)
    masses = [effective_mass(planar4, q, 2, point, [math.cos(a), math.sin(a), 0.0]) for a in angles]
    assert math.isfinite(worst)
    assert max(masses) <= worst * (1 + 1e-9)
    assert max(masses) == pytest.approx(worst, rel=1e-4)


def test_bad_inputs_raise(pendulum: Robot):
    q = np.array([0.0])
    with pytest.raises(ValueError, match="direction"):
        effective_mass(pendulum, q, 1, [0.1, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match="point"):
        effective_mass(pendulum, q, 1, [np.nan, 0, 0], [0, 1, 0])
    with pytest.raises(ValueError, match="frame"):
        effective_mass(pendulum, q, 1, [0.1, 0, 0], [0, 1, 0], frame="body")
    with pytest.raises(ValueError):
        effective_mass(pendulum, np.array([np.inf]), 1, [0.1, 0, 0], [0, 1, 0])
