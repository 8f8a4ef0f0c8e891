"""Robot kinematics from Pinocchio, cross-checked against a hand formula (wbc.robot)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.robots_catalog import robots_dir

LINK = 0.4  # planar4: four 0.4 m links, revolute about z
angles = st.lists(st.floats(-np.pi, np.pi), min_size=4, max_size=4).map(np.array)


def planar_point(q: np.ndarray, links: int) -> np.ndarray:
    theta = np.cumsum(q[:links])
    return LINK * np.array([np.cos(theta).sum(), np.sin(theta).sum()])


def planar_jacobian(q: np.ndarray, links: int, n: int = 4) -> np.ndarray:
    """d(point at the tip of `links`)/dq: column j sums the links from j on."""
    theta = np.cumsum(q[:links])
    J = np.zeros((2, n))
    for j in range(links):
        J[0, j] = -LINK * np.sin(theta[j:]).sum()
        J[1, j] = LINK * np.cos(theta[j:]).sum()
    return J


@settings(max_examples=30)
@given(angles)
def test_planar_ee_jacobian_matches_the_hand_formula(q):
    robot = wbc.load_robot("planar4")
    np.testing.assert_allclose(robot.ee_jacobian(q), planar_jacobian(q, 4), atol=1e-12)
    np.testing.assert_allclose(robot.ee_pose(q), planar_point(q, 4), atol=1e-12)


@settings(max_examples=30)
@given(angles, st.integers(1, 4))
def test_contact_jacobian_has_zero_downstream_columns(q, link):
    robot = wbc.load_robot("planar4")
    J_star, upstream = robot.contact_jacobian(link, q=q)
    np.testing.assert_array_equal(upstream, np.arange(link))
    assert np.all(J_star[:, link:] == 0.0)
    # Equivalent point of link i = origin of joint i+1 (tip of link i, the EE for the last).
    np.testing.assert_allclose(robot.equivalent_point(link)[:2], planar_point(q, link), atol=1e-12)
    np.testing.assert_allclose(J_star, planar_jacobian(q, link), atol=1e-12)


def test_equivalent_point_of_the_last_link_is_the_ee(planar4):
    q = np.array([0.2, -0.4, 0.9, 0.3])
    np.testing.assert_allclose(planar4.equivalent_point(4, q=q), planar4.ee_position(q))


@pytest.mark.parametrize("link", ["no_such_link", 0, 5, 2.5])
def test_unknown_link_raises(planar4, link):
    with pytest.raises(ValueError):
        planar4.contact_jacobian(link, q=np.zeros(4))


def test_bad_configuration_raises(planar4):
    with pytest.raises(ValueError, match="shape"):
        planar4.ee_jacobian(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        planar4.ee_jacobian(np.array([0.0, np.nan, 0.0, 0.0]))


@pytest.mark.parametrize(("name", "nv", "m"), [("panda", 7, 6), ("ur5", 6, 6)])
def test_load_spatial_arms(name, nv, m):
    robot = wbc.load_robot(name)
    assert robot.kind == "spatial" and robot.nv == nv and robot.m == m
    q = robot.neutral()
    J = robot.ee_jacobian(q)
    assert J.shape == (m, nv) and np.all(np.isfinite(J))
    # A spatial arm: the contact Jacobian of link 3 still has zero downstream columns.
    J_star, upstream = robot.contact_jacobian(3, q=q)
    np.testing.assert_array_equal(upstream, [0, 1, 2])
    assert np.all(J_star[:, 3:] == 0.0)


def test_load_from_urdf_path():
    robot = wbc.load_robot(robots_dir() / "planar4" / "planar4.urdf")
    assert robot.nv == 4 and robot.kind == "planar" and robot.m == 2
    with pytest.raises(ValueError):
        wbc.load_robot("/no/such/robot.urdf")
