"""The exact level solver (wbc/solvers/active_set.py): optimal, feasible, bit-deterministic."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from proxsuite import proxqp

from wbc.solvers.active_set import inequality_rows, solve_least_squares


def random_problem(seed: int, n: int, m: int, r: int, n_eq: int):
    """A least-squares QP whose start ``x0`` is feasible: rows through or below ``x0``."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(m, n))
    if m > 2:
        A[-1] = A[0]  # a repeated cost row: ``AᵀA`` may be singular
    b = rng.normal(size=m) * 3.0
    x0 = rng.uniform(-0.5, 0.5, size=n)
    E = rng.normal(size=(n_eq, n))
    e = E @ x0
    G = rng.normal(size=(r, n))
    h = G @ x0 - rng.choice([0.0, 0.3], size=r)  # some rows active at the start
    lower, upper = np.full(n, -1.0), np.full(n, 1.0)
    rows, rhs = inequality_rows(G, h, lower, upper)
    return A, b, E, e, rows, rhs, x0


def reference(A, b, mu, E, e, G, h):
    """The same QP with ProxSuite at tight tolerance (for the optimal cost only)."""
    n = A.shape[1]
    qp = proxqp.dense.QP(n, E.shape[0], G.shape[0])
    qp.settings.eps_abs = 1e-11
    qp.settings.eps_rel = 0.0
    qp.settings.verbose = False
    H = A.T @ A + (mu + 1e-12) * np.eye(n)
    qp.init(
        H,
        -(A.T @ b),
        E if E.shape[0] else None,
        e if E.shape[0] else None,
        G,
        h,
        np.full(h.size, 1e20),
    )
    qp.solve()
    return np.array(qp.results.x)


def cost(A, b, mu, x):
    return 0.5 * float(np.sum((A @ x - b) ** 2)) + 0.5 * mu * float(x @ x)


@settings(max_examples=40, derandomize=True, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(2, 12),
    m=st.integers(1, 8),
    r=st.integers(0, 10),
    n_eq=st.integers(0, 2),
    mu=st.sampled_from([0.0, 1e-9, 1e-3]),
)
def test_the_active_set_solution_is_feasible_and_optimal(seed, n, m, r, n_eq, mu):
    n_eq = min(n_eq, n - 1)
    A, b, E, e, G, h, x0 = random_problem(seed, n, m, r, n_eq)
    result = solve_least_squares(A, b, mu, E, e, G, h, x0)
    assert result.converged
    x = result.x
    assert (G @ x - h).min() >= -1e-12
    assert np.abs(E @ x - e).max(initial=0.0) <= 1e-12
    assert cost(A, b, mu, x) <= cost(A, b, mu, x0) + 1e-12
    ref = reference(A, b, mu, E, e, G, h)
    # No feasible point does better (ProxSuite's may sit ~1e-9 outside: compared loosely).
    assert cost(A, b, mu, x) <= cost(A, b, mu, ref) + 1e-7


def test_the_iteration_cap_keeps_a_feasible_point_and_says_so():
    A, b, E, e, G, h, x0 = random_problem(3, 10, 6, 10, 0)
    full = solve_least_squares(A, b, 0.0, E, e, G, h, x0)
    capped = solve_least_squares(A, b, 0.0, E, e, G, h, x0, max_iter=1)
    assert full.converged and full.iterations > 1
    assert not capped.converged
    assert (G @ capped.x - h).min() >= -1e-12
    assert cost(A, b, 0.0, capped.x) <= cost(A, b, 0.0, x0) + 1e-12


def test_the_solution_is_the_same_bits_in_every_thread():
    problems = [random_problem(seed, 12, 6, 10, 1) for seed in range(8)]

    def solve_all(_: int) -> list[bytes]:
        return [
            solve_least_squares(A, b, 1e-6, E, e, G, h, x0).x.tobytes()
            for A, b, E, e, G, h, x0 in problems
        ]

    alone = solve_all(0)
    with ThreadPoolExecutor(max_workers=4) as pool:
        for result in pool.map(solve_all, range(8)):
            assert result == alone
