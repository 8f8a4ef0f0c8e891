"""Failure policy: forced QP failures, infeasible bounds, bounds, bad options, no NaN."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.solvers import SafetyProblem, make_solver, scale_into_bounds, solve_safety_priority

QP_METHODS = ["osqp", "proxsuite"] + [
    f"qpsolvers:{b}" for b in ("proxqp", "osqp", "daqp", "quadprog", "clarabel", "piqp")
]
PANDA = wbc.load_robot("panda")
Q = np.array([0.1, 0.5, 0.2, -1.5, 0.3, 1.2, 0.4])


def panda_problem(**bounds) -> SafetyProblem:
    J = PANDA.ee_jacobian(Q)
    J_star, upstream = PANDA.contact_jacobian(4)
    v_task = np.array([0.3, 0.0, -0.1, 0.0, 0.0, 0.1])
    return SafetyProblem(J, v_task, J_star, upstream, (0, 1, 2), [0.1, -0.2, 0.05], **bounds)


@pytest.mark.parametrize(
    ("method", "options"),
    [
        ("osqp", {"max_iter": 1, "polishing": False}),
        ("osqp", {"time_limit": 1e-9}),
        ("proxsuite", {"max_iter": 1}),
        ("qpsolvers:osqp", {"max_iter": 1, "polishing": False}),
        ("qpsolvers:proxqp", {"max_iter": 1}),
    ],
)
def test_forced_failure_is_reported_and_falls_back_to_kkt(method, options):
    problem = panda_problem()
    result = make_solver(method, **options).solve(problem)
    exact = make_solver("kkt").solve(problem)
    assert result.fallback and result.status == "fallback"
    assert result.method == "kkt" and result.requested_method == method
    assert "failed" in result.message
    np.testing.assert_array_equal(result.qdot, exact.qdot)
    assert result.contact_residual <= 1e-10


@pytest.mark.parametrize("method", QP_METHODS)
def test_bounds_infeasible_with_the_contact_fall_back_within_bounds(method):
    bound = np.full(7, 0.01)  # far too slow for the requested contact velocity
    problem = panda_problem(qdot_lower=-bound, qdot_upper=bound)
    result = make_solver(method).solve(problem)
    assert result.fallback and result.status == "contact_relaxed"
    assert result.method == "lexicographic" and result.relaxed_level == "contact"
    assert np.all(np.isfinite(result.qdot))
    assert np.all(np.abs(result.qdot) <= bound + 1e-12)
    # The contact is met by least squares within the bounds: no worse than the uniformly
    # scaled kkt command (which keeps the direction but slows the whole reaction).
    S, v_contact = problem.contact_matrix()
    exact = make_solver("kkt").solve(panda_problem()).qdot
    uniform = exact * np.min(bound / np.abs(exact))
    best = np.linalg.norm(S @ result.qdot - v_contact)
    assert best <= np.linalg.norm(S @ uniform - v_contact) + 1e-9


@pytest.mark.parametrize("method", QP_METHODS)
@settings(max_examples=8)
@given(margin=st.floats(1.05, 3.0), tighten=st.floats(0.3, 0.9))
def test_qp_velocity_bounds_hold_with_the_contact_exact(method, margin, tighten):
    free = make_solver("kkt").solve(panda_problem())
    S, v_contact = panda_problem().contact_matrix()
    feasible = np.linalg.pinv(S) @ v_contact  # meets the contact: the bounds admit it
    bound = np.maximum(margin * np.abs(feasible), tighten * np.abs(free.qdot))
    problem = panda_problem(qdot_lower=-bound, qdot_upper=bound)
    assert np.any(np.abs(free.qdot) > bound)  # the unbounded optimum violates them
    # The QP's answer, not its timing (a cold start on a loaded machine can pass 2 ms).
    options = {"time_budget": None} if method in ("osqp", "proxsuite") else {}
    result = make_solver(method, **options).solve(problem)
    assert not result.fallback, result.message
    assert np.all(np.abs(result.qdot) <= bound + 1e-6)
    assert result.contact_residual <= 1e-6
    assert result.task_residual >= free.task_residual - 1e-9  # bounds can only cost EE error


@pytest.mark.parametrize("method", ["kkt", "paper"])
@settings(max_examples=15)
@given(fraction=st.floats(0.05, 0.95))
def test_closed_forms_scale_into_the_bounds(method, fraction):
    free = make_solver(method).solve(panda_problem())
    bound = fraction * np.abs(free.qdot).max() * np.ones(7)
    result = make_solver(method).solve(panda_problem(qdot_lower=-bound, qdot_upper=bound))
    assert not result.fallback and np.all(np.abs(result.qdot) <= bound + 1e-12)
    if result.relaxed_level == "contact":  # the reaction alone exceeds the bounds
        # (or, for paper at the Panda's link 4, n_c < m: its form misses the contact anyway)
        assert result.status == "contact_relaxed" and result.method in (method, "lexicographic")
    else:  # the reaction is kept whole; only the task gave way
        assert result.contact_residual <= 1e-9
        assert result.status in ("scaled", "solved")
        assert result.task_residual >= free.task_residual - 1e-9


def test_scale_into_bounds_clips_when_zero_is_excluded():
    qdot, alpha, note = scale_into_bounds(
        np.array([1.0, -2.0]), np.array([0.5, -1.0]), np.array([2.0, 1.0])
    )
    np.testing.assert_array_equal(qdot, [1.0, -1.0])
    assert alpha == 0.0 and "clipped" in note
    qdot, alpha, _ = scale_into_bounds(np.array([1.0, -4.0]), None, np.array([2.0, 2.0]))
    assert alpha == 1.0 and np.array_equal(qdot, [1.0, -4.0])


def test_a_command_that_cannot_be_finite_stops():
    # A tiny but non-zero singular value and a huge contact velocity overflow to inf in the
    # exact solve (the paper's damped J_c^I stays finite, so it is not part of this check).
    J = np.eye(2)
    J_star = np.array([[1.0, 0.0], [0.0, 1e-8]])
    problem = SafetyProblem(J, [0.0, 0.0], J_star, 2, (0, 1), [0.0, 1e305])
    for method in ("kkt", "osqp", "proxsuite"):
        options = {} if method == "kkt" else {"max_iter": 50}
        with np.errstate(over="ignore", invalid="ignore"):
            result = make_solver(method, **options).solve(problem)
        assert result.status == "stopped" and result.fallback
        np.testing.assert_array_equal(result.qdot, [0.0, 0.0])
        assert "stopped" in result.message


@pytest.mark.parametrize(
    ("method", "options"),
    [
        ("simplex", {}),
        ("qpsolvers:nonexistent", {}),
        ("kkt", {"max_iter": 3}),
        ("osqp", {"no_such_setting": 1}),
        ("proxsuite", {"no_such_setting": 1}),
        ("kkt", {"priority": "contact"}),
        ("kkt", {"rcond": -1.0}),
        ("osqp", {"constraint_tol": 0.0}),
    ],
)
def test_bad_method_or_options_raise(method, options):
    with pytest.raises(ValueError):
        make_solver(method, **options)


def test_function_form_reuses_one_live_solver():
    from wbc.solvers import solve as solve_module

    problem = panda_problem()
    first = solve_safety_priority(problem, "proxsuite")
    before = solve_module.cached_solver_count()
    second = solve_safety_priority(problem, "proxsuite")
    assert solve_module.cached_solver_count() == before
    np.testing.assert_allclose(first.qdot, second.qdot, atol=1e-9)
    # Warm-started from the previous identical tick: no more iterations than the first one.
    assert second.iterations <= first.iterations
    with pytest.raises(ValueError):
        solve_safety_priority("not a problem", "kkt")  # type: ignore[arg-type]
