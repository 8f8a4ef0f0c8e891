"""The plant: energy conservation, servo tracking, torque saturation, contact forces."""

import numpy as np
import pytest

from wbc.simulation import Capsule, HuntCrossley, Obstacle, Plant, PlantConfig
from wbc.simulation.contact_model import CapsuleContact, capsule_contact, overlap_groups

Q0 = np.array([0.3, 0.5, -0.2, 0.4])


def _swing_energy(robot, integrator, steps=400):
    # The planar arm's plane turned vertical: gravity along −y acts in the plane of motion.
    plant = Plant(robot, Q0, config=PlantConfig(gravity=(0.0, -9.81, 0.0), integrator=integrator))
    e0 = plant.mechanical_energy()
    energies = []
    for _ in range(steps):
        plant.advance(None, 1e-3)
        energies.append(plant.mechanical_energy())
    return e0, np.array(energies), plant


def test_rk4_free_swing_conserves_energy(planar4):
    e0, energies, plant = _swing_energy(planar4, "rk4")
    assert np.max(np.abs(plant.q - Q0)) > 0.5  # it really swung
    assert np.max(np.abs(energies - e0)) < 1e-8 * abs(e0)


def test_symplectic_euler_energy_error_is_bounded(planar4):
    e0, energies, _ = _swing_energy(planar4, "symplectic_euler")
    # First order: bounded error, no drift (the second half is no worse than twice the first).
    err = np.abs(energies - e0)
    assert np.max(err) < 0.03 * abs(e0)
    assert np.max(err[200:]) < 2.0 * np.max(err[:200]) + 1e-9


def test_servo_tracks_a_feasible_command(planar4):
    plant = Plant(planar4, Q0)
    cmd = np.array([1.0, -1.0, 0.5, 0.2])
    for _ in range(100):
        res = plant.advance(cmd, 1e-3)
    assert np.allclose(plant.qdot, cmd, atol=1e-6)
    assert not res.tau_saturated.any()


def test_servo_saturates_at_urdf_effort_limits(planar4):
    plant = Plant(planar4, Q0, config=PlantConfig(servo_gain=5000.0))
    res = plant.advance(np.array([6.0, -6.0, 8.0, -8.0]), 1e-3)
    assert res.tau_saturated.all()
    assert np.allclose(np.abs(res.tau), planar4.effort_limit)


def test_velocity_command_is_clipped_to_urdf_limits(planar4):
    plant = Plant(planar4, Q0)
    for _ in range(300):
        plant.advance(np.array([50.0, 0.0, 0.0, 0.0]), 1e-3)
    assert plant.qdot[0] == pytest.approx(planar4.velocity_limit[0], rel=1e-3)


def test_wall_stops_the_arm_and_pushes_back(planar4):
    q0 = np.zeros(4)  # arm along +x, EE at x = 1.6
    wall = Obstacle(
        "wall",
        Capsule(np.array([1.0, 0.15, -0.2]), np.array([1.0, 0.15, 0.2]), 0.04),
        HuntCrossley(stiffness=2e5, exponent=1.0, alpha=0.2),
    )
    plant = Plant(planar4, q0, obstacles=[wall])
    forces, saturated, depth = [], [], []
    for _ in range(300):  # rotate joint 1 counter-clockwise: link 3 sweeps into the wall
        res = plant.advance(np.array([0.5, 0.0, 0.0, 0.0]), 1e-3)
        forces.append(res.contact_force)
        saturated.append(res.tau_saturated.any())
        a, b = plant.link_capsules()[2].a, plant.link_capsules()[2].b
        x = wall.capsule.a[:2]
        s = np.clip((x - a[:2]) @ (b - a)[:2] / ((b - a)[:2] @ (b - a)[:2]), 0, 1)
        depth.append(0.08 - np.linalg.norm(a[:2] + s * (b - a)[:2] - x))
    forces = np.array(forces)
    assert np.max(np.linalg.norm(forces, axis=1)) > 50.0
    # The wall is at +y of the arm: it pushes the robot toward −y, never pulls.
    touching = np.linalg.norm(forces, axis=1) > 0
    assert np.all(forces[touching, 1] < 0.0)
    # The servo fights the wall up to its effort limits; the wall stays nearly impenetrable.
    assert any(saturated[160:])
    assert max(depth) < 0.005


def test_bad_input_is_rejected(planar4):
    plant = Plant(planar4, Q0)
    with pytest.raises(ValueError):
        plant.advance(np.array([np.nan, 0, 0, 0]), 1e-3)
    with pytest.raises(ValueError):
        plant.advance(np.zeros(3), 1e-3)
    with pytest.raises(ValueError):
        PlantConfig(integrator="euler")


def test_a_touch_on_the_shared_joint_sphere_is_one_force_reported_by_both_links(planar4):
    """A body pressed where links 2 and 3 meet overlaps both capsules. With
    ``shared_touch="split"`` the plant applies one force (the deepest overlap's), once, and
    each link reports its depth's share at its own point, as skins on both links would; the
    default ("deepest") gives the same force to the deeper link alone."""
    q0 = np.array([0.0, 0.0, 0.4, 0.0])  # link 3 bent toward +y at joint 3 (x = 0.8)
    surface = HuntCrossley(stiffness=2e5, exponent=1.0, alpha=0.0)
    post = Obstacle("post", Capsule(np.array([0.79, 0.07, -0.2]), [0.79, 0.07, 0.2], 0.04), surface)
    plant = Plant(planar4, q0, config=PlantConfig(shared_touch="split"), obstacles=[post])
    caps = plant.link_capsules()
    hits = {i: capsule_contact(caps[i - 1], post.capsule) for i in (2, 3)}
    assert all(h is not None for h in hits.values())
    assert abs(hits[2].depth - hits[3].depth) > 1e-4  # a real share, not a tie
    res = plant.advance(np.zeros(4), plant.config.dt)  # one sub-step, from rest
    reports = {f.link: f for f in res.link_forces}
    assert set(reports) == {2, 3}
    deepest = max(h.depth for h in hits.values())
    total = surface.force(deepest, 0.0)
    assert np.linalg.norm(res.contact_force) == pytest.approx(total, rel=1e-9)
    depth_sum = hits[2].depth + hits[3].depth
    for link, hit in hits.items():
        share = total * hit.depth / depth_sum
        assert np.linalg.norm(reports[link].force) == pytest.approx(share, rel=1e-9)
        np.testing.assert_allclose(reports[link].point, hit.point)
    deeper = Plant(planar4, q0, obstacles=[post]).advance(np.zeros(4), plant.config.dt)
    (alone,) = deeper.link_forces
    assert alone.link == max(hits, key=lambda i: hits[i].depth)
    assert np.linalg.norm(alone.force) == pytest.approx(total, rel=1e-9)
    with pytest.raises(ValueError, match="shared_touch"):
        PlantConfig(shared_touch="both")


def test_touches_far_apart_on_neighbouring_links_are_two_forces(planar4):
    """Only an overlap at the shared joint is one touch: a long body lying across links 2
    and 3 away from their joint presses each with its own force."""
    contacts = {
        2: CapsuleContact(0.002, np.array([0.0, 1.0, 0.0]), np.array([0.6, 0.04, 0.0])),
        3: CapsuleContact(0.003, np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.04, 0.0])),
    }
    parents, radii = planar4.model.parents, (0.04,) * 4
    assert overlap_groups(contacts, parents, radii) == [[2], [3]]
    # Both near joint 3 (x = 0.8), 3 cm apart: one touch of the shared sphere.
    near = {
        2: CapsuleContact(0.002, np.array([0.0, 1.0, 0.0]), np.array([0.79, 0.04, 0.0])),
        3: CapsuleContact(0.003, np.array([0.0, 1.0, 0.0]), np.array([0.82, 0.04, 0.0])),
    }
    assert overlap_groups(near, parents, radii) == [[2, 3]]
    # Links 1 and 3 are not neighbours: never one touch, however close.
    assert overlap_groups({1: near[2], 3: near[3]}, parents, radii) == [[1], [3]]
