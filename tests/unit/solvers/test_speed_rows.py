"""Speed rows ``G_s q̇ ≥ h_s`` (level (c′)): below the contact equality and the
non-penetration rows, above the task, for every method and the lexicographic solve."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wbc.errors import InvalidInputError
from wbc.solvers import SafetyProblem, make_solver
from wbc.solvers.lexicographic import lexicographic_solve
from wbc.solvers.priority import Levels

METHODS = ("kkt", "paper", "osqp", "proxsuite")
QP_METHODS = ("osqp", "proxsuite")
RNG = np.random.default_rng(0)
N = 4
J = RNG.normal(size=(2, N))
V_TASK = np.array([1.0, 0.5])
# A contact on the first two joints: S fixes them (two rows on two joints).
J_CONTACT = np.zeros((2, N))
J_CONTACT[:, :2] = RNG.normal(size=(2, 2))


def _solver(method: str):
    """The method without a wall-clock budget: no timing-dependent kkt fallback in tests."""
    return make_solver(method, time_budget=None) if method in QP_METHODS else make_solver(method)


def _contact_problem(speed_rows, speed_lower, **kwargs) -> SafetyProblem:
    return SafetyProblem(
        J,
        V_TASK,
        J_contact=J_CONTACT,
        n_upstream=2,
        contact_axes=[0, 1],
        v_contact=[0.5, 0.0],
        speed_rows=speed_rows,
        speed_lower=speed_lower,
        **kwargs,
    )


@pytest.mark.parametrize("method", METHODS)
def test_a_speed_row_limits_the_task(method):
    """``J₀ q̇ ≤ 0.3``: QPs hold only that direction, closed forms scale the whole task."""
    result = _solver(method).solve(SafetyProblem(J, V_TASK, speed_rows=-J[:1], speed_lower=[-0.3]))
    ee = J @ result.qdot
    assert ee[0] == pytest.approx(0.3, abs=1e-6)
    assert result.speed_violation <= 1e-6 and result.speed_relaxed == 0
    if method in QP_METHODS:
        assert ee[1] == pytest.approx(0.5, abs=1e-6)  # the other direction is untouched
    else:
        assert ee[1] == pytest.approx(0.15, abs=1e-9)  # scaled by 0.3
        assert result.status == "scaled"


@pytest.mark.parametrize("method", METHODS)
def test_the_contact_equality_outranks_a_conflicting_speed_row(method):
    """``S₀ q̇ = 0.5`` against ``S₀ q̇ ≤ 0.2``: the equality holds, the row gives way."""
    problem = _contact_problem(np.vstack([-J_CONTACT[:1], -J[:1]]), [-0.2, -0.3])
    result = _solver(method).solve(problem)
    np.testing.assert_allclose(J_CONTACT @ result.qdot, [0.5, 0.0], atol=1e-6)
    assert result.contact_residual <= 1e-6
    assert result.speed_relaxed == 1
    assert result.speed_violation == pytest.approx(0.3, abs=1e-6)
    assert (J @ result.qdot)[0] <= 0.3 + 1e-6  # the other row still holds the task
    assert result.status in ("solved", "scaled")


@pytest.mark.parametrize("method", METHODS)
def test_non_penetration_outranks_a_conflicting_speed_row(method):
    """A row that pushes out at ≥ 0.4 m/s against a speed row allowing 0.1 m/s there."""
    G = J_CONTACT[:1] + np.array([[0.0, 0.0, 0.3, 0.2]])
    problem = SafetyProblem(
        J, V_TASK, normal_rows=G, normal_lower=[0.4], speed_rows=-G, speed_lower=[-0.1]
    )
    result = _solver(method).solve(problem)
    assert float(G[0] @ result.qdot) >= 0.4 - 1e-6
    assert result.normal_violation <= 1e-6
    assert result.speed_violation > 0.0


def test_the_lexicographic_solve_gives_the_speed_rows_their_least_violation():
    """(c) > (c′) > (d): the contact holds, the speed rows are missed only by what it forces."""
    Gs = np.vstack([-J_CONTACT[:1], -J[:1]])
    levels = Levels.build(N, None, None, None, None, Gs, np.array([-0.2, -0.3]))
    result = lexicographic_solve(
        J, V_TASK, 1e-9, J_CONTACT, np.array([0.5, 0.0]), levels, 1e-10, 1e-9
    )
    np.testing.assert_allclose(J_CONTACT @ result.qdot, [0.5, 0.0], atol=1e-12)
    assert (J @ result.qdot)[0] == pytest.approx(0.3, abs=1e-9)
    assert (J @ result.qdot)[1] == pytest.approx(0.5, abs=1e-9)
    assert "gave way" in result.message


def test_a_qp_that_fails_falls_back_and_still_holds_the_rows():
    """OSQP stopped after one iteration: the kkt fallback scales the task into the rows."""
    solver = make_solver("osqp", max_iter=1, time_budget=None)
    result = solver.solve(_contact_problem(-J[:1], [-0.3]))
    assert result.fallback
    assert result.contact_residual <= 1e-9
    assert (J @ result.qdot)[0] <= 0.3 + 1e-9


def test_speed_rows_are_validated():
    with pytest.raises(InvalidInputError, match="speed_rows and speed_lower"):
        SafetyProblem(J, V_TASK, speed_rows=-J[:1])
    with pytest.raises(InvalidInputError, match="one entry per speed row"):
        SafetyProblem(J, V_TASK, speed_rows=-J, speed_lower=[0.0])
    with pytest.raises(ValueError, match="safety priority"):
        make_solver("osqp", priority="task").solve(
            SafetyProblem(J, V_TASK, speed_rows=-J[:1], speed_lower=[-0.3])
        )


@settings(derandomize=True, deadline=None, max_examples=30)
@given(
    seed=st.integers(0, 10**6),
    limit=st.floats(0.01, 2.0),
    method=st.sampled_from(METHODS),
)
def test_rows_hold_whenever_the_reaction_allows_it(seed, limit, method):
    """Random rows on a random contact problem with bounds: the contact equality is met as
    without the rows; the rows give way only to the reaction (to the solver tolerance)."""
    rng = np.random.default_rng(seed)
    Gs = rng.normal(size=(3, N))
    hs = -limit * np.ones(3)
    bounds = {"qdot_lower": -3.0 * np.ones(N), "qdot_upper": 3.0 * np.ones(N)}
    v_contact = rng.uniform(-0.3, 0.3, size=2)
    common = dict(J_contact=J_CONTACT, n_upstream=2, contact_axes=[0, 1], v_contact=v_contact)
    task = rng.normal(size=2) * 2.0
    solver = _solver(method)
    reaction = solver.solve(SafetyProblem(J, np.zeros(2), **common, **bounds))
    plain = solver.solve(SafetyProblem(J, task, **common, **bounds))
    result = solver.solve(SafetyProblem(J, task, **common, **bounds, speed_rows=Gs, speed_lower=hs))
    np.testing.assert_allclose(J_CONTACT @ result.qdot, J_CONTACT @ plain.qdot, atol=1e-6)
    if result.method == "lexicographic":
        # Least squared violation over the contact's solution set, which holds the reaction.
        def missed(x):
            return float(np.sum(np.maximum(hs - Gs @ x, 0.0) ** 2))

        assert missed(result.qdot) <= missed(reaction.qdot) + 1e-9
    else:
        # QP and scaled task: a row the reaction misses only keeps the task from adding to it.
        allowed = np.minimum(hs, Gs @ reaction.qdot)
        assert np.all(Gs @ result.qdot >= allowed - 1e-6)
    assert np.all(result.qdot >= -3.0 - 1e-9) and np.all(result.qdot <= 3.0 + 1e-9)
