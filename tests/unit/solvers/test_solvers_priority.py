"""The priority order of every solve (docs/safety_model.md, "Priority order and solver fallbacks").

(a) joint velocity bounds > (b) non-penetration rows ``G q̇ ≥ h`` > (c) the contact equality
(Eq. 40) > (d) the EE task.
"""

from functools import cache

import numpy as np
import pytest

import wbc
from wbc.solvers import SafetyProblem, make_solver

QP_METHODS = ["osqp", "proxsuite", "qpsolvers:proxqp", "qpsolvers:daqp", "qpsolvers:osqp"]
ALL_METHODS = ["kkt", "paper", *QP_METHODS]
TOL = 1e-9


@cache
def robot(name: str) -> wbc.Robot:
    return wbc.load_robot(name)


def planar_case():
    rob = robot("planar4")
    q = np.array([0.3, 0.5, -0.4, 0.6])
    return rob, q, rob.ee_jacobian(q), np.array([0.2, -0.1])


@pytest.mark.parametrize("method", QP_METHODS)
def test_qp_methods_hold_normal_rows_beside_the_contact_equality(method):
    rob, q, J, v = planar_case()
    J2, up2 = rob.contact_jacobian(2)
    J3, up3 = rob.contact_jacobian(3)
    G = -J2[1:2]  # the free command moves link 2's point this way at 0.072 m/s
    assert (G @ np.linalg.pinv(J) @ v)[0] < -0.07
    solver = make_solver(method)
    free = SafetyProblem(J, v, normal_rows=G, normal_lower=[0.0])
    result = solver.solve(free)
    assert result.status == "solved" and not result.fallback
    assert (G @ result.qdot)[0] >= -TOL and result.normal_violation <= TOL
    contact = SafetyProblem(J, v, J3, up3, (0,), [0.05], normal_rows=G, normal_lower=[0.0])
    result = solver.solve(contact)
    assert result.status == "solved" and not result.fallback
    assert (G @ result.qdot)[0] >= -TOL
    assert result.contact_residual <= 1e-7
