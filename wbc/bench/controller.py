"""Controller rows: the whole :meth:`wbc.UnifiedController.step` per method.

One tick is what a user's 1 kHz loop calls: input validation, Pinocchio kinematics (``J``,
EE placement, the contact's ``J*``, Eq. 24), the EE admittance in autonomous mode (Eqs. 45–46
with the variable stiffness of Eq. 16), the contact admittance (Eq. 19, ``ṗ_c``), the
:class:`~wbc.solvers.problem.SafetyProblem` with the URDF velocity and position bounds, and
the solve. The measured ``q``, ``q̇`` and the contact force come from the trajectory; the
``Contact`` objects are built before the timed loop.

The command does not feed back into any admittance state (those see only the measured inputs),
so every method's controller solves the same problem on the same tick and ``q̇`` can be
compared with the ``kkt`` controller's. The contact residual is recomputed here from ``J*`` at
``q(k)`` and the ``ṗ_c`` the controller reports, not taken from the solver's own figure.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from wbc.bench.accuracy import relative_gaps
from wbc.bench.harness import Variant
from wbc.bench.trajectories import Trajectory, home_configuration
from wbc.chains import chain_columns
from wbc.compiled import core_available
from wbc.controller import Command, Contact, ControllerConfig, UnifiedController
from wbc.errors import InvalidInputError
from wbc.robot import Robot

#: Distance from the home EE position to the autonomous goal (m): far enough that the
#: variable stiffness stays below its cap (Eq. 16) and the admittance does real work.
GOAL_OFFSET = 0.1

#: Autonomous speed limits of the benchmark (Eq. 15): gentle enough that the joint-velocity
#: bounds stay inactive on every robot, so that every method solves the same equality QP and
#: the gap to ``kkt`` is an equivalence check (closed forms would otherwise scale, QPs clip).
BENCH_V_MAX = 0.1
BENCH_OMEGA_MAX = 0.2


def row_key(method: str, backend: str = "python") -> str:
    """Key of a tick row: the method, with ``", compiled"`` on the compiled backend."""
    return method if backend == "python" else f"{method}, {backend}"


def row_name(method: str) -> str:
    """Row label of a tick row (distinct from the solve-alone row of the same method)."""
    return f"tick:{method}"


#: Key suffix of the tick row with ``ControllerConfig.chain_reduction`` on (``kkt``, Python).
CHAINS = "chains"


def tick_backends() -> tuple[str, ...]:
    """The ``ControllerConfig.backend`` values timed: ``"compiled"`` too where it is built."""
    return ("python", "compiled") if core_available() else ("python",)


class CommandRecorder:
    """Collects, untimed, each tick's command: ``q̇``, ``ṗ_c``, the status."""

    def __init__(self, method: str, robot: Robot, trajectory: Trajectory) -> None:
        self.row_name = row_name(method)
        self.robot, self.trajectory = robot, trajectory
        ticks, n = trajectory.ticks, robot.nv
        self.qdot = np.full((ticks, n), np.nan)
        self.task_velocity = np.full((ticks, robot.m), np.nan)
        self.contact_velocity: list[np.ndarray | None] = [None] * ticks
        self.contact_axes: tuple[int, ...] = ()
        self.statuses: Counter[str] = Counter()

    def __call__(self, k: int, command: Command) -> None:
        self.qdot[k] = command.qdot
        self.task_velocity[k] = command.ee_velocity
        if command.contacts:
            state = command.contacts[0]
            self.contact_velocity[k] = state.velocity.copy()
            self.contact_axes = state.axes
        self.statuses[command.solve.status] += 1

    def accuracy(self, reference: np.ndarray) -> dict[str, Any]:
        """Worst-case contact residual, EE deviation and gap to the ``kkt`` controller."""
        robot, traj = self.robot, self.trajectory
        contact = np.zeros(traj.ticks)
        task = np.zeros(traj.ticks)
        for k in range(traj.ticks):
            robot.update(traj.q[k])
            task[k] = np.linalg.norm(robot.ee_jacobian() @ self.qdot[k] - self.task_velocity[k])
            v_contact = self.contact_velocity[k]
            if v_contact is None:
                raise InvalidInputError(f"{self.row_name}: the contact was not active on tick {k}")
            J_star, _ = robot.contact_jacobian(traj.contact_link)
            S = J_star[list(self.contact_axes)]
            contact[k] = np.max(np.abs(S @ self.qdot[k] - v_contact))
        gaps = relative_gaps(self.qdot, reference)
        return {
            "contact_residual": float(contact.max()),
            "task_residual": float(task.max()),
            "rel_gap_to_kkt": float(gaps.max()),
            "rel_gap_to_kkt_median": float(np.median(gaps)),
            "statuses": dict(self.statuses),
        }


def goal_for(robot: Robot) -> np.ndarray | pin.SE3:
    """Autonomous goal ``p_d``: the home EE pose moved by :data:`GOAL_OFFSET` (m) in x and y.

    Spatial arms with ``m = 6`` get an SE3 goal keeping the home orientation.
    """
    home = robot.ee_placement(home_configuration(robot))
    offset = np.array([1.0, 1.0, 0.0]) * GOAL_OFFSET / np.sqrt(2.0)
    if robot.kind == "spatial" and robot.m == 6:
        return pin.SE3(home.rotation, home.translation + offset)
    pose = robot.ee_pose()
    pose[:2] += offset[:2]
    return pose


def controller_variants(
    robot: Robot,
    trajectory: Trajectory,
    methods: Sequence[str],
    backends: Sequence[str] | None = None,
) -> tuple[list[Variant], dict[str, CommandRecorder]]:
    """One timed row per method and backend (:func:`tick_backends` by default): a controller
    each, all on the same robot model; keyed by :func:`row_key`. On a robot whose EE chain
    leaves joints out (Talos) also ``"kkt, chains"``: ``ControllerConfig.chain_reduction``."""
    # At the link's equivalent point: the contact Eq. 40 places there. Without a point the
    # whole link is held, and its proximal end can outrank the equality (contact_relaxed),
    # which is not what the equivalence rows compare.
    link = trajectory.contact_link
    contacts = [
        (Contact(link, force, point=robot.equivalent_point(link, q=q_k)),)
        for force, q_k in zip(trajectory.contact_force, trajectory.q, strict=True)
    ]
    goal = goal_for(robot)
    q, qdot = trajectory.q, trajectory.qdot
    variants, recorders = [], {}
    rows = [
        (m, b, False) for b in (tick_backends() if backends is None else backends) for m in methods
    ]
    if chain_columns(robot).size < robot.nv:  # a humanoid: the kkt tick on its chains too
        rows.append(("kkt", "python", True))
    for method, backend, chains in rows:
        controller = UnifiedController(
            robot,
            ControllerConfig(
                method=method,
                period=trajectory.period,
                v_max=BENCH_V_MAX,
                omega_max=BENCH_OMEGA_MAX,
                backend=backend,
                chain_reduction=chains,
            ),
        )
        key = f"{method}, {CHAINS}" if chains else row_key(method, backend)
        recorder = CommandRecorder(key, robot, trajectory)

        def tick(k: int, step=controller.step) -> Command:
            return step(q[k], qdot[k], contacts=contacts[k], mode="autonomous", target=goal)

        variants.append(Variant(name=recorder.row_name, tick=tick, observe=recorder))
        recorders[key] = recorder
    return variants, recorders
