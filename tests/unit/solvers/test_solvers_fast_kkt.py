"""The kkt fast path (wbc.solvers.kkt.FastKKT): same minimiser as the SVD path, or it declines."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.solvers import SafetyProblem, make_solver
from wbc.solvers.kkt import FastKKT, full_row_rank, solve_constrained_lsq

# (m, K, n): the KKT form (m + K > n, Panda-like) and the range-space form (m + K ≤ n).
SHAPES = [(6, 3, 7), (2, 2, 4), (6, 3, 12), (2, 0, 4), (6, 0, 7)]


def random_problem(seed: int, m: int, K: int, n: int):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(m, n)), rng.normal(size=m), rng.normal(size=(K, n)), rng.normal(size=K)


@pytest.mark.parametrize("shape", SHAPES)
@settings(max_examples=20)
@given(seed=st.integers(0, 2**32 - 1), eps=st.sampled_from([0.0, 1e-9, 1e-3]))
def test_fast_solve_is_the_svd_paths_minimiser(shape, seed, eps):
    A, b, C, d = random_problem(seed, *shape)
    fast = FastKKT(*shape)
    x = fast.solve(A, b, C, d, eps)
    if x is None:  # declined: only for an ill-conditioned draw
        stacked = np.vstack([A, C])
        assert np.linalg.cond(stacked @ stacked.T if fast.range_form else stacked) > 1e5
        return
    reference = solve_constrained_lsq(A, b, C, d, eps)
    np.testing.assert_allclose(x, reference, rtol=1e-9, atol=1e-10 * np.abs(reference).max())
    if C.shape[0]:
        assert np.abs(C @ x - d).max() <= 1e-10 * max(1.0, np.abs(x).max())
    # The buffers are reused: a second call on the same data gives the same bits.
    np.testing.assert_array_equal(fast.solve(A, b, C, d, eps), x)


@pytest.mark.parametrize("shape", [(6, 3, 7), (6, 3, 12)])
def test_fast_solve_declines_a_rank_deficient_constraint(shape):
    A, b, C, d = random_problem(1, *shape)
    C[2] = C[0] + C[1]  # three rows, rank two
    assert FastKKT(*shape).solve(A, b, C, d, 1e-9) is None
    assert not full_row_rank(C)


def test_fast_solve_declines_a_non_unique_minimiser():
    # m + K > n but A is not injective on ker C: the KKT matrix is singular up to ε.
    A, b, C, d = random_problem(2, 6, 3, 7)
    A[:, 6] = 0.0
    C[:, 6] = 0.0  # joint 7 moves neither the task nor the contact
    assert FastKKT(6, 3, 7).solve(A, b, C, d, 1e-9) is None


def test_full_row_rank_test():
    rng = np.random.default_rng(3)
    assert full_row_rank(rng.normal(size=(3, 7)))
    assert full_row_rank(np.zeros((0, 4)))
    assert not full_row_rank(np.array([[1.0, 0.0], [0.0, 1e-8]]))  # cond 1e8: not shown
    assert not full_row_rank(rng.normal(size=(4, 3)))  # more rows than columns
    assert not full_row_rank(np.zeros((2, 5)))


@pytest.mark.parametrize("method", ["kkt", "proxsuite", "osqp", "paper"])
def test_problem_from_contact_rows_solves_like_the_one_from_fields(method):
    robot = wbc.load_robot("panda")
    robot.update(robot.neutral() + 0.3)
    J = robot.ee_jacobian()
    J_star, upstream = robot.contact_jacobian(4)
    v_task, v_contact = np.linspace(-0.1, 0.1, 6), np.array([0.02, -0.01, 0.03])
    bound = np.full(7, 2.0)
    checked = SafetyProblem(
        J, v_task, J_star, upstream, (0, 1, 2), v_contact, qdot_lower=-bound, qdot_upper=bound
    )
    from_rows = SafetyProblem(
        J, v_task, qdot_lower=-bound, qdot_upper=bound, contacts=checked.contacts
    )
    assert from_rows.has_contact and from_rows.has_bounds and from_rows.n == 7
    first = make_solver(method).solve(checked)
    second = make_solver(method).solve(from_rows)
    np.testing.assert_array_equal(first.qdot, second.qdot)
    assert first.status == second.status
