"""The controller's power-and-force limiting: points under their ISO/TS 15066 limits, the
task slowed, the reaction never, the active limit reported."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
import wbc.safety
from wbc.safety import effective_mass, predicted_peak_force, speed_limit
from wbc.safety.pfl_config import MonitoredPoint, PowerForceLimitingConfig

METHODS = ("kkt", "paper", "osqp", "proxsuite")
FOREARM = PowerForceLimitingConfig(default_region="forearm_wrist")


@pytest.fixture(scope="module")
def panda() -> wbc.Robot:
    return wbc.load_robot("panda")


def _controller(robot, method="kkt", pfl=FOREARM, **kwargs) -> wbc.UnifiedController:
    return wbc.UnifiedController(
        robot, wbc.ControllerConfig(method=method, power_force_limiting=pfl, **kwargs)
    )


def _directions(robot) -> np.ndarray:
    """Unit directions to search the worst case over: the plane, or a Fibonacci sphere."""
    if robot.kind == "planar":
        a = np.linspace(-np.pi, np.pi, 181)
        return np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])
    k = np.arange(300) + 0.5
    z = 1 - 2 * k / 300
    phi = np.pi * (1 + 5**0.5) * k
    r = np.sqrt(1 - z * z)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def _worst_peak(robot, q, qdot, region: str = "forearm_wrist") -> float:
    """Independent check: the largest predicted impact force over links and directions (N).

    For every link's equivalent point and every sampled unit direction ``u``, an impact on the
    region at the approach speed ``uᵀ v`` against the effective mass ``m_u`` along ``u``
    peaks at ``uᵀ v √(μ k)``.
    """
    worst = 0.0
    for link in range(1, robot.nv + 1):
        J, _ = robot.contact_jacobian(link, q=q)
        k = 2 if robot.kind == "planar" else 3
        v = np.zeros(3)
        v[:k] = (J @ qdot)[:k]
        point = robot.equivalent_point(link, q)
        for u in _directions(robot):
            approach = float(u @ v)
            if approach <= 0.0:
                continue
            mass = effective_mass(robot, q, link, point, u)
            worst = max(worst, predicted_peak_force(region, mass, approach))
    return worst


PLANAR_Q = np.array([0.3, 0.6, 0.5, 0.4])
PANDA_Q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name", ["planar4", "panda"])
def test_a_fast_task_is_slowed_under_every_limit(name, method, request):
    """Planar arm at 3.5 m/s against a forearm, Panda at 1 m/s against the face."""
    robot = request.getfixturevalue(name)
    if name == "planar4":
        q, task, region = PLANAR_Q, np.array([3.5, 0.0]), "forearm_wrist"
    else:
        q, task, region = PANDA_Q, np.array([0.0, 1.0, 0.0, 0, 0, 0]), "face"
    force = wbc.safety.BODY_MODEL[region].force_limit("transient")
    free = _controller(robot, method, None).step(q, np.zeros(robot.nv), task_velocity=task)
    limited = _controller(robot, method, PowerForceLimitingConfig(default_region=region)).step(
        q, np.zeros(robot.nv), task_velocity=task
    )
    report = limited.power_force_limit
    assert free.power_force_limit is None
    # Without the option some point would hit harder than the limit; with it none does.
    assert _worst_peak(robot, q, free.qdot, region) > force
    assert _worst_peak(robot, q, limited.qdot, region) <= force * (1 + 1e-6)
    bounds = np.nan_to_num(np.array(report.limits), nan=np.inf)  # nan: a point at rest
    assert np.all(np.array(report.speeds) <= bounds * (1 + 1e-6) + 1e-9)
    assert report.active and 0.0 < report.scale < 1.0
    assert report.excess == pytest.approx(report.unlimited_speed - report.limit)
    assert report.excess > 0.0 and report.speed <= report.limit * (1 + 1e-6)
    assert report.region == region and report.link in range(1, robot.nv + 1)
    assert report.link in report.active_links
    if method in ("osqp", "proxsuite"):
        # QP route: inequality rows (also in a kkt fallback, which holds them by scaling),
        # the task kept as asked and only held back where needed.
        assert report.route == "rows"
        np.testing.assert_array_equal(limited.ee_velocity, task)
        return
    assert report.route == "scaled"
    np.testing.assert_allclose(limited.ee_velocity, report.scale * task, rtol=1e-12)
    np.testing.assert_allclose(
        robot.ee_jacobian(q) @ limited.qdot, report.scale * task, atol=2e-3 * np.linalg.norm(task)
    )


@pytest.mark.parametrize("method", METHODS)
def test_a_slow_task_is_untouched(planar4, method):
    task = np.array([0.1, 0.05])
    free = _controller(planar4, method, None).step(PLANAR_Q, np.zeros(4), task_velocity=task)
    cmd = _controller(planar4, method).step(PLANAR_Q, np.zeros(4), task_velocity=task)
    assert not cmd.power_force_limit.active and cmd.power_force_limit.scale == 1.0
    if cmd.backend == free.backend:
        np.testing.assert_array_equal(cmd.qdot, free.qdot)
    else:
        # `--backend compiled`: the limit runs the Python tick and the free controller the
        # core (which now runs the QP methods too): equal to round-off, not bit for bit.
        np.testing.assert_allclose(cmd.qdot, free.qdot, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("method", METHODS)
def test_the_reaction_is_never_slowed(planar4, method):
    """With a contact the contact rows are met exactly as without limiting; only the task gives."""
    task = np.array([3.5, 0.0])
    contacts = [wbc.Contact("link2", force=[0.0, 30.0, 0.0])]
    free = _controller(planar4, method, None)
    lim = _controller(planar4, method)
    for _ in range(3):
        a = free.step(PLANAR_Q, np.zeros(4), contacts=contacts, task_velocity=task)
        b = lim.step(PLANAR_Q, np.zeros(4), contacts=contacts, task_velocity=task)
    assert b.power_force_limit.active
    np.testing.assert_allclose(b.contacts[0].velocity, a.contacts[0].velocity, rtol=1e-9)
    J, _ = planar4.contact_jacobian(2, q=PLANAR_Q)
    np.testing.assert_allclose(J @ b.qdot, b.contacts[0].velocity, atol=1e-6)
    assert b.solve.contact_residual <= 1e-6


def test_a_reaction_over_the_limit_is_kept_and_reported(planar4):
    """A hard push whose own reaction is faster than the face allows: kept, and said."""
    cfg = PowerForceLimitingConfig()  # the face everywhere: 0.11–0.35 m/s
    controller = _controller(planar4, pfl=cfg)
    contacts = [wbc.Contact("link3", force=[0.0, 80.0, 0.0])]
    for _ in range(5):
        cmd = controller.step(
            PLANAR_Q, np.zeros(4), contacts=contacts, task_velocity=np.array([0.5, 0.0])
        )
    report = cmd.power_force_limit
    assert report.reaction_over_limit
    J, _ = planar4.contact_jacobian(3, q=PLANAR_Q)
    assert cmd.solve.status == "solved"
    np.testing.assert_allclose(J @ cmd.qdot, cmd.contacts[0].velocity, atol=1e-6)
    assert np.linalg.norm(cmd.contacts[0].velocity) > max(report.limits)


def test_only_the_approach_speed_is_limited_when_the_direction_is_known(planar4):
    task = np.array([3.5, 0.0])
    free = _controller(planar4, pfl=None).step(PLANAR_Q, np.zeros(4), task_velocity=task)
    J, _ = planar4.contact_jacobian(4, q=PLANAR_Q)
    motion = np.append(J @ free.qdot, 0.0)
    away = PowerForceLimitingConfig(
        points=(MonitoredPoint(4, region="forearm_wrist", direction=tuple(-motion)),)
    )
    cmd = _controller(planar4, pfl=away).step(PLANAR_Q, np.zeros(4), task_velocity=task)
    assert not cmd.power_force_limit.active  # moving away from the person
    toward = _controller(planar4, pfl=away)
    toward.power_force_limiter.set_direction(4, motion)
    cmd = toward.step(PLANAR_Q, np.zeros(4), task_velocity=task)
    u = motion / np.linalg.norm(motion)
    m_u = effective_mass(planar4, PLANAR_Q, 4, planar4.equivalent_point(4, PLANAR_Q), u)
    assert cmd.power_force_limit.active
    assert cmd.power_force_limit.effective_mass == pytest.approx(m_u, rel=1e-9)
    assert float(u[:2] @ (J @ cmd.qdot)) == pytest.approx(speed_limit("forearm_wrist", m_u))


@settings(derandomize=True, deadline=None, max_examples=40)
@given(seed=st.integers(0, 10**6), speed=st.floats(0.0, 4.0))
def test_every_point_holds_its_limit_anywhere(planar4, seed, speed):
    """Random configurations (joint bounds may bind) and task speeds: no point over."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(planar4.position_lower, planar4.position_upper)
    direction = rng.normal(size=2)
    task = speed * direction / np.linalg.norm(direction)
    cmd = _controller(planar4).step(q, np.zeros(4), task_velocity=task)
    assert np.all(np.isfinite(cmd.qdot))
    assert _worst_peak(planar4, q, cmd.qdot) <= 320.0 * (1 + 1e-6)


def test_bad_options_raise(planar4):
    with pytest.raises(ValueError, match="body region"):
        PowerForceLimitingConfig(default_region="elbow")
    with pytest.raises(ValueError, match="speed_factor"):
        PowerForceLimitingConfig(speed_factor=1.5)
    with pytest.raises(ValueError, match="direction"):
        MonitoredPoint(2, direction=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="unknown link"):
        _controller(planar4, pfl=PowerForceLimitingConfig(points=(MonitoredPoint("elbow"),)))
    with pytest.raises(ValueError, match="power_force_limiting"):
        wbc.ControllerConfig(power_force_limiting="forearm")
    with pytest.raises(ValueError, match="not monitored"):
        _controller(
            planar4, pfl=PowerForceLimitingConfig(points=(MonitoredPoint(2),))
        ).power_force_limiter.set_direction(3, [1.0, 0.0, 0.0])


def test_the_ee_state_keeps_the_scaled_velocity(planar4):
    """No wind-up: while the limit holds the task back, the EE state is what was commanded."""
    controller = _controller(planar4)
    cmd = controller.step(PLANAR_Q, np.zeros(4), task_velocity=np.array([3.5, 0.0]))
    assert cmd.power_force_limit.active
    np.testing.assert_array_equal(controller.ee_velocity_state, cmd.ee_velocity)
