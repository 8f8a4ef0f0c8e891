"""The compiled ``kkt`` solve against its Python reference (the tick's own functions).

Where the minimiser is unique and the system well conditioned the two agree to 1e-10
relative, on the same path (direct range-space, direct KKT, null space), the same rank of the
hard rows and the same adaptive damping. Random problems, exactly rank-deficient hard rows
(a repeated row: the null-space path), and the tick's real rows on four robots.
"""

from __future__ import annotations

from functools import cache
from types import ModuleType

import numpy as np
import pytest
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import wbc
from wbc.compiled.kkt import KKTProblem, KKTSolve, compiled_solve, reference_solve
from wbc.solvers.damping import AdaptiveDamping

ADAPTIVE = (None, AdaptiveDamping())
REGULARIZATION = st.sampled_from([1e-9, 1e-6, 1e-3])
ENTRY = st.floats(-1.0, 1.0, allow_nan=False)


def _assert_equal(got: KKTSolve, expected: KKTSolve, rel: float = 1e-10) -> None:
    assert (got.path, got.rank) == (expected.path, expected.rank)
    assert got.extra_damping == pytest.approx(expected.extra_damping, rel=1e-9, abs=1e-15)
    scale = max(1.0, float(np.abs(expected.qdot).max()))
    assert np.abs(got.qdot - expected.qdot).max() <= rel * scale


def _system_condition(A: np.ndarray, C: np.ndarray, damping: float) -> float:
    """Condition number of the direct path's matrix (range-space or KKT form)."""
    m, n = A.shape
    K = C.shape[0]
    if m + K <= n:
        stacked = np.vstack([A, C])
        G = stacked @ stacked.T
        G[np.arange(m), np.arange(m)] += damping
        return float(np.linalg.cond(G, 1))
    kkt = np.block([[A.T @ A + damping * np.eye(n), C.T], [C, np.zeros((K, K))]])
    return float(np.linalg.cond(kkt, 1))


@st.composite
def problems(draw: st.DrawFn, dependent: bool = False) -> tuple[np.ndarray, ...]:
    n = draw(st.integers(2, 12))
    m = draw(st.sampled_from([2, 3, 6]))
    K = draw(st.integers(2 if dependent else 0, min(n, 6)))
    A = draw(arrays(float, (m, n), elements=ENTRY))
    C = draw(arrays(float, (K, n), elements=ENTRY))
    if dependent:
        C[-1] = 2.0 * C[0]  # exactly dependent (a power of two: no rounding)
    b = draw(arrays(float, m, elements=ENTRY))
    d = draw(arrays(float, K, elements=ENTRY))
    return A, b, C, d


@settings(max_examples=150, deadline=None, derandomize=True)
@given(problem=problems(), regularization=REGULARIZATION, adaptive=st.sampled_from(ADAPTIVE))
def test_random_problems_agree(
    core: ModuleType,
    problem: tuple[np.ndarray, ...],
    regularization: float,
    adaptive: AdaptiveDamping | None,
) -> None:
    A, b, C, d = problem
    expected = reference_solve(KKTProblem(A, b, C, d, regularization, adaptive=adaptive))
    cond = _system_condition(A, C, regularization + expected.extra_damping)
    # Away from the guard (FAST_RCOND = 1e-8; the two estimators may differ by a factor ~n),
    # and well conditioned, so that 1e-10 relative is above the round-off cond · 1e-16.
    assume(cond < 1e5 or cond > 1e11)
    got = compiled_solve(KKTProblem(A, b, C, d, regularization, adaptive=adaptive))
    assert got.path == expected.path
    event(f"{expected.path}, {'compared' if cond < 1e5 else 'ill-conditioned'}")
    if cond < 1e5:
        _assert_equal(got, expected)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(problem=problems(dependent=True), regularization=REGULARIZATION)
def test_dependent_hard_rows_take_the_null_space_path(
    core: ModuleType, problem: tuple[np.ndarray, ...], regularization: float
) -> None:
    A, b, C, d = problem
    s = np.linalg.svd(C, compute_uv=False)
    rank = int(np.count_nonzero(s > 1e-9 * s[0]))
    # The kept singular values well away from the rank threshold: a rank both sides agree on.
    assume(rank == C.shape[0] - 1 and s[rank - 1] > 1e-3 * s[0])
    expected = reference_solve(KKTProblem(A, b, C, d, regularization))
    assert expected.path == "null-space" and expected.rank == rank
    got = compiled_solve(KKTProblem(A, b, C, d, regularization))
    # Unique: the minimiser on the least-squares solutions of C x = d (ε > 0).
    N = np.linalg.svd(C)[2][rank:].T
    AN = A @ N
    cond = np.linalg.cond(AN.T @ AN + regularization * np.eye(N.shape[1]))
    # ... and no singular value of A N at round-off level (relative to |A|): damped_lstsq's
    # threshold is relative to σ_max(A N) itself, so where A N is zero up to round-off (the
    # task blind to ker C) both sides keep their own round-off and amplify it by 1/ε.
    sigma = np.linalg.svd(AN, compute_uv=False)
    assume(cond < 1e6 and bool((sigma > 1e-6 * max(np.linalg.norm(A, 2), 1e-300)).all()))
    _assert_equal(got, expected, rel=1e-10)


@cache
def _robot(name: str) -> wbc.Robot:
    return wbc.load_robot(name)


@pytest.mark.parametrize("name", ["planar4", "ur5", "panda", "talos"])
@settings(max_examples=20, deadline=None, derandomize=True)
@given(
    fractions=st.lists(st.floats(0.05, 0.95), min_size=44, max_size=44),
    pick=st.integers(0, 10_000),
    adaptive=st.sampled_from(ADAPTIVE),
)
def test_the_ticks_rows_agree_on_four_robots(
    core: ModuleType,
    name: str,
    fractions: list[float],
    pick: int,
    adaptive: AdaptiveDamping | None,
) -> None:
    """``A = J`` (EE task), ``C = S`` (one contact on a link, every operational axis)."""
    robot = _robot(name)
    lower, upper = robot.position_lower, robot.position_upper
    q = lower + np.asarray(fractions[: robot.nv]) * (upper - lower)
    J = robot.ee_jacobian(q)
    link = 1 + pick % robot.nv
    S, _ = robot.contact_jacobian(link)
    v_task = np.linspace(0.1, -0.2, J.shape[0])
    v_contact = np.linspace(-0.05, 0.05, S.shape[0])
    expected = reference_solve(KKTProblem(J, v_task, S, v_contact, 1e-9, adaptive=adaptive))
    got = compiled_solve(KKTProblem(J, v_task, S, v_contact, 1e-9, adaptive=adaptive))
    cond = _system_condition(J, S, 1e-9 + expected.extra_damping)
    assume(cond < 1e5 or cond > 1e11)
    assert got.path == expected.path
    event(expected.path)
    if cond < 1e5:
        _assert_equal(got, expected)


def test_no_hard_rows_is_eq_47(core: ModuleType) -> None:
    """``K = 0``: ``q̇ = J^I ṗ_o`` (Eq. 47), both sides, with and without the damping."""
    J = np.array([[1.0, 0.5, 0.2], [0.0, 1.0, 0.3]])
    v = np.array([0.1, -0.2])
    for adaptive in ADAPTIVE:
        expected = reference_solve(
            KKTProblem(J, v, np.zeros((0, 3)), np.zeros(0), 1e-9, adaptive=adaptive)
        )
        _assert_equal(
            compiled_solve(
                KKTProblem(J, v, np.zeros((0, 3)), np.zeros(0), 1e-9, adaptive=adaptive)
            ),
            expected,
        )
    assert expected.path == "direct-range"


def test_shape_errors_are_value_errors(core: ModuleType) -> None:
    with pytest.raises(ValueError, match="inconsistent shapes"):
        core.hard_soft_solve(
            np.eye(2), np.zeros(3), np.zeros((0, 2)), np.zeros(0), 1e-9, 1e-9, 0.0, 0.0
        )
