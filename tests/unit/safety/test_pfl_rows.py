"""Power-and-force limiting on the QP route: speed limits as inequality rows on ``q̇``, below
the contact reaction and above the task (wbc/safety/speed_rows.py)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.safety.pfl_config import MonitoredPoint, PowerForceLimitingConfig
from wbc.safety.speed_rows import (
    PLANAR_FACETS,
    PLANAR_INRADIUS,
    SPATIAL_FACETS,
    SPATIAL_INRADIUS,
    planar_polygon,
    point_rows,
    spatial_polytope,
)

QP_METHODS = ("osqp", "proxsuite")
PLANAR_Q = np.array([0.3, 0.6, 0.5, 0.4])
PANDA_Q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])


@pytest.fixture(scope="module")
def panda() -> wbc.Robot:
    return wbc.load_robot("panda")


def _controller(robot, method, pfl) -> wbc.UnifiedController:
    # No wall-clock budget: a cold QP with 80-facet rows can take a few ms on a loaded
    # machine, and its kkt fallback (safe, but the scaled route) must not depend on timing.
    options = {"time_budget": None} if method in QP_METHODS else {}
    return wbc.UnifiedController(
        robot,
        wbc.ControllerConfig(method=method, power_force_limiting=pfl, solver_options=options),
    )


def _ratios(controller: wbc.UnifiedController, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """Every monitored point's exact ratio (speed over limit, the ellipsoid measure)."""
    limits = controller.power_force_limiter.point_limits(q)
    return np.array([p.ratio(qdot) for p in limits])


def _sphere(count: int = 4000) -> np.ndarray:
    rng = np.random.default_rng(7)
    d = rng.normal(size=(count, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def test_the_polytopes_are_inside_the_ball_as_documented():
    """80 facets (worst direction 93.4 %), 16-gon (98.1 %), inside the unit ball."""
    normals, offsets = spatial_polytope()
    assert normals.shape == (SPATIAL_FACETS, 3) == (80, 3)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-12)
    assert SPATIAL_INRADIUS == pytest.approx(0.93417, abs=1e-5)
    # The radius of the polytope along a direction d: min over facets ρ_i / (n_i·d) (n_i·d > 0).
    d = _sphere()
    with np.errstate(divide="ignore"):
        radius = np.where(d @ normals.T > 0, offsets / (d @ normals.T), np.inf).min(axis=1)
    assert radius.min() >= SPATIAL_INRADIUS - 1e-12 and radius.max() <= 1.0 + 1e-12
    p_normals, p_offsets = planar_polygon()
    assert p_normals.shape == (PLANAR_FACETS, 3) == (16, 3)
    assert PLANAR_INRADIUS == pytest.approx(np.cos(np.pi / 16))
    np.testing.assert_array_equal(p_offsets, PLANAR_INRADIUS)


@pytest.mark.parametrize("name", ["planar4", "panda"])
def test_a_command_the_rows_allow_is_under_the_exact_limit(name, request):
    """Random joint directions pushed to the rows' boundary: ratio between the inradius and 1."""
    robot = request.getfixturevalue(name)
    q = PLANAR_Q if name == "planar4" else PANDA_Q
    ctrl = _controller(robot, "osqp", PowerForceLimitingConfig(default_region="forearm_wrist"))
    rng = np.random.default_rng(3)
    counts = []
    for p in ctrl.power_force_limiter.point_limits(q):
        G, h = point_rows(p)
        # A point that moves in a plane (every planar4 point; the Panda's first joint
        # origins) gets the polygon, any other the polytope.
        counts.append(G.shape[0])
        inradius = PLANAR_INRADIUS if G.shape[0] == PLANAR_FACETS else SPATIAL_INRADIUS
        for _ in range(50):
            qdot = rng.normal(size=robot.nv)
            rate = G @ qdot
            if not (rate < 0).any():
                continue
            t = float((h[rate < 0] / rate[rate < 0]).min())  # largest t with G t q̇ ≥ h
            r = p.ratio(t * qdot)
            assert inradius - 1e-9 <= r <= 1.0 + 1e-9
    if name == "planar4":
        assert counts == [PLANAR_FACETS] * 4
    else:
        assert counts.count(SPATIAL_FACETS) >= 5


@pytest.mark.parametrize("method", QP_METHODS)
def test_rows_hold_back_only_the_offending_motion(planar4, method):
    """Planar arm at 3.5 m/s: every point under its limit, and the task kept closer than by
    scaling (0.668 vs 0.778 m/s EE deviation here)."""
    task = np.array([3.5, 0.0])
    pfl = PowerForceLimitingConfig(default_region="forearm_wrist")
    rows = _controller(planar4, method, pfl)
    cmd = rows.step(PLANAR_Q, np.zeros(4), task_velocity=task)
    scaled = _controller(planar4, "kkt", pfl).step(PLANAR_Q, np.zeros(4), task_velocity=task)
    report = cmd.power_force_limit
    assert report.route == "rows" and report.active and report.active_links == (4,)
    assert np.all(_ratios(rows, PLANAR_Q, cmd.qdot) <= 1.0 + 1e-6)
    assert np.all(_ratios(rows, PLANAR_Q, scaled.qdot) <= 1.0 + 1e-9)
    J = planar4.ee_jacobian(PLANAR_Q)
    deviation_rows = np.linalg.norm(J @ cmd.qdot - task)
    deviation_scaled = np.linalg.norm(J @ scaled.qdot - task)
    assert deviation_rows < 0.9 * deviation_scaled
    assert report.scale > scaled.power_force_limit.scale


@pytest.mark.parametrize("method", QP_METHODS)
def test_a_known_direction_is_one_row_on_the_approach_speed(planar4, method):
    """Toward the person the approach speed is held at its limit exactly; other motion is free."""
    task = np.array([3.5, 0.0])
    free = _controller(planar4, "kkt", None).step(PLANAR_Q, np.zeros(4), task_velocity=task)
    J4, _ = planar4.contact_jacobian(4, q=PLANAR_Q)
    motion = np.append(J4 @ free.qdot, 0.0)
    u = motion / np.linalg.norm(motion)
    pfl = PowerForceLimitingConfig(
        points=(MonitoredPoint(4, region="forearm_wrist", direction=tuple(u)),)
    )
    ctrl = _controller(planar4, method, pfl)
    (limit,) = ctrl.power_force_limiter.point_limits(PLANAR_Q)
    assert point_rows(limit)[0].shape[0] == 1
    cmd = ctrl.step(PLANAR_Q, np.zeros(4), task_velocity=task)
    approach = float(u[:2] @ (J4 @ cmd.qdot))
    assert approach == pytest.approx(limit.directional_limit, abs=1e-6)
    assert cmd.power_force_limit.route == "rows" and cmd.power_force_limit.active


@pytest.mark.parametrize("method", QP_METHODS)
def test_the_reaction_is_untouched_when_the_rows_conflict_with_it(planar4, method):
    """A hard push whose own reaction is faster than the face allows: the contact equality
    is met as without limiting, the rows give way to it, and the report says so."""
    contacts = [wbc.Contact("link3", force=[0.0, 80.0, 0.0])]
    task = np.array([0.5, 0.0])
    free = _controller(planar4, method, None)
    lim = _controller(planar4, method, PowerForceLimitingConfig())  # the face everywhere
    for _ in range(5):
        a = free.step(PLANAR_Q, np.zeros(4), contacts=contacts, task_velocity=task)
        b = lim.step(PLANAR_Q, np.zeros(4), contacts=contacts, task_velocity=task)
    report = b.power_force_limit
    assert report.route == "rows" and report.reaction_over_limit
    assert b.solve.speed_relaxed > 0 and b.solve.speed_violation > 0.0
    np.testing.assert_allclose(b.contacts[0].velocity, a.contacts[0].velocity, rtol=1e-9)
    J, _ = planar4.contact_jacobian(3, q=PLANAR_Q)
    np.testing.assert_allclose(J @ b.qdot, b.contacts[0].velocity, atol=1e-6)
    assert b.solve.contact_residual <= 1e-6
    assert np.linalg.norm(b.contacts[0].velocity) > max(report.limits)


@settings(derandomize=True, deadline=None, max_examples=20)
@given(
    seed=st.integers(0, 10**6),
    speed=st.floats(0.0, 4.0),
    method=st.sampled_from(QP_METHODS),
    name=st.sampled_from(["planar4", "panda"]),
)
def test_the_qp_route_keeps_every_speed_under_its_limit(planar4, panda, seed, speed, method, name):
    """Random configurations inside the joint limits (the bounds then contain 0, so the rows
    are feasible) and task velocities: every monitored point at or under its exact limit."""
    robot = planar4 if name == "planar4" else panda
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.position_lower, robot.position_upper)
    m = robot.m
    direction = rng.normal(size=m)
    task = speed * direction / np.linalg.norm(direction)
    ctrl = _controller(robot, method, PowerForceLimitingConfig(default_region="forearm_wrist"))
    cmd = ctrl.step(q, np.zeros(robot.nv), task_velocity=task)
    assert np.all(np.isfinite(cmd.qdot))
    assert np.all(_ratios(ctrl, q, cmd.qdot) <= 1.0 + 1e-6)
    assert cmd.power_force_limit.route == "rows"
