"""Property test of the priority order (docs/safety_model.md), every method, every example.

Configurations with joints inside, at and beyond their position limits (the controller's own
bounds, :meth:`UnifiedController.joint_velocity_bounds`, including the position-limit
recovery), one to three contacts (any links, repeats and neighbours sharing a point:
pinches, more rows than rank), a force direction and an admittance velocity per contact,
extra protected points with ``h = 0`` (link-segment ends), a random EE task. Asserted for
every method:

* (a) the velocity box ``min(lower, 0) ≤ q̇ ≤ max(upper, 0)`` to 1e-9, and the bounds as
  given unless the result reports the recovery as relaxed (by exactly its excess);
* (b) ``G q̇ ≥ h − 1e-9`` for every protected point (``h ≤ 0`` here, so (b) is always
  feasible and never relaxed);
* the status is never ``"solved"`` when the contact equality was missed.
"""

from functools import cache

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.solvers import SafetyProblem, make_solver

METHODS = ["kkt", "paper", "osqp", "proxsuite", "qpsolvers:daqp"]
TOL = 1e-9


@cache
def robot(name: str) -> wbc.Robot:
    return wbc.load_robot(name)


@cache
def controller(name: str) -> wbc.UnifiedController:
    return wbc.UnifiedController(robot(name))


@cache
def solver(method: str) -> wbc.solvers.SafetySolver:
    return make_solver(method)  # held across examples, as the controller holds it


unit = st.floats(-1.0, 1.0, allow_nan=False)


@st.composite
def joint_state(draw, rob: wbc.Robot) -> np.ndarray:
    q = []
    for lo, hi in zip(rob.position_lower, rob.position_upper, strict=True):
        lo, hi = max(lo, -np.pi), min(hi, np.pi)
        kind = draw(st.sampled_from(["inside", "inside", "at", "beyond"]))
        if kind == "inside":
            q.append(draw(st.floats(lo, hi)))
        else:
            side = draw(st.sampled_from([lo, hi]))
            past = draw(st.floats(0.0, 0.02)) if kind == "beyond" else 0.0
            q.append(side - past if side == lo else side + past)
    return np.array(q)


@st.composite
def tick(draw, name: str) -> tuple[SafetyProblem, np.ndarray, np.ndarray]:
    rob = robot(name)
    q = draw(joint_state(rob))
    rob.update(q)
    links = rob.nv
    axes = (0, 1) if rob.kind == "planar" else (0, 1, 2)
    k = len(axes)
    J = rob.ee_jacobian(q)
    v_task = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(rob.m)])
    n_contacts = draw(st.integers(1, 3))
    first = draw(st.integers(2, links))
    J_stars, ups, velocities, G, h = [], [], [], [], []
    for c in range(n_contacts):
        if c and draw(st.booleans()):  # a neighbour: the next link at the same point
            link, point = min(first + c, links), rob.equivalent_point(first)
        else:
            link, point = draw(st.integers(1, links)), None
        J_star, up = rob.contact_jacobian(link, point=point)
        direction = np.array([draw(unit) for _ in range(k)])
        if np.linalg.norm(direction) < 1e-3:
            direction = np.eye(k)[0]
        normal = direction / np.linalg.norm(direction)  # of the force on the robot
        speed = draw(st.floats(-0.3, 0.5))  # negative: an onset transient into the obstacle
        tangential = np.array([draw(st.floats(-0.2, 0.2)) for _ in range(k)])
        v_adm = speed * normal + tangential - (tangential @ normal) * normal
        J_stars.append(J_star)
        ups.append(up)
        velocities.append(v_adm)
        G.append(normal @ J_star[list(axes)])
        h.append(min(0.0, float(normal @ v_adm)))
    for _ in range(draw(st.integers(0, 2))):  # other protected points: never inward
        link = draw(st.integers(1, links))
        J_point, _ = rob.contact_jacobian(link)
        direction = np.array([draw(unit) for _ in range(k)])
        if np.linalg.norm(direction) >= 1e-3:
            G.append(direction / np.linalg.norm(direction) @ J_point[list(axes)])
            h.append(0.0)
    lower, upper = controller(name).joint_velocity_bounds(q)
    problem = SafetyProblem(
        J,
        v_task,
        J_stars,
        ups,
        [axes] * n_contacts,
        velocities,
        qdot_lower=lower,
        qdot_upper=upper,
        normal_rows=np.array(G),
        normal_lower=np.array(h),
    )
    return problem, lower, upper


def check(problem: SafetyProblem, lower: np.ndarray, upper: np.ndarray) -> None:
    G, h = problem.normal_rows, problem.normal_lower
    for method in METHODS:
        result = solver(method).solve(problem)
        qdot = result.qdot
        assert np.all(np.isfinite(qdot)), method
        assert np.all(G @ qdot >= h - TOL), (method, (G @ qdot - h).min(), result.message)
        assert result.normal_violation <= TOL
        assert np.all(qdot >= np.minimum(lower, 0.0) - TOL), method
        assert np.all(qdot <= np.maximum(upper, 0.0) + TOL), method
        excess = max(float((lower - qdot).max()), float((qdot - upper).max()), 0.0)
        assert result.bound_violation == excess
        if excess > TOL:
            assert result.relaxed_level in ("recovery", "non_penetration"), method
        if result.contact_residual > 1e-6:
            assert result.status != "solved", (method, result.contact_residual)


@settings(max_examples=20, derandomize=True, deadline=None)
@given(data=tick("planar4"))
def test_priority_order_holds_on_planar4(data):
    check(*data)


@settings(max_examples=12, derandomize=True, deadline=None)
@given(data=tick("panda"))
def test_priority_order_holds_on_the_panda(data):
    check(*data)
