"""The slowly varying test trajectory every benchmark row runs over.

Each tick ``k`` of a trajectory of ``T`` ticks carries a configuration, its velocity, an EE
task velocity ``ṗ_o`` and a contact admittance velocity ``ṗ_c`` (Eq. 21) for one active
contact, plus the contact force that the controller rows feed to their contact admittance.
Every signal is a sum of sinusoids with a whole number of cycles over ``T`` ticks, so the
trajectory is periodic: rounds restart at tick 0 without a jump, and the warm-up runs the
last ticks so that warm-started solvers enter tick 0 from its true predecessor.

Per joint ``j``: ``q_j(k) = q0_j + a_j sin(2π c_j k / T + φ_j)`` with ``c_j ∈ {1, 2, 3}``;
``q̇`` is its exact time derivative at the control period ``T_s``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.controller.config import DEFAULT_PERIOD
from wbc.controller.parameters import joint_bounds
from wbc.errors import InvalidInputError
from wbc.robot import Robot
from wbc.solvers.problem import SafetyProblem

#: A comfortable, non-singular home configuration per catalogue robot (others: mid-range).
HOME = {
    "planar4": {"joint1": 0.3, "joint2": 0.9, "joint3": 0.7, "joint4": 0.5},
    "ur5": {
        "shoulder_lift_joint": -1.2,
        "elbow_joint": 1.6,
        "wrist_1_joint": -1.9,
        "wrist_2_joint": -1.57,
        "wrist_3_joint": 0.3,
    },
    "panda": {
        "panda_joint2": -0.785,
        "panda_joint4": -2.356,
        "panda_joint6": 1.571,
        "panda_joint7": 0.785,
    },
    "talos": {
        "arm_left_1_joint": 0.3,
        "arm_left_2_joint": 0.4,
        "arm_left_4_joint": -1.2,
        "arm_right_1_joint": -0.3,
        "arm_right_2_joint": -0.4,
        "arm_right_4_joint": -1.2,
        "leg_left_4_joint": 0.3,
        "leg_right_4_joint": 0.3,
    },
}

#: The benchmark's contact link per robot: away from the rank-deficient joint-4 origin of the
#: Panda (docs/equivalences.md §4), on Talos' left arm chain (the EE's chain).
CONTACT_LINK = {"planar4": 2, "ur5": 3, "panda": 4, "talos": "arm_left_4_link"}


@dataclass(frozen=True)
class Trajectory:
    """``T`` ticks of inputs (one row per tick) for one robot and one active contact."""

    robot_name: str
    period: float
    q: np.ndarray  # T × n
    qdot: np.ndarray  # T × n
    v_task: np.ndarray  # T × m, ṗ_o
    v_contact: np.ndarray  # T × k, ṗ_c
    contact_force: np.ndarray  # T × 3, world-frame force on the contact link (N)
    contact_link: int | str
    contact_axes: tuple[int, ...]

    @property
    def ticks(self) -> int:
        return self.q.shape[0]


def home_configuration(robot: Robot) -> np.ndarray:
    """The robot's benchmark home: :data:`HOME` where known, else the middle of its limits."""
    lower, upper = robot.position_lower, robot.position_upper
    finite = np.isfinite(lower) & np.isfinite(upper) & (upper - lower < 1e3)
    q0 = np.where(finite, 0.5 * (lower + upper), 0.0)
    for joint, value in HOME.get(robot.name, {}).items():
        if robot.model.existJointName(joint):
            q0[robot.model.joints[robot.model.getJointId(joint)].idx_q] = value
    return q0


def make_trajectory(
    robot: Robot,
    ticks: int,
    period: float = DEFAULT_PERIOD,
    amplitude: float = 0.1,
    joint_speed: float = 0.3,
    task_speed: float = 0.05,
    contact_speed: float = 0.02,
    contact_force: float = 6.0,
) -> Trajectory:
    """Build the periodic test trajectory for ``robot``.

    Args:
        robot: the arm.
        ticks: ``T``, number of control ticks (one period of every signal).
        period: control period ``T_s`` (s).
        amplitude: joint excursion (rad), reduced where the limits are tighter.
        joint_speed: cap on each joint's speed (rad/s); short trajectories get a smaller
            excursion rather than a faster one, so every schedule stays slowly varying.
        task_speed: amplitude of ``ṗ_o`` (m/s and rad/s per axis).
        contact_speed: amplitude of ``ṗ_c`` (m/s per contact axis).
        contact_force: mean magnitude of the contact force (N); it never drops below half,
            so the contact stays active on every tick.
    """
    if ticks < 10:
        raise InvalidInputError(f"a trajectory needs at least 10 ticks, got {ticks}")
    n, m = robot.nv, robot.m
    lower, upper = robot.position_lower, robot.position_upper
    q0 = home_configuration(robot)
    margin = 0.05
    room = np.minimum(q0 - lower, upper - q0) - margin
    k = np.arange(ticks)[:, None]
    omega = 2.0 * np.pi * (1 + np.arange(n) % 3) / ticks  # rad per tick
    amp = np.clip(np.minimum(np.minimum(amplitude, room), joint_speed * period / omega), 0, None)
    phase = np.linspace(0.0, np.pi, n, endpoint=False)
    q = q0 + amp * np.sin(omega * k + phase)
    qdot = amp * omega / period * np.cos(omega * k + phase)

    axes = tuple(range(min(m, 3))) if robot.kind == "spatial" else tuple(range(m))
    task_omega = 2.0 * np.pi * (1 + np.arange(m) % 2) / ticks
    v_task = task_speed * np.sin(task_omega * k + np.linspace(0.5, 2.5, m))
    contact_omega = 2.0 * np.pi * 2 / ticks
    v_contact = contact_speed * np.cos(contact_omega * k + np.arange(len(axes)))
    direction = np.stack(
        [np.cos(contact_omega * k[:, 0]), np.sin(contact_omega * k[:, 0]), np.zeros(ticks)],
        axis=1,
    )
    if robot.kind == "spatial":
        direction[:, 2] = 0.5
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    magnitude = contact_force * (1.0 + 0.5 * np.sin(contact_omega * k))
    return Trajectory(
        robot_name=robot.name,
        period=period,
        q=q,
        qdot=qdot,
        v_task=v_task,
        v_contact=v_contact,
        contact_force=direction * magnitude,
        contact_link=CONTACT_LINK.get(robot.name, max(1, n // 2)),
        contact_axes=axes,
    )


def safety_problems(
    robot: Robot, trajectory: Trajectory, bounds: bool = True
) -> list[SafetyProblem]:
    """One :class:`SafetyProblem` per tick: ``J``, ``J*`` at ``q(k)``, ``ṗ_o(k)``, ``ṗ_c(k)``.

    Built ahead of the timed loops: the solver rows time the solve alone. With ``bounds`` the
    problem carries the joint-velocity bounds the controller passes by default (URDF speed
    limits, and the position limits reached over one period), so that a solve row and a tick
    row of the same method solve the same kind of QP.
    """
    speed_lo, speed_hi, pos_lo, pos_hi = joint_bounds(robot)
    problems = []
    for k in range(trajectory.ticks):
        lower = upper = None
        if bounds:
            q = trajectory.q[k]
            lower = np.minimum(np.maximum(speed_lo, (pos_lo - q) / trajectory.period), speed_hi)
            upper = np.maximum(np.minimum(speed_hi, (pos_hi - q) / trajectory.period), lower)
        robot.update(trajectory.q[k])
        J = robot.ee_jacobian()
        J_contact, upstream = robot.contact_jacobian(trajectory.contact_link)
        problems.append(
            SafetyProblem(
                J=J,
                v_task=trajectory.v_task[k],
                J_contact=J_contact,
                n_upstream=upstream,
                contact_axes=trajectory.contact_axes,
                v_contact=trajectory.v_contact[k],
                qdot_lower=lower,
                qdot_upper=upper,
            )
        )
    return problems


def minimiser_is_unique(problem: SafetyProblem, tol: float = 1e-9) -> bool:
    """``[J; S]`` has full column rank, ``J`` injective on ``ker S`` (docs/equivalences.md §1)."""
    S, _ = problem.contact_matrix()
    stacked = np.vstack([problem.J, S])
    singular = np.linalg.svd(stacked, compute_uv=False)
    return bool(stacked.shape[0] >= problem.n and singular[-1] > tol * max(singular[0], 1.0))
