"""The peer row: pink's ``solve_ik`` with one ``FrameTask`` on the same robot and trajectory.

Stated honestly, this is **a simpler job** than a wbc tick: no contact constraint, no
admittance, no limits (``limits=[]``, i.e. the unconstrained IK velocity). Each tick runs what
a pink user runs: ``Configuration.update(q)`` (Pinocchio kinematics), a new ``FrameTask``
target, and ``solve_ik`` (builds the QP and makes a fresh ``qpsolvers`` call).

The target is the current EE pose moved by the trajectory's EE task velocity over one period,
``T_target = (exp₃(ω T_s) R, p + v T_s)`` with ``ṗ_o = (v, ω)`` in world-aligned axes, so that
pink's dead-beat velocity (gain 1) is the unconstrained ``q̇ = J^I ṗ_o`` of Eq. 47.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from wbc.bench.harness import Variant
from wbc.bench.trajectories import Trajectory
from wbc.robot import Robot

#: qpsolvers backends pink is timed with; the report compares wbc to the fastest of them.
PINK_SOLVERS = ("daqp", "proxqp", "quadprog")


def pink_available() -> bool:
    try:
        import pink  # noqa: F401
    except ImportError:
        return False
    return True


def pink_variant(
    robot: Robot,
    trajectory: Trajectory,
    solver: str,
    observe: Callable[[int, np.ndarray], None] | None = None,
) -> Variant:
    """A :class:`Variant` named ``pink:<solver>`` timing update + target + ``solve_ik``."""
    from pink import Configuration, solve_ik
    from pink.tasks import FrameTask

    model = robot.model
    dt = trajectory.period
    frame_id = model.getFrameId(robot.ee_frame)
    planar = robot.kind == "planar"
    # Planar arms: position in the plane only (the EE frame's z is the world z).
    task = FrameTask(
        robot.ee_frame,
        position_cost=[1.0, 1.0, 0.0] if planar else 1.0,
        orientation_cost=0.0 if planar else 1.0,
    )
    configuration = Configuration(model, model.createData(), trajectory.q[0], copy_data=False)
    twist = np.zeros(6)
    twist_axes = robot.axes
    tasks = [task]
    q, v_task = trajectory.q, trajectory.v_task

    def tick(k: int) -> np.ndarray:
        configuration.update(q[k])
        pose = configuration.data.oMf[frame_id]
        twist[twist_axes] = v_task[k]
        target = pin.SE3(
            pin.exp3(twist[3:] * dt) @ pose.rotation, pose.translation + twist[:3] * dt
        )
        task.set_target(target)
        return solve_ik(configuration, tasks, dt, solver=solver, limits=[])

    return Variant(name=f"pink:{solver}", tick=tick, observe=observe)
