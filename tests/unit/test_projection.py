"""Projection matrices B, L, V, W (Eqs. 23–29)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wbc
from wbc.projection import (
    contact_axes_selection,
    downstream_selection,
    free_axes_selection,
    stacked_axes_selection,
    union_upstream,
    upstream_selection,
)


def test_paper_example_eqs_26_to_29():
    # 4-DOF planar arm, contact on the 3rd member, contact space of dimension 1.
    np.testing.assert_array_equal(
        upstream_selection(4, 3), [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0]]
    )
    np.testing.assert_array_equal(downstream_selection(4, 3), [[0], [0], [0], [1]])
    np.testing.assert_array_equal(contact_axes_selection(2, 1), [[1], [0]])
    np.testing.assert_array_equal(free_axes_selection(2, 1), [[0], [1]])


@settings(max_examples=30)
@given(st.integers(1, 8), st.data())
def test_complements_span_the_space(n, data):
    upstream = data.draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=n, unique=True))
    B, L = upstream_selection(n, upstream), downstream_selection(n, upstream)
    # range(L) = ker(Bᵀ) and [B L] is a permutation: together they split R^n.
    np.testing.assert_array_equal(B.T @ L, np.zeros((len(upstream), n - len(upstream))))
    np.testing.assert_array_equal(np.hstack([B, L]) @ np.hstack([B, L]).T, np.eye(n))
    m = data.draw(st.integers(1, 6))
    axes = data.draw(st.lists(st.integers(0, m - 1), min_size=1, max_size=m, unique=True))
    V, W = contact_axes_selection(m, axes), free_axes_selection(m, axes)
    assert V.shape == (m, len(axes)) and W.shape == (m, m - len(axes))
    np.testing.assert_array_equal(V.T @ W, np.zeros((len(axes), m - len(axes))))
    x = np.arange(m, dtype=float)
    np.testing.assert_array_equal(V.T @ x, x[axes])  # Vᵀ lists the axes in ṗ_c's order


def test_contact_jacobian_times_b_is_the_upstream_block():
    robot = wbc.load_robot("planar4")
    J_star, upstream = robot.contact_jacobian(2, q=np.array([0.3, -0.5, 0.8, 0.1]))
    B = upstream_selection(robot.nv, upstream)
    np.testing.assert_array_equal(J_star @ B, J_star[:, :2])  # J_c = J* B (Eq. 24)


def test_stacked_selection_is_block_diagonal():
    V, W = stacked_axes_selection(2, [[1], [0, 1]])
    np.testing.assert_array_equal(V, [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    np.testing.assert_array_equal(W, [[1], [0], [0], [0]])
    np.testing.assert_array_equal(
        union_upstream(4, [np.array([0, 1]), np.array([0, 2])]), [0, 1, 2]
    )


@pytest.mark.parametrize(
    "call",
    [
        lambda: upstream_selection(4, 5),
        lambda: upstream_selection(4, [0, 4]),
        lambda: downstream_selection(4, [1, 1]),
        lambda: contact_axes_selection(2, [2]),
        lambda: free_axes_selection(3, [-1]),
    ],
)
def test_bad_indices_raise(call):
    with pytest.raises(ValueError):
        call()
