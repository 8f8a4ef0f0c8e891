"""Every QP with inequalities is finished exactly (:mod:`wbc.solvers.exact_finish`): ProxSuite,
OSQP and a qpsolvers backend give the same unique minimiser, to rounding, on redundant tasks
(``ε = 1e-9``: the cost is flat to 1e-9 along the null space) whose velocity bounds and
non-penetration rows are active, with and without a contact equality."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from wbc.solvers import SafetyProblem, make_solver
from wbc.solvers.active_set import inequality_multipliers
from wbc.solvers.exact_finish import exact_qp_rows

N = 7
BACKENDS = ("proxsuite", "osqp", "qpsolvers:proxqp")


def _problem(seed: int, speed: float, contact: bool) -> SafetyProblem:
    """A 3-D task on 7 joints, fast enough that its bounds (±1 rad/s) and two rows bind."""
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(3, N))
    task = speed * rng.normal(size=3)
    rows = rng.normal(size=(2, N))
    fields: dict[str, object] = {}
    if contact:
        fields = {
            "J_contact": rng.normal(size=(3, N)),
            "n_upstream": N,
            "contact_axes": (0,),
            "v_contact": [0.1 * rng.normal()],
        }
    return SafetyProblem(
        J,
        task,
        qdot_lower=-np.ones(N),
        qdot_upper=np.ones(N),
        normal_rows=rows,
        normal_lower=-0.2 * np.ones(2),
        **fields,  # type: ignore[arg-type]
    )


@settings(derandomize=True, deadline=None, max_examples=30)
@given(seed=st.integers(0, 10**6), speed=st.floats(1.0, 8.0), contact=st.booleans())
def test_every_backend_gives_the_same_kkt_point(seed, speed, contact):
    problem = _problem(seed, speed, contact)
    results = {m: make_solver(m, time_budget=None) for m in BACKENDS[:2]}
    results["qpsolvers:proxqp"] = make_solver("qpsolvers:proxqp")
    solved = {m: s.solve(problem) for m, s in results.items()}
    reference = solved["proxsuite"]
    for method, result in solved.items():
        assert not result.fallback, method
        assert result.exact_finish in ("active set", "active-set method"), method
        np.testing.assert_allclose(result.qdot, reference.qdot, atol=1e-9, err_msg=method)
    # The finished point is the KKT point: feasible and with non-negative multipliers.
    x = reference.qdot
    solver = make_solver("proxsuite", time_budget=None)
    S, v_contact = problem.contact_matrix()
    hard_soft = solver._hard_soft(problem, S, v_contact)
    A, b, mu, E, e, G, h = exact_qp_rows(hard_soft)
    assert float((G @ x - h).min()) >= -1e-10
    if E.shape[0]:
        assert float(np.abs(E @ x - e).max()) <= 1e-10
    active = np.flatnonzero(G @ x - h <= 1e-9)
    if active.size:
        multipliers, scale = inequality_multipliers(A, b, mu, E, G[active], x)
        assert float(multipliers.min()) >= -1e-8 * scale


def test_the_rows_are_active_on_these_problems():
    """The property above is about active inequalities: most of its problems have some."""
    active = 0
    for seed in range(10):
        x = make_solver("osqp", time_budget=None).solve(_problem(seed, 4.0, False)).qdot
        active += int(np.any(np.abs(x) >= 1.0 - 1e-9))
    assert active >= 8
