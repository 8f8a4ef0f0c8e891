"""Rows of the tick's kernels, Python reference beside the compiled core (``_wbc_core``).

Two kernels of a ``kkt`` tick, each timed both ways on the same ticks by the same harness
(so the ratio is not a machine artefact), and the one-call tick's core call alone:

* ``kinematics`` — ``update(q)`` (joint Jacobians and frame placements), the EE Jacobian ``J``
  on the operational axes and the contact point's ``J*`` (Eq. 24): :class:`wbc.Robot` through
  Pinocchio's Python bindings, against :class:`_wbc_core.Kinematics`;
* ``kkt kernel`` — the closed-form solve on the tick's arrays
  (:func:`wbc.compiled.kkt.reference_solve`, built from the tick's own functions, against
  ``_wbc_core.hard_soft_solve``); not the whole ``SafetySolver.solve`` of the ``part:kkt
  solve`` row, which also builds the result.

Without the core there are no such rows (the bench prints the others).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from wbc.bench.harness import Variant
from wbc.bench.trajectories import Trajectory
from wbc.compiled import load_core
from wbc.compiled.kkt import KKTProblem, reference_solve
from wbc.compiled.model_export import compiled_kinematics
from wbc.controller.contact import Contact
from wbc.linalg import DEFAULT_RCOND
from wbc.robot import Robot
from wbc.solvers.problem import SafetyProblem


def compiled_part_variants(
    robot: Robot, trajectory: Trajectory, problems: Sequence[SafetyProblem]
) -> list[Variant]:
    """Four rows named ``part:<kernel>, python|compiled`` and the one-call tick's core call
    (:func:`core_tick_variant`); none without the core."""
    core = load_core()
    if core is None:
        return []
    kin = compiled_kinematics(robot.model)
    q, axes = trajectory.q, robot.axes
    link = robot.link_index(trajectory.contact_link)
    ee = robot.model.getFrameId(robot.ee_frame)
    points = []
    for k in range(trajectory.ticks):  # the contact point the tick uses, outside the timing
        robot.update(q[k])
        points.append(robot.equivalent_point(link))
    arrays = [(p.J, p.v_task, *p.contact_matrix(), p.regularization) for p in problems]
    kkt_problems = [KKTProblem(*a) for a in arrays]
    pick = slice(None) if axes.size == 6 else axes

    def kinematics_python(k: int) -> object:
        robot.update(q[k])
        return robot.ee_jacobian(), robot.point_jacobian(link, points[k])

    def kinematics_compiled(k: int) -> object:
        kin.update(q[k])
        return kin.frame_jacobian(ee, 2)[pick], kin.point_jacobian(link, points[k])[pick]

    def kkt_python(k: int) -> object:
        return reference_solve(kkt_problems[k])

    def kkt_compiled(k: int) -> object:
        J, v, S, d, eps = arrays[k]
        return core.hard_soft_solve(J, v, S, d, eps, DEFAULT_RCOND, 0.0, 0.0)

    return [
        Variant("part:kinematics, python", kinematics_python),
        Variant("part:kinematics, compiled", kinematics_compiled),
        Variant("part:kkt kernel, python", kkt_python),
        Variant("part:kkt kernel, compiled", kkt_compiled),
        core_tick_variant(robot, trajectory),
    ]


def core_tick_variant(robot: Robot, trajectory: Trajectory) -> Variant:
    """``part:one-call tick, core``: the compiled backend's one-call tick without its Python
    glue (the input checks, the goal, the ``Command``): ``_wbc_core.Tick.step`` alone on the
    bench's ticks (autonomous, one contact), the state carried from tick to tick as in the
    ``kkt, compiled`` row. The contact's onset runs once beforehand, through ``step()``."""
    from wbc.bench.controller import BENCH_OMEGA_MAX, BENCH_V_MAX, goal_for
    from wbc.controller import ControllerConfig, UnifiedController
    from wbc.controller.compiled_checked import AUTONOMOUS, CONTACT, GOAL_ROTATION

    config = ControllerConfig(
        period=trajectory.period, v_max=BENCH_V_MAX, omega_max=BENCH_OMEGA_MAX, backend="compiled"
    )
    controller = UnifiedController(robot, config)
    goal = goal_for(robot)
    link = trajectory.contact_link
    q, qdot = trajectory.q, trajectory.qdot
    forces = [np.ascontiguousarray(force) for force in trajectory.contact_force]
    points = [robot.equivalent_point(link, q=q_k) for q_k in q]
    contact = Contact(link, forces[-1], point=points[-1])
    controller.step(q[-1], qdot[-1], contacts=(contact,), mode="autonomous", target=goal)
    fast: Any = controller._tick
    fast.acquire(controller)
    if isinstance(goal, pin.SE3):
        position, rotation = goal.translation.copy(), goal.rotation.reshape(-1).copy()
        flags = AUTONOMOUS | GOAL_ROTATION | CONTACT
    else:
        position, rotation, flags = np.asarray(goal, dtype=float), np.zeros(0), AUTONOMOUS | CONTACT
    zeros, none, out = np.zeros(robot.m), np.zeros(0), np.empty(fast._core.output_size)
    step = fast._core.step

    def tick(k: int) -> object:
        return step(
            q[k], qdot[k], zeros, flags, position, rotation, none, forces[k], points[k], out
        )

    return Variant("part:one-call tick, core", tick)
