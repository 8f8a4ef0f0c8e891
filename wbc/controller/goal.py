"""Autonomous goals: parse a target, and the error ``Δ = p − p_d`` (Eq. 14) per axis.

Planar arms take an ``m``-vector (``x, y`` or ``x, y, θ``). Spatial arms take a 3-vector
position or a ``pinocchio.SE3``; with ``m = 6`` the orientation part of the error is
``−log3(R_d Rᵀ)`` (world frame), and a position-only target keeps the orientation that the
EE had when the target was first given (the controller latches it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from wbc.admittance.autonomous import orientation_error, wrap_angle
from wbc.errors import InvalidInputError
from wbc.robot import Robot


@dataclass(frozen=True, eq=False)
class Goal:
    """A validated target: position coordinates and, for ``m = 6``, an optional rotation."""

    position: np.ndarray  # planar: m-vector; spatial: 3-vector
    rotation: np.ndarray | None = None  # 3 × 3, spatial m = 6 only

    def same_as(self, other: Goal | None) -> bool:
        if other is None or not np.array_equal(self.position, other.position):
            return False
        if self.rotation is None or other.rotation is None:
            return self.rotation is None and other.rotation is None
        return bool(np.array_equal(self.rotation, other.rotation))


#: Largest accepted ``‖RᵀR − I‖∞`` of a target rotation (float32 sources are ~1e-7 off).
ROTATION_TOLERANCE = 1e-6


def check_rotation(rotation: np.ndarray) -> None:
    """``ValueError`` unless ``rotation`` is a rotation: ``RᵀR ≈ I`` and ``det R = +1``.

    Zeros, ``1e-300·I``, scaled, sheared or reflected matrices would give a NaN or a
    meaningless ``log3`` in the orientation error (Eq. 14's angular counterpart).
    """
    gram = np.abs(rotation.T @ rotation - np.eye(3)).max()
    if not gram <= ROTATION_TOLERANCE:
        raise InvalidInputError(
            f"target rotation is not orthonormal: max|RᵀR − I| = {gram:.3g} > "
            f"{ROTATION_TOLERANCE:g}"
        )
    if not np.linalg.det(rotation) > 0.0:
        raise InvalidInputError("target rotation is a reflection (det R = −1), not a rotation")


def parse_target(robot: Robot, target: object) -> Goal:
    """Validate ``target`` for ``robot``; ``ValueError`` with the expected form otherwise."""
    if target is None:
        raise InvalidInputError("autonomous mode needs a target (the goal p_d)")
    if robot.kind == "spatial" and isinstance(target, pin.SE3):
        position = np.array(target.translation, dtype=float)
        rotation = np.array(target.rotation, dtype=float) if robot.m == 6 else None
        finite = bool(np.all(np.isfinite(position)))
        finite = finite and (rotation is None or bool(np.all(np.isfinite(rotation))))
        if not finite:
            raise InvalidInputError("target SE3 contains NaN or inf")
        if rotation is not None:
            check_rotation(rotation)
        return Goal(position, rotation)
    size = robot.m if robot.kind == "planar" else 3
    try:
        position = np.array(target, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"target must be a {size}-vector, got {target!r}") from exc
    if position.shape != (size,):
        hint = " or a pinocchio.SE3" if robot.kind == "spatial" else ""
        raise InvalidInputError(f"target must be a {size}-vector{hint}, got shape {position.shape}")
    if not np.all(np.isfinite(position)):
        raise InvalidInputError(f"target contains NaN or inf: {position}")
    return Goal(position)


def goal_error(
    robot: Robot, placement: pin.SE3, goal: Goal, latched: np.ndarray | None
) -> np.ndarray:
    """``Δ = p − p_d`` on the ``m`` operational axes (angles wrapped, orientation by ``log3``)."""
    t = placement.translation
    if robot.kind == "planar":
        error = t[:2] - goal.position[:2]
        if robot.m == 3:
            theta = float(np.arctan2(placement.rotation[1, 0], placement.rotation[0, 0]))
            error = np.append(error, wrap_angle(theta - goal.position[2]))
        return error
    error = t - goal.position
    if robot.m == 3:
        return error
    goal_rotation = goal.rotation if goal.rotation is not None else latched
    if goal_rotation is None:
        raise InvalidInputError("a 6-D goal needs a rotation, or the latched one (none given)")
    return np.concatenate((error, orientation_error(placement.rotation, goal_rotation)))


def tracked_goal(
    robot: Robot, goal: Goal, previous: Goal | None, latched: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray | None]:
    """The goal error ``Δ`` at the robot's current placement, and the latched EE rotation.

    A 6-D goal without a rotation holds the EE rotation latched when the goal was first given
    (``previous`` the goal of the last tick, ``latched`` its rotation; docs/conventions.md).
    """
    placement = robot.ee_placement()
    same_goal = goal is previous or goal.same_as(previous)
    if robot.m == 6 and goal.rotation is None and not (same_goal and latched is not None):
        latched = placement.rotation.copy()
    return goal_error(robot, placement, goal, latched), latched
