"""The peer rows: pink's ``solve_ik`` with one ``FrameTask`` on the same robot and trajectory.

Two rows per backend:

* ``pink:<solver>`` — **a simpler job** than a wbc tick: no contact constraint, no admittance,
  no limits (``limits=[]``, i.e. the unconstrained IK velocity);
* ``pink+contact:<solver>`` — **like for like** with the safety-priority solve: the same task
  ``J q̇ ≈ ṗ_o``, the same regularisation ``ε`` (pink's ``damping``) and the same contact
  constraint ``S q̇ = ṗ_c`` as a hard equality (pink 4.4's ``solve_ik(..., constraints=[...])``).
  Both are small :class:`pink.tasks.Task` subclasses whose Jacobians (``J`` of Eq. 20 and
  ``S = Vᵀ J*`` of Eq. 24) are computed each tick from what ``Configuration.update`` left in
  the data. (A ``FrameTask`` would not be the same task: its ``log6`` error and Jacobian
  differ from ``ṗ_o T_s`` and ``J`` at first order in the step, ~2e-4 relative on these
  trajectories.) Its minimiser is the ``kkt`` one wherever the joint bounds of the wbc problem
  are inactive.

Each tick runs what a pink user runs: ``Configuration.update(q)`` (Pinocchio kinematics), a
new ``FrameTask`` target, and ``solve_ik`` (builds the QP and makes a fresh ``qpsolvers`` call).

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
from wbc.solvers.problem import DEFAULT_REGULARIZATION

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
    contact: bool = False,
) -> Variant:
    """A :class:`Variant` timing update + target + ``solve_ik``.

    Named ``pink:<solver>`` (no contact), or ``pink+contact:<solver>`` with ``contact=True``:
    the trajectory's contact as a hard equality constraint and ``damping = ε``.
    """
    from pink import Configuration, solve_ik
    from pink.tasks import FrameTask, Task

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
    # The robot's own data: its contact_jacobian reads what Configuration.update computed.
    data = robot.data if contact else model.createData()
    configuration = Configuration(model, data, trajectory.q[0], copy_data=False)
    twist = np.zeros(6)
    twist_axes = robot.axes
    tasks = [task]
    q, v_task = trajectory.q, trajectory.v_task
    link, rows = trajectory.contact_link, list(trajectory.contact_axes)

    class RowsTask(Task):
        """``A Δq = step`` (pink: ``J Δq = −gain · error``, gain 1), ``A`` read from the data."""

        def __init__(self, rows_of: Callable[[], np.ndarray], size: int) -> None:
            super().__init__(cost=1.0)
            self.rows_of = rows_of
            self.step = np.zeros(size)

        def compute_jacobian(self, configuration: Configuration) -> np.ndarray:
            return self.rows_of()

        def compute_error(self, configuration: Configuration) -> np.ndarray:
            return -self.step

        def __repr__(self) -> str:
            return f"RowsTask({self.step.size} rows)"

    constraint = RowsTask(lambda: robot.contact_jacobian(link)[0][rows], len(rows))
    velocity_task = RowsTask(robot.ee_jacobian, robot.m)
    constraints = [constraint] if contact else None
    v_contact = trajectory.v_contact

    def tick_alike(k: int) -> np.ndarray:
        configuration.update(q[k])
        velocity_task.step = v_task[k] * dt
        constraint.step = v_contact[k] * dt
        return solve_ik(
            configuration,
            [velocity_task],
            dt,
            solver=solver,
            limits=[],
            damping=DEFAULT_REGULARIZATION,
            constraints=constraints,
        )

    def tick(k: int) -> np.ndarray:
        configuration.update(q[k])
        pose = configuration.data.oMf[frame_id]
        twist[twist_axes] = v_task[k]
        target = pin.SE3(
            pin.exp3(twist[3:] * dt) @ pose.rotation, pose.translation + twist[:3] * dt
        )
        task.set_target(target)
        return solve_ik(configuration, tasks, dt, solver=solver, limits=[])

    if contact:
        return Variant(name=f"pink+contact:{solver}", tick=tick_alike, observe=observe)
    return Variant(name=f"pink:{solver}", tick=tick, observe=observe)
