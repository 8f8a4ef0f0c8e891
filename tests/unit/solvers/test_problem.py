"""SafetyProblem validation and the stacked contact rows (wbc.solvers.problem)."""

import numpy as np
import pytest

from wbc.errors import InvalidInputError
from wbc.solvers.contact_rows import ContactRows
from wbc.solvers.problem import SafetyProblem

J = np.array([[1.0, 0.5, 0.2, 0.1], [0.0, 1.0, 0.4, 0.3]])
J_STAR = np.array([[0.7, 0.3, 0.0, 0.0], [0.2, 0.9, 0.0, 0.0]])


def test_contact_rows_select_the_contact_axes():
    problem = SafetyProblem(J, [2.5, 0.0], J_STAR, 2, (1,), [0.4])
    S, v = problem.contact_matrix()
    np.testing.assert_array_equal(S, J_STAR[[1]])  # S = Vᵀ J*
    np.testing.assert_array_equal(v, [0.4])
    assert problem.has_contact and problem.m == 2 and problem.n == 4
    np.testing.assert_array_equal(problem.contacts[0].upstream, [0, 1])


def test_several_contacts_stack_their_rows():
    other = np.array([[0.5, 0.0, 0.0, 0.0], [0.1, 0.0, 0.0, 0.0]])
    problem = SafetyProblem(
        J, [1.0, 0.0], [J_STAR, other], [2, 1], [(0, 1), (1,)], [[0.1, 0.2], [0.3]]
    )
    S, v = problem.contact_matrix()
    np.testing.assert_array_equal(S, np.vstack([J_STAR, other[[1]]]))
    np.testing.assert_array_equal(v, [0.1, 0.2, 0.3])


def test_no_contact_has_empty_rows():
    problem = SafetyProblem(J, [1.0, 0.0])
    S, v = problem.contact_matrix()
    assert S.shape == (0, 4) and v.shape == (0,) and not problem.has_contact


def test_inputs_are_copied_and_rows_read_only():
    J_in = J.copy()
    problem = SafetyProblem(J_in, [1.0, 0.0], J_STAR, 2, (0,), [0.1])
    J_in[0, 0] = 99.0
    assert problem.J[0, 0] == 1.0
    S, _ = problem.contact_matrix()
    with pytest.raises(ValueError):
        S[0, 0] = 1.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"J": np.ones(3)}, "2-D"),
        ({"v_task": [1.0]}, "v_task"),
        ({"v_task": [np.nan, 0.0]}, "NaN"),
        ({"J": np.array([[np.inf, 0, 0, 0], [0, 1, 0, 0]])}, "NaN or inf"),
        ({"regularization": -1e-9}, "regularization"),
        ({"regularization": np.nan}, "regularization"),
        ({"J_contact": np.ones((2, 3))}, "J_contact"),
        ({"J_contact": np.ones((2, 4))}, "downstream"),
        ({"n_upstream": 5}, "n_upstream"),
        ({"contact_axes": (2,)}, "contact_axes"),
        ({"contact_axes": (0, 0)}, "repeat"),
        ({"v_contact": [0.1, 0.2]}, "one entry per contact axis"),
        ({"v_contact": [np.inf]}, "NaN or inf"),
        ({"v_contact": None}, "must all be given"),
        ({"qdot_lower": np.zeros(3)}, "qdot_lower"),
        ({"qdot_lower": np.ones(4), "qdot_upper": np.zeros(4)}, "≤"),
        ({"qdot_upper": np.full(4, -np.inf)}, "qdot_upper"),
        ({"qdot_lower": np.array([np.nan, 0, 0, 0])}, "NaN"),
    ],
)
def test_bad_input_raises_a_clear_value_error(kwargs, match):
    base = dict(
        J=J, v_task=[1.0, 0.0], J_contact=J_STAR, n_upstream=2, contact_axes=(0,), v_contact=[0.1]
    )
    base.update(kwargs)
    with pytest.raises(ValueError, match=match):
        SafetyProblem(**base)


def test_mismatched_contact_sequences_raise():
    with pytest.raises(ValueError, match="same length"):
        SafetyProblem(J, [1.0, 0.0], [J_STAR, J_STAR], [2], [(0,), (1,)], [[0.1], [0.2]])


def test_contacts_given_as_rows_make_the_same_problem():
    fields = SafetyProblem(J, [1.0, 0.0], J_STAR, 2, (1,), [0.4], qdot_upper=np.ones(4))
    rows = SafetyProblem(J, [1.0, 0.0], qdot_upper=np.ones(4), contacts=fields.contacts)
    assert rows.contacts == fields.contacts
    for a, b in zip(rows.contact_matrix(), fields.contact_matrix(), strict=True):
        np.testing.assert_array_equal(a, b)
        assert not a.flags.writeable
    checked = ContactRows.checked("contact", 2, 4, J_STAR, 2, (1,), [0.4])
    np.testing.assert_array_equal(checked.rows, fields.contacts[0].rows)
    assert SafetyProblem(J, [1.0, 0.0], contacts=()).has_contact is False


def _rows(J_contact=J_STAR, v_contact=(0.4,)) -> ContactRows:
    return ContactRows(
        np.asarray(J_contact, dtype=float), np.arange(2), np.array([1]), np.array(v_contact)
    )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"contacts": [_rows()], "J_contact": J_STAR}, "not both"),
        ({"contacts": [J_STAR]}, "expected ContactRows"),
        ({"contacts": 3}, "sequence of ContactRows"),
        ({"contacts": [_rows(J_contact=np.ones((2, 3)))]}, "J_contact must have shape"),
        ({"contacts": [_rows(), _rows(J_contact=np.full((2, 4), np.nan))]}, "contact 1"),
        ({"contacts": [_rows(v_contact=(np.inf,))]}, "NaN or inf"),
        ({"contacts": [_rows(v_contact=(0.1, 0.2))]}, "one entry per contact axis"),
    ],
)
def test_bad_contact_rows_raise_a_clear_error(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        SafetyProblem(J, [1.0, 0.0], **kwargs)


def test_normal_rows_are_validated_copied_and_read_only():
    G = np.array([[0.7, 0.3, 0.0, 0.0]])
    problem = SafetyProblem(J, [1.0, 0.0], normal_rows=G, normal_lower=[-0.1])
    G[0, 0] = 9.0
    assert problem.has_normal_rows and problem.normal_rows[0, 0] == 0.7
    assert not problem.normal_rows.flags.writeable and not problem.normal_lower.flags.writeable
    one_row = SafetyProblem(J, [1.0, 0.0], normal_rows=[0.0, 1.0, 0.0, 0.0], normal_lower=0.0)
    assert one_row.normal_rows.shape == (1, 4) and one_row.normal_lower.shape == (1,)
    assert not SafetyProblem(J, [1.0, 0.0]).has_normal_rows


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"normal_rows": np.ones((1, 4))}, "together"),
        ({"normal_lower": [0.0]}, "together"),
        ({"normal_rows": np.ones((1, 3)), "normal_lower": [0.0]}, "shape"),
        ({"normal_rows": np.ones((2, 4)), "normal_lower": [0.0]}, "one entry per normal row"),
        ({"normal_rows": np.full((1, 4), np.nan), "normal_lower": [0.0]}, "NaN"),
        ({"normal_rows": np.ones((1, 4)), "normal_lower": [np.inf]}, "NaN or inf"),
    ],
)
def test_bad_normal_rows_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SafetyProblem(J, [1.0, 0.0], **kwargs)


def test_to_qpsolvers_is_the_same_qp_as_kkt():
    """``SafetyProblem.to_qpsolvers()`` solved by a bare backend gives the kkt minimiser."""
    import qpsolvers

    import wbc

    robot = wbc.load_robot("panda")
    q = np.array([0.1, -0.4, 0.2, -1.9, 0.1, 1.5, 0.7])
    robot.update(q)
    J_contact, upstream = robot.contact_jacobian(4)
    problem = wbc.SafetyProblem(
        J=robot.ee_jacobian(),
        v_task=np.array([0.05, -0.02, 0.03, 0.0, 0.1, 0.0]),
        J_contact=J_contact,
        n_upstream=upstream,
        contact_axes=(0, 1, 2),
        v_contact=np.array([0.0, -0.01, 0.02]),
    )
    qp = problem.to_qpsolvers()
    assert isinstance(qp, qpsolvers.Problem)
    S, rhs = problem.contact_matrix()
    np.testing.assert_array_equal(qp.A, S)
    np.testing.assert_array_equal(qp.b, rhs)
    x = qpsolvers.solve_problem(qp, solver="quadprog").x
    reference = wbc.make_solver("kkt").solve(problem).qdot
    np.testing.assert_allclose(x, reference, rtol=1e-9, atol=1e-12)
    free = wbc.SafetyProblem(J=robot.ee_jacobian(), v_task=np.ones(6) * 0.01).to_qpsolvers()
    assert free.A is None and free.b is None and free.lb is None and free.G is None
    # Non-penetration rows G q̇ ≥ h go to qpsolvers as −G q̇ ≤ −h and are met by the backend.
    G = J_contact[:1]
    guarded = wbc.SafetyProblem(
        J=robot.ee_jacobian(), v_task=np.ones(6) * 0.01, normal_rows=G, normal_lower=[0.02]
    ).to_qpsolvers()
    np.testing.assert_array_equal(guarded.G, -G)
    np.testing.assert_array_equal(guarded.h, [-0.02])
    x = qpsolvers.solve_problem(guarded, solver="quadprog").x
    assert float(G[0] @ x) >= 0.02 - 1e-9
