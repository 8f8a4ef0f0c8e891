"""The paper's experiment (Section 6) as one safety-priority solve, by every method.

4-DOF planar arm (0.4 m links), EE task 2.5 m/s along x and 0 along y, contact at the tip of
link 2 (its equivalent point, the origin of joint 3) with a 2-D contact velocity (contact axes
x and y, k = 2 = m). This case meets docs/equivalences.md §2, so the paper's closed form equals the
exact solution of the QP. Run: ``.venv/bin/python examples/paper_example.py``.
"""

from __future__ import annotations

import numpy as np

import wbc
from wbc.solvers import METHODS

BACKENDS = ("proxqp", "osqp", "daqp", "quadprog", "clarabel", "piqp")


def main() -> None:
    robot = wbc.load_robot("planar4")
    q = np.array([0.0, 1.5, 1.0, -1.5])  # elbow up; links 3-4 well away from alignment
    J = robot.ee_jacobian(q)
    J_star, upstream = robot.contact_jacobian(2)  # equivalent point of link 2
    v_task = np.array([2.5, 0.0])
    v_contact = np.array([-0.3, -0.1])  # contact admittance velocity: backing off the forearm
    problem = wbc.SafetyProblem(
        J, v_task, J_star, upstream, (0, 1), v_contact, regularization=1e-12
    )
    print(f"planar4 at q = {q}, contact at {robot.equivalent_point(2)[:2]} (tip of link 2)")
    print(f"methods: {METHODS}")
    print(
        f"{'method':20s} {'qdot [rad/s]':42s} {'contact res':>11s} {'EE res':>9s} "
        f"{'time [us]':>9s}  status"
    )
    methods = ["paper", "kkt", "osqp", "proxsuite", *(f"qpsolvers:{b}" for b in BACKENDS)]
    for method in methods:
        solver = wbc.make_solver(method)
        solver.solve(problem)  # first call sets a live QP solver up; time the next one
        result = solver.solve(problem)
        print(
            f"{method:20s} {np.array2string(result.qdot, precision=5):42s} "
            f"{result.contact_residual:11.2e} {result.task_residual:9.2e} "
            f"{result.solve_time * 1e6:9.1f}  {result.status}"
        )


if __name__ == "__main__":
    main()
