"""The speed-row QP's exact finish (:mod:`wbc.solvers.speed_level`): ProxSuite and OSQP,
converged, stopped after one iteration or stopped by a tiny time budget, all give the QP's
minimiser, to rounding, on the nearly degenerate QPs of the ISO/TS 15066 rows (a 2-D task
on four joints, a 16-gon of rows per point, ``ε = 1e-9``)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from wbc.solvers import SafetyProblem, make_solver, proxsuite_solver

N = 4


def _problem(seed: int, speed: float) -> SafetyProblem:
    """A redundant 2-D task at ``speed`` with a 16-gon of speed rows on two random points."""
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(2, N))
    angles = 2.0 * np.pi * np.arange(16) / 16
    units = np.column_stack([np.cos(angles), np.sin(angles)])
    rows = [-(units @ rng.normal(size=(2, N))) for _ in range(2)]
    task = speed * rng.normal(size=2)
    return SafetyProblem(
        J,
        task,
        qdot_lower=-6.0 * np.ones(N),
        qdot_upper=6.0 * np.ones(N),
        speed_rows=np.vstack(rows),
        speed_lower=-np.full(32, 0.5),
    )


def _cost(problem: SafetyProblem, x: np.ndarray) -> float:
    r = problem.J @ x - problem.v_task
    return 0.5 * float(r @ r) + 0.5 * problem.regularization * float(x @ x)


@settings(derandomize=True, deadline=None, max_examples=25)
@given(seed=st.integers(0, 10**6), speed=st.floats(0.5, 5.0))
def test_every_backend_and_budget_gives_the_same_minimiser(seed, speed):
    problem = _problem(seed, speed)
    solvers = {
        "proxsuite": make_solver("proxsuite", time_budget=None),
        "osqp": make_solver("osqp", time_budget=None),
        "osqp, 1 iteration": make_solver("osqp", max_iter=1, time_budget=None),
        "proxsuite, 1 ns budget": make_solver("proxsuite", time_budget=1e-9),
    }
    results = {name: s.solve(problem) for name, s in solvers.items()}
    reference = results["proxsuite"].qdot
    for name, result in results.items():
        assert not result.fallback, name
        assert result.speed_violation <= 1e-9, name
        np.testing.assert_allclose(result.qdot, reference, atol=1e-8, err_msg=name)
    assert results["osqp, 1 iteration"].qp_missed
    # No worse than the kkt closed form with its task scaled into the rows.
    kkt = make_solver("kkt").solve(problem)
    assert _cost(problem, reference) <= _cost(problem, kkt.qdot) + 1e-12


def test_a_proxsuite_chunk_is_bounded_in_inner_iterations_too(monkeypatch):
    """The budget is read between chunks, so a chunk must be bounded: ``max_iter`` caps
    only ProxQP's outer iterations, and ``max_iter_in`` (default 1500) the inner ones of
    each. With a 1 ns budget exactly one chunk runs; on this nearly degenerate QP it stays
    within ``CHUNK_ITERATIONS · CHUNK_INNER_ITERATIONS`` and is still finished exactly."""
    problem = _problem(50, 5.0)
    cap = proxsuite_solver.CHUNK_ITERATIONS * proxsuite_solver.CHUNK_INNER_ITERATIONS
    chunked = make_solver("proxsuite", time_budget=1e-9).solve(problem)
    assert chunked.iterations is not None and chunked.iterations <= cap
    assert chunked.qp_missed and not chunked.fallback
    assert chunked.speed_violation <= 1e-9
    exact = make_solver("osqp", time_budget=None).solve(problem)
    np.testing.assert_allclose(chunked.qdot, exact.qdot, atol=1e-8)
    # Without the inner cap (ProxQP's own default) the same chunk runs far past it.
    monkeypatch.setattr(proxsuite_solver, "CHUNK_INNER_ITERATIONS", 1500)
    uncapped = make_solver("proxsuite", time_budget=1e-9).solve(problem)
    assert uncapped.iterations is not None and uncapped.iterations > cap
