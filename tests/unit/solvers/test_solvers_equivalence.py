"""The equivalence checks between the solves (docs/equivalences.md).

Random configurations ``q`` and velocities on planar4 and the Panda. The QP solvers are held
across examples (live OSQP/ProxSuite: update + warm start), as the controller holds them.
"""

from functools import cache

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import wbc
from wbc.linalg import matrix_rank
from wbc.solvers import SafetyProblem, make_solver

QP_METHODS = ["osqp", "proxsuite"] + [
    f"qpsolvers:{b}" for b in ("proxqp", "osqp", "daqp", "quadprog", "clarabel", "piqp")
]
ALL_METHODS = ["kkt", "paper", *QP_METHODS]

# Fresh-call backends at ε = 1e-9 (H = JᵀJ + εI nearly singular) sometimes stop short: qpsolvers
# cannot pass ProxQP's eps_dual_inf (PROXQP_DUAL_INFEASIBLE, docs/equivalences.md §6), Clarabel
# reports AlmostSolved/NumericalError on a redundant arm, a cold OSQP may hit its limit. For them a
# *reported* fallback is the policy working (test_fresh_backends_rarely_fall_back bounds how often);
# the live OSQP/ProxSuite solvers must always solve.
MAY_FALL_BACK = {m for m in QP_METHODS if m.startswith("qpsolvers:")}

velocity = st.floats(-2.5, 2.5, allow_nan=False)
unit = st.floats(-1.0, 1.0, allow_nan=False)


@cache
def robot(name: str, m: int | None = None) -> wbc.Robot:
    return wbc.load_robot(name, m=m)


#: These tests check the QP's answer, not its timing: without the per-tick time budget
#: (a warm start from an unrelated random problem may need ~3000 iterations, ~16 ms).
#: The budget has its own tests (test_robustness_time_budget.py).
UNTIMED = {"time_budget": None}


@cache
def solver(method: str, priority: str = "safety") -> wbc.solvers.SafetySolver:
    # The equivalences are statements about one problem with one constant ε (several hold
    # as ε → 0): the adaptive damping near singularities (wbc.solvers.damping, tested in
    # tests/test_solvers_priority.py) would change ε differently per method's form.
    options = UNTIMED if method in ("osqp", "proxsuite") else {}
    return make_solver(method, priority=priority, adaptive_damping=None, **options)


def configuration(data, rob: wbc.Robot, **fixed: float) -> np.ndarray:
    lo, hi = np.maximum(rob.position_lower, -np.pi), np.minimum(rob.position_upper, np.pi)
    q = np.array([data.draw(st.floats(float(a), float(b))) for a, b in zip(lo, hi, strict=True)])
    for index, value in fixed.items():
        q[int(index[1:])] = value
    return q


def contact_problem(data, rob, link, axes, regularization=1e-9, **fixed) -> SafetyProblem:
    q = configuration(data, rob, **fixed)
    J = rob.ee_jacobian(q)
    J_star, upstream = rob.contact_jacobian(link)
    v_task = np.array([data.draw(velocity) for _ in range(rob.m)])
    v_contact = np.array([data.draw(unit) for _ in axes])
    return SafetyProblem(J, v_task, J_star, upstream, axes, v_contact, regularization)


def well_conditioned(A: np.ndarray, ratio: float = 1e-3) -> bool:
    """Full column rank with σ_min ≥ ratio · σ_max (the minimiser is unique and stable)."""
    s = np.linalg.svd(A, compute_uv=False)
    return A.shape[0] >= A.shape[1] and s[-1] >= ratio * s[0]


def regular(A: np.ndarray, ratio: float = 1e-3) -> bool:
    """Away from a singular configuration: the nonzero singular values keep a margin."""
    s = np.linalg.svd(A, compute_uv=False)
    return s[matrix_rank(A) - 1] >= ratio * s[0]


def full_row_rank(A: np.ndarray, ratio: float = 1e-3) -> bool:
    s = np.linalg.svd(A, compute_uv=False)
    return s.size == A.shape[0] and s[-1] >= ratio * s[0]


# (robot, m, contact link, contact axes): planar paper case, a 1-D contact, Panda wrist/elbow.
SCENARIOS = [
    ("planar4", 2, 2, (0, 1)),
    ("planar4", 2, 3, (1,)),
    ("planar4", 3, 3, (0, 1)),
    ("panda", 6, 4, (0, 1, 2)),
    ("panda", 6, 6, (0, 2)),
    ("panda", 3, 5, (0, 1, 2)),
]


# ---------------------------------------------------------------- 1. QP = kkt
@pytest.mark.parametrize("method", QP_METHODS)
@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda s: f"{s[0]}-m{s[1]}-link{s[2]}")
@settings(max_examples=12)
@given(data=st.data())
def test_qp_solvers_agree_with_kkt(method, scenario, data):
    name, m, link, axes = scenario
    problem = contact_problem(data, robot(name, m), link, axes)
    S, _ = problem.contact_matrix()
    # Singular configurations are the rank-deficient tests' business (section 4 below).
    assume(full_row_rank(S) and regular(np.vstack([problem.J, S])))
    exact = solver("kkt").solve(problem)
    result = solver(method).solve(problem)
    if result.fallback and method in MAY_FALL_BACK:
        assert result.status == "fallback" and result.method == "kkt"
        assert method.split(":")[1] in result.message
        np.testing.assert_array_equal(result.qdot, exact.qdot)
        return
    assert not result.fallback, result.message
    assert result.method == method and result.status == "solved"
    assert exact.contact_residual <= 1e-10 * max(1.0, np.abs(exact.qdot).max())
    assert result.contact_residual <= 1e-6
    # Near a singularity ‖q̇‖ is large and ε‖q̇‖² trades against the EE error at the level of
    # the solver tolerance: the tolerance is relative to the command.
    scale = max(1.0, np.linalg.norm(exact.qdot))
    assert result.task_residual <= exact.task_residual + 1e-6 * scale
    if well_conditioned(np.vstack([problem.J, S])):
        assert np.linalg.norm(result.qdot - exact.qdot) <= 1e-5 * scale


@pytest.mark.parametrize("method", [m for m in QP_METHODS if m.startswith("qpsolvers:")])
def test_fresh_backends_rarely_fall_back(method):
    rng = np.random.default_rng(7)
    fallbacks, trials = 0, 0
    for name, m, link, axes in SCENARIOS:
        rob = robot(name, m)
        lo, hi = np.maximum(rob.position_lower, -np.pi), np.minimum(rob.position_upper, np.pi)
        for _ in range(10):
            q = rng.uniform(lo, hi)
            J_star, upstream = rob.contact_jacobian(link, q=q)
            problem = SafetyProblem(
                rob.ee_jacobian(),
                rng.uniform(-2.5, 2.5, m),
                J_star,
                upstream,
                axes,
                rng.uniform(-1.0, 1.0, len(axes)),
            )
            exact, result = solver("kkt").solve(problem), solver(method).solve(problem)
            trials += 1
            fallbacks += result.fallback
            if not result.fallback:
                assert result.contact_residual <= 1e-6
                scale = max(1.0, np.linalg.norm(exact.qdot))
                assert result.task_residual <= exact.task_residual + 1e-6 * scale
    assert fallbacks <= 0.1 * trials


def test_live_solvers_are_updated_not_recreated():
    rob = robot("panda", 6)
    osqp_solver, prox = make_solver("osqp", **UNTIMED), make_solver("proxsuite", **UNTIMED)
    seen = set()
    for k, q2 in enumerate((0.3, 0.5, 0.7)):
        q = np.array([0.1, q2, 0.2, -1.5, 0.3, 1.2, 0.4])
        J = rob.ee_jacobian(q)
        J_star, up = rob.contact_jacobian(4)
        problem = SafetyProblem(J, np.full(6, 0.1 * k), J_star, up, (0, 1, 2), [0.1, 0, -0.1])
        exact = make_solver("kkt").solve(problem).qdot
        for s in (osqp_solver, prox):
            result = s.solve(problem)
            np.testing.assert_allclose(result.qdot, exact, atol=1e-6)
            seen.add((s.method, *(id(v) for v in s.live_solvers.values())))
    # One live solver per method for one structure, the same object on every tick.
    assert len(seen) == 2


# ---------------------------------------------------------------- 2. paper = kkt
# Cases meeting docs/equivalences.md §2: n_c = m, J_c invertible, (m − k) + (n − n_c) ≤ m. On the
# Panda (contact at the joint-7 origin) Eq. 40 never has one solution ([J; S] has rank 6 < 7): both
# forms then meet the constraint with the same EE error, and q̇ is compared only where unique.
PAPER_EXACT = [
    ("planar4", 2, 2, (0, 1)),  # the paper's experiment: tip of link 2, k = 2
    ("planar4", 3, 3, (0, 1, 2)),
    ("planar4", 3, 3, (1, 2)),
    ("panda", 6, 6, (0, 1, 2)),
]


@pytest.mark.parametrize("scenario", PAPER_EXACT, ids=lambda s: f"{s[0]}-m{s[1]}-k{len(s[3])}")
@settings(max_examples=30)
@given(data=st.data())
def test_paper_equals_kkt_when_eq32_spans_the_feasible_set(scenario, data):
    name, m, link, axes = scenario
    rob = robot(name, m)
    problem = contact_problem(data, rob, link, axes, regularization=1e-12)
    n_c, k = problem.contacts[0].upstream.size, len(axes)
    assert n_c == m and (m - k) + (rob.nv - n_c) <= m
    S, _ = problem.contact_matrix()
    J_c = problem.contacts[0].J_contact[:, :n_c]
    # Away from singular configurations (rank kept with margin), where the two regularised
    # solutions may legitimately differ by the choice each inverse makes.
    JS = np.vstack([problem.J, S])
    assume(well_conditioned(J_c) and regular(JS))
    paper, exact = solver("paper").solve(problem), solver("kkt").solve(problem)
    scale = max(1.0, np.linalg.norm(exact.qdot))
    assert paper.contact_residual <= 1e-6 * scale
    assert paper.task_residual == pytest.approx(exact.task_residual, abs=1e-6 * scale)
    if well_conditioned(JS):
        assert np.linalg.norm(paper.qdot - exact.qdot) <= 1e-6 * scale


# ---------------------------------------------------------------- 3. J_c full row rank
FULL_ROW_RANK = [
    ("planar4", 2, 3, (0, 1)),
    ("planar4", 2, 3, (1,)),
    ("planar4", 2, 4, (0,)),
    ("panda", 3, 4, (0, 1, 2)),
    ("panda", 6, 7, (0, 1, 2, 3)),
]


@pytest.mark.parametrize("scenario", FULL_ROW_RANK, ids=lambda s: f"{s[0]}-m{s[1]}-link{s[2]}")
@settings(max_examples=25)
@given(data=st.data())
def test_kkt_deviates_no_more_than_paper_when_jc_has_full_row_rank(scenario, data):
    name, m, link, axes = scenario
    problem = contact_problem(data, robot(name, m), link, axes, regularization=1e-12)
    n_c = problem.contacts[0].upstream.size
    assume(full_row_rank(problem.contacts[0].J_contact[:, :n_c]))
    paper, exact = solver("paper").solve(problem), solver("kkt").solve(problem)
    scale = max(1.0, np.abs(exact.qdot).max(), np.abs(paper.qdot).max())
    assert exact.contact_residual <= 1e-9 * scale
    assert paper.contact_residual <= 1e-6 * scale
    assert exact.task_residual <= paper.task_residual + 1e-8 * scale


# ---------------------------------------------------------------- 4. rank-deficient S, n_c < m
@pytest.mark.parametrize("method", ALL_METHODS)
@settings(max_examples=8)
@given(data=st.data())
def test_rank_deficient_contact_meets_its_feasible_part(method, data):
    # Panda, contact at the joint-4 origin (equivalent point of link 3), translation axes:
    # with q2 = 0 the axes of joints 1 and 3 align and S (3 × 7) has rank 2.
    problem = contact_problem(data, robot("panda", 6), 3, (0, 1, 2), q1=0.0)
    S, v_contact = problem.contact_matrix()
    assert matrix_rank(S) == 2
    exact = solver("kkt").solve(problem)
    result = solver(method).solve(problem)
    assert np.all(np.isfinite(result.qdot))
    assert result.rank_deficient and result.contact_rank == 2
    assert "feasible" in result.message
    # The reported residual is the true one.
    assert result.contact_residual == pytest.approx(np.abs(S @ result.qdot - v_contact).max())
    if method != "paper":
        assert method in MAY_FALL_BACK or not result.fallback, result.message
        assert result.feasible_contact_residual <= 1e-6
        # Meeting the feasible part = the least-squares minimum of ‖S q̇ − ṗ_c‖.
        best = np.linalg.norm(S @ np.linalg.lstsq(S, v_contact, rcond=None)[0] - v_contact)
        assert np.linalg.norm(S @ result.qdot - v_contact) <= best + 1e-6
        assert result.task_residual <= exact.task_residual + 1e-6


@pytest.mark.parametrize("method", ALL_METHODS)
@settings(max_examples=8)
@given(data=st.data())
def test_contact_with_fewer_joints_than_task_axes(method, data):
    # Panda m = 6, contact on link 2 (n_c = 2 < m): S (3 × 7) has rank ≤ 2.
    problem = contact_problem(data, robot("panda", 6), 2, (0, 1, 2))
    S, v_contact = problem.contact_matrix()
    result = solver(method).solve(problem)
    assert np.all(np.isfinite(result.qdot))
    assert result.contact_rank == matrix_rank(S) <= 2
    assert result.rank_deficient
    if method != "paper":
        assert result.feasible_contact_residual <= 1e-6, result.message


# ---------------------------------------------------------------- 5. no contact = Eq. 47
@pytest.mark.parametrize("method", ALL_METHODS)
@pytest.mark.parametrize("name", ["planar4", "panda"])
@settings(max_examples=10)
@given(data=st.data())
def test_no_contact_is_eq47(method, name, data):
    rob = robot(name)
    J = rob.ee_jacobian(configuration(data, rob))
    v_task = np.array([data.draw(velocity) for _ in range(rob.m)])
    eps = 1e-6
    result = solver(method).solve(SafetyProblem(J, v_task, regularization=eps))
    sr_inverse = J.T @ np.linalg.inv(J @ J.T + eps * np.eye(rob.m))  # Nakamura, Eq. 47
    np.testing.assert_allclose(result.qdot, sr_inverse @ v_task, atol=1e-9)
    assert result.contact_residual == 0.0 and not result.fallback


# ---------------------------------------------------------------- task priority
@pytest.mark.parametrize("method", ["paper", "osqp", "proxsuite", "qpsolvers:daqp"])
@settings(max_examples=10)
@given(data=st.data())
def test_task_priority_meets_the_task_and_matches_kkt(method, data):
    problem = contact_problem(data, robot("panda", 6), 5, (0, 1, 2))
    S, _ = problem.contact_matrix()
    assume(full_row_rank(problem.J))
    exact = solver("kkt", "task").solve(problem)
    result = solver(method, "task").solve(problem)
    assert result.priority == "task"
    if result.fallback:
        # Near a singular pose (commands of ~100 rad/s) OSQP can stop at "solved inaccurate";
        # the documented policy then reports it and uses kkt's command. Only there.
        assert method == "osqp" and np.linalg.cond(problem.J) > 1e2, result.message
        np.testing.assert_array_equal(result.qdot, exact.qdot)
        return
    scale = max(1.0, np.linalg.norm(exact.qdot))
    assert exact.task_residual <= 1e-9 * scale
    assert result.task_residual <= 1e-6 * scale
    assert np.linalg.norm(S @ result.qdot - problem.contact_matrix()[1]) <= (
        np.linalg.norm(S @ exact.qdot - problem.contact_matrix()[1]) + 1e-6 * scale
    )
    # Safety priority meets the contact instead; the two differ when both cannot hold.
    safety = solver("kkt").solve(problem)
    assert safety.contact_residual <= 1e-9 * max(1.0, np.linalg.norm(safety.qdot))
