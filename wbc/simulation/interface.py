"""What the scenario runner needs from a simulated arm, whatever engine integrates it.

A plant is a velocity-servoed arm among obstacles. Every control period ``T_s`` the runner
hands it a joint velocity command ``q̇_cmd`` (held, zero-order) and the plant

1. advances ``T_s`` of its own fine sub-steps through the **velocity servo**
   ``τ = sat_τmax(M(q) K_v (sat_q̇max(q̇_cmd) − q̇) + h(q, q̇))`` (computed-torque form, the
   URDF's velocity and effort limits), with ``M`` and ``h`` from the plant's *own* dynamics;
2. reports the measured state ``q``, ``q̇`` and the joint torque the drives applied
   (:attr:`TickResult.tau`, after saturation — what a joint-torque sensor behind the gearbox
   would read, the input a momentum observer needs);
3. reports every contact as a :class:`LinkForce`: the link (1-based, the body moved by joint
   ``i``), the force **on the robot** in the world frame (N) and the world point it acts at.

Two implementations: :class:`wbc.simulation.Plant` (Pinocchio ABA, capsule contacts with a
Hunt–Crossley law) and :class:`wbc.simulation.MujocoPlant` (MuJoCo, soft constraints set by
``solref``/``solimp``). :func:`make_plant` builds either by name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from wbc.robot import Robot

#: ``f(t, p_ee, v_ee) -> F_ee``: a world force (N) on the end effector, given its position/velocity.
EEForce = Callable[[float, np.ndarray, np.ndarray], np.ndarray]

#: Names :func:`make_plant` (and ``wbc reproduce --plant``) accept.
PLANTS: tuple[str, ...] = ("pinocchio", "mujoco")


@dataclass(frozen=True)
class LinkForce:
    """One contact report: the force of the obstacles on a link (world frame, N).

    Attributes:
        link: the touching link (1-based; link ``i`` is the body moved by joint ``i``).
        force: force **on the robot** at ``point`` (world axes, N).
        point: where it acts (world, m).
    """

    link: int
    force: np.ndarray
    point: np.ndarray


@dataclass(frozen=True)
class TickResult:
    """What happened during one control period.

    Attributes:
        tau: joint torque the servo applied at the last sub-step (N·m), after saturation.
        tau_saturated: per joint, whether the effort limit was hit at any sub-step.
        contact_force: total obstacle force on the robot at the end of the tick (3, N).
        contact_force_peak: largest ``‖contact_force‖`` over the tick's sub-steps (N).
        link_forces: the contact reports at the end of the tick (several may share a link).
        ee_force: the external end-effector force at the end of the tick (3, N).
        tau_mean: the applied joint torque averaged over the tick's sub-steps (N·m): its
            integral over the tick divided by the tick, what a momentum observer needs.
    """

    tau: np.ndarray
    tau_saturated: np.ndarray
    contact_force: np.ndarray
    contact_force_peak: float
    link_forces: tuple[LinkForce, ...]
    ee_force: np.ndarray
    tau_mean: np.ndarray | None = None


@runtime_checkable
class SimulatedPlant(Protocol):
    """The interface :func:`wbc.scenarios.runner.run_loop` drives.

    Attributes:
        robot: the arm (the controller's model; a plant never touches ``robot.data``).
        t: simulated time (s).
        q, qdot: measured joint positions (rad) and velocities (rad/s).
        joint_torque: the joint torque applied during the last sub-step (N·m).
    """

    robot: Robot
    t: float

    @property
    def q(self) -> np.ndarray: ...

    @property
    def qdot(self) -> np.ndarray: ...

    @property
    def joint_torque(self) -> np.ndarray: ...

    def advance(self, qdot_cmd: np.ndarray | None, duration: float) -> TickResult:
        """Hold ``qdot_cmd`` (``None``: drives off, zero torque) for ``duration`` seconds."""
        ...

    def ee_position(self) -> np.ndarray:
        """EE position (world, m) at the current state."""
        ...

    def ee_velocity(self) -> np.ndarray:
        """EE linear velocity (world, m/s) at the current state."""
        ...
