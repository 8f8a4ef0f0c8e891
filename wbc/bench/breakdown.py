"""Where a tick's time goes: the pieces of a ``kkt`` controller tick, timed one by one.

Each part is a row of its own, interleaved with the others by the same harness, on the same
ticks. The parts are the calls :meth:`wbc.UnifiedController.step` makes, in its order:

* ``pinocchio kinematics`` — ``robot.update(q)`` (joint Jacobians and frame placements);
* ``ee_jacobian`` and ``contact_jacobian`` — ``J`` and ``J*`` (Eq. 24) from that data;
* ``SafetyProblem(contacts=...)`` — building the problem the way the tick does: the
  constructor given the contact set's :class:`~wbc.solvers.contact_rows.ContactRows` (their
  indices checked at contact onset), checking ``J``, ``ṗ_o``, the bounds, ``J*`` and ``ṗ_c``;
* ``SafetyProblem(...) validating (not in the tick)`` — the same constructor given the four
  contact fields, as a user calls it with their own arrays, for comparison: it also checks
  the contact's indices, which the tick does not do again;
* ``kkt solve`` — ``make_solver("kkt").solve(problem)``;
* on a robot whose EE chain leaves joints out (Talos), ``kkt solve, chain columns only``
  — the same solve of the problem restricted beforehand to the chain columns (what the
  arithmetic saves), and ``kkt solve, chain-reduced`` — the reduction as the tick runs it,
  its checks, restriction and padding included (:mod:`wbc.controller.chain_solve`);
* ``lapack dgesv (reference)`` — not a part of the tick: the raw LAPACK solve of the same
  problem's KKT system ``[[JᵀJ + εI, Sᵀ], [S, 0]]`` (assembled beforehand), the call floor a
  lean exact solve could reach; with the Pinocchio row it calibrates the machine.

What the whole tick costs beyond their sum is the admittance laws, input validation and the
``Command``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.linalg.lapack import dgesv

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
            p.J,
            p.v_task,
            c.J_contact,
            c.upstream,
            axes,
            c.v_contact,
            qdot_lower=p.qdot_lower,
            qdot_upper=p.qdot_upper,
        )

    def build_from_rows(k: int) -> SafetyProblem:
        p = problems[k]
        return SafetyProblem(
            p.J,
            p.v_task,
            regularization=p.regularization,
            qdot_lower=p.qdot_lower,
            qdot_upper=p.qdot_upper,
            contacts=p.contacts,
        )

    def kkt_solve(k: int) -> object:
        return solve(problems[k])

    systems = [_kkt_system(p) for p in problems]

    def lapack_reference(k: int) -> object:
        return dgesv(*systems[k])

    rows = [
        Variant("part:pinocchio kinematics", kinematics),
        Variant("part:ee_jacobian", ee_jacobian),
        Variant("part:contact_jacobian", contact_jacobian),
        Variant("part:SafetyProblem(contacts=...)", build_from_rows),
        Variant("part:SafetyProblem(...) validating (not in the tick)", build_problem),
        Variant("part:kkt solve", kkt_solve),
        Variant("part:lapack dgesv (reference)", lapack_reference),
    ]
    return rows + _chain_variants(robot, problems)


def _chain_variants(robot: Robot, problems: Sequence[SafetyProblem]) -> list[Variant]:
    """The ``kkt`` solve on the chain columns, alone and as the tick reduces (none where
    the EE chain is every joint)."""
    from wbc import make_solver
    from wbc.chains import chain_columns
    from wbc.controller.chain_solve import ChainReduction, restricted_problem
    from wbc.joint_rules import held_joints, mimic_followers

    if chain_columns(robot).size == robot.nv:
        return []
    solver = make_solver("kkt")
    reduction = ChainReduction(robot, held_joints(robot.model, mimic_followers(robot.urdf_path))[0])
    columns = np.unique(np.concatenate([chain_columns(robot), problems[0].contacts[0].upstream]))
    small = [restricted_problem(p, columns) for p in problems]

    def on_columns(k: int) -> object:
        return solver.solve(small[k])

    def reduced(k: int) -> object:
        return reduction.solve(solver, problems[k])

    return [
        Variant("part:kkt solve, chain columns only", on_columns),
        Variant("part:kkt solve, chain-reduced", reduced),
    ]


def _kkt_system(problem: SafetyProblem) -> tuple[np.ndarray, np.ndarray]:
    """``K [q̇; λ] = [Jᵀ ṗ_o; ṗ_c]`` with ``K = [[JᵀJ + εI, Sᵀ], [S, 0]]`` (Fortran order)."""
    S, v_contact = problem.contact_matrix()
    J, n, rows = problem.J, problem.n, S.shape[0]
    K = np.zeros((n + rows, n + rows), order="F")
    K[:n, :n] = J.T @ J + problem.regularization * np.eye(n)
    K[:n, n:] = S.T
    K[n:, :n] = S
    return K, np.concatenate([J.T @ problem.v_task, v_contact])
