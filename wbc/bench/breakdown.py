"""Where a tick's time goes: the pieces of a ``kkt`` controller tick, timed one by one.

Each part is a row of its own, interleaved with the others by the same harness, on the same
ticks. The parts are the calls :meth:`wbc.UnifiedController.step` makes, in its order:

* ``pinocchio kinematics`` — ``robot.update(q)`` (joint Jacobians and frame placements);
* ``ee_jacobian`` and ``contact_jacobian`` — ``J`` and ``J*`` (Eq. 24) from that data;
* ``SafetyProblem(...)`` — building and validating the problem (contact, bounds);
* ``kkt solve`` — ``make_solver("kkt").solve(problem)``.

What the whole tick costs beyond their sum is the admittance laws, input validation and the
``Command``.
"""

from __future__ import annotations

from collections.abc import Sequence

from wbc.bench.harness import Variant
from wbc.bench.trajectories import Trajectory
from wbc.robot import Robot
from wbc.solvers.problem import SafetyProblem


def part_variants(
    robot: Robot, trajectory: Trajectory, problems: Sequence[SafetyProblem]
) -> list[Variant]:
    """One row per part, named ``part:<what>``."""
    from wbc import make_solver

    q, link, axes = trajectory.q, trajectory.contact_link, trajectory.contact_axes
    solve = make_solver("kkt").solve

    def kinematics(k: int) -> None:
        robot.update(q[k])

    def ee_jacobian(k: int) -> object:
        return robot.ee_jacobian()

    def contact_jacobian(k: int) -> object:
        return robot.contact_jacobian(link)

    def build_problem(k: int) -> SafetyProblem:
        p = problems[k]
        c = p.contacts[0]
        return SafetyProblem(
            p.J, p.v_task, c.J_contact, c.upstream, axes, c.v_contact,
            qdot_lower=p.qdot_lower, qdot_upper=p.qdot_upper,
        )  # fmt: skip

    def kkt_solve(k: int) -> object:
        return solve(problems[k])

    return [
        Variant("part:pinocchio kinematics", kinematics),
        Variant("part:ee_jacobian", ee_jacobian),
        Variant("part:contact_jacobian", contact_jacobian),
        Variant("part:SafetyProblem(...)", build_problem),
        Variant("part:kkt solve", kkt_solve),
    ]
