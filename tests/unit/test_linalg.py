"""Singularity-robust inverse and numerical rank (wbc.linalg)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from wbc.linalg import damped_lstsq, damped_pinv, matrix_rank, numerical_rank

# Entries on a grid: exact zeros and rank drops happen, subnormal-scale entries (where the
# relative rank threshold deliberately truncates) do not.
finite = st.integers(-24, 24).map(lambda k: k / 8.0)
shapes = st.tuples(st.integers(1, 6), st.integers(1, 7))


@settings(max_examples=40)
@given(st.data(), shapes, st.floats(1e-6, 1.0))
def test_damped_pinv_is_both_nakamura_forms(data, shape, damping):
    A = data.draw(arrays(float, shape, elements=finite))
    m, n = shape
    inv = damped_pinv(A, damping)
    left = np.linalg.solve(A.T @ A + damping * np.eye(n), A.T)
    right = A.T @ np.linalg.solve(A @ A.T + damping * np.eye(m), np.eye(m))
    assert inv.shape == (n, m)
    np.testing.assert_allclose(inv, right, atol=1e-8)
    np.testing.assert_allclose(inv, left, atol=1e-6)


@settings(max_examples=40)
@given(st.data(), shapes)
def test_zero_damping_is_moore_penrose(data, shape):
    A = data.draw(arrays(float, shape, elements=finite))
    np.testing.assert_allclose(damped_pinv(A, 0.0), np.linalg.pinv(A, rcond=1e-9), atol=1e-8)


@settings(max_examples=40)
@given(st.data(), shapes, st.floats(0.0, 1.0))
def test_damped_lstsq_zeroes_the_gradient(data, shape, damping):
    A = data.draw(arrays(float, shape, elements=finite))
    b = data.draw(arrays(float, shape[0], elements=finite))
    x = damped_lstsq(A, b, damping)
    np.testing.assert_allclose(x, damped_pinv(A, damping) @ b, atol=1e-9)
    gradient = A.T @ (A @ x - b) + damping * x
    assert np.abs(gradient).max() <= 1e-8 * (1.0 + np.abs(A).max() ** 2 * np.abs(x).max())


def test_damping_bounds_the_inverse_at_a_singularity():
    # A rank-1 matrix with a vanishing second singular value: the SR inverse stays bounded
    # by 1 / (2 √ε), the plain inverse of the near-singular one would not.
    for tiny in (1e-3, 1e-6, 1e-10):
        A = np.diag([1.0, tiny])
        damping = 1e-4
        assert np.linalg.norm(damped_pinv(A, damping), 2) <= 1.0 / (2.0 * np.sqrt(damping)) + 1e-12


def test_numerical_rank_of_a_rank_deficient_product():
    rng = np.random.default_rng(0)
    A = rng.standard_normal((5, 2)) @ rng.standard_normal((2, 7))
    assert matrix_rank(A) == 2
    assert matrix_rank(np.zeros((3, 4))) == 0
    assert matrix_rank(np.zeros((0, 4))) == 0
    assert numerical_rank(np.array([1.0, 1e-3, 1e-12])) == 2
    assert numerical_rank(np.array([1.0, 1e-3, 1e-12]), rcond=1e-2) == 1


def test_negative_damping_is_rejected():
    with pytest.raises(ValueError, match="damping"):
        damped_pinv(np.eye(2), -1.0)
    with pytest.raises(ValueError, match="damping"):
        damped_lstsq(np.eye(2), np.ones(2), -1e-9)
