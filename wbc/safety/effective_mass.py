"""The robot's effective mass at a link point and the ISO/TS 15066 speed limit it implies.

**Effective mass.** A force ``F u`` (unit direction ``u``) on a point ``p`` fixed on a link
changes the joint velocities by ``δq̇ = M(q)⁻¹ J_pᵀ u F δt`` during a short impulse, so the
point's speed along ``u`` changes by ``uᵀ J_p M⁻¹ J_pᵀ u F δt``. The robot therefore reacts at
``p`` along ``u`` like a free mass (the operational-space inertia of Khatib, projected on ``u``)

    m_u = (uᵀ J_p M(q)⁻¹ J_pᵀ u)⁻¹.

``J_p`` is the 3 × n linear Jacobian of the point. ``M⁻¹`` is never formed: Pinocchio's
sparse Cholesky factorisation of ``M`` (``pinocchio.cholesky.decompose``, which exploits the
kinematic tree) is solved against ``J_pᵀ u``. A direction the point cannot move along
(``J_pᵀ u = 0``) has an infinite effective mass.

**Speed limit (ISO/TS 15066:2016, Annex A.3).** A transient contact is modelled as a linear
spring ``k`` (the body region's effective spring constant) between two free masses, the robot
``m_u`` and the body region ``m_H``, with the reduced mass ``μ = (1/m_H + 1/m_u)⁻¹``. The
energy ``½ μ v²`` of the relative speed ``v`` is all stored in the spring at the force peak,
``F²/(2k)``, so

    F_peak = v √(μ k),        v_max = F_max / √(μ k).

The standard's own estimate of the robot mass (half the moving mass plus the payload) is
replaced here by the exact ``m_u`` of the contact point along the impact direction.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from wbc.errors import InvalidInputError
from wbc.kinematics import point_linear_jacobian
from wbc.robot import Robot
from wbc.safety.body_model import BodyRegion, body_region

#: ``uᵀ J M⁻¹ Jᵀ u`` below this (1/kg) is "the point cannot move along u": infinite mass.
MOBILITY_TOLERANCE = 1e-12


def _vector3(name: str, value: Sequence[float] | np.ndarray) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} must be a finite 3-vector, got {value!r}")
    return arr


def mobility(model: pin.Model, data: pin.Data, q: np.ndarray, J: np.ndarray) -> np.ndarray:
    """``J M(q)⁻¹ Jᵀ`` (the inverse operational-space inertia) by a Cholesky solve of ``M``.

    ``J`` is any k × n Jacobian. ``M`` is computed by CRBA and factorised in place in ``data``
    (Pinocchio's tree-sparse ``L D Lᵀ``); its inverse is never formed.
    """
    pin.crba(model, data, q)
    pin.cholesky.decompose(model, data)
    X = np.column_stack([pin.cholesky.solve(model, data, row.copy()) for row in J])
    W = J @ X
    return 0.5 * (W + W.T)


def effective_mass(
    robot: Robot,
    q: np.ndarray,
    link: int | str,
    point: Sequence[float] | np.ndarray,
    direction: Sequence[float] | np.ndarray,
    frame: str = "world",
) -> float:
    """Effective mass ``m_u = (uᵀ J_p M⁻¹ J_pᵀ u)⁻¹`` (kg) of a link point along ``direction``.

    Args:
        robot: the arm (its ``data`` is overwritten).
        q: configuration.
        link: the link the point is fixed on (1-based index or name).
        point: the point, world coordinates (``frame="world"``/``"local_world_aligned"``) or
            coordinates in the link's joint frame (``frame="local"``).
        direction: the impact direction ``u`` in the same frame's axes (normalised here).
        frame: the frame ``point`` and ``direction`` are expressed in.

    Returns:
        ``m_u`` in kg, ``math.inf`` when the point cannot move along ``u``.
    """
    q = robot.check_q(q)
    joint = robot.link_index(link)
    p = _vector3("point", point)
    u = _vector3("direction", direction)
    norm = float(np.linalg.norm(u))
    if norm == 0.0:
        raise InvalidInputError("direction must be non-zero")
    pin.computeJointJacobians(robot.model, robot.data, q)
    J = point_linear_jacobian(robot.model, robot.data, joint, p, frame)
    inverse_mass = float(mobility(robot.model, robot.data, q, ((u / norm) @ J)[None, :])[0, 0])
    return math.inf if inverse_mass <= MOBILITY_TOLERANCE else 1.0 / inverse_mass


def worst_case_effective_mass(W: np.ndarray) -> float:
    """Largest effective mass over every direction the point can move along (kg).

    ``W = J M⁻¹ Jᵀ`` (3 × 3, :func:`mobility`). Along a unit ``u`` the mass is ``1/(uᵀ W u)``,
    largest along the eigenvector of the smallest eigenvalue of ``W``; eigenvalues under
    :data:`MOBILITY_TOLERANCE` (relative to the largest) are directions the point cannot move
    along (e.g. out of a planar arm's plane) and are skipped, since no speed is possible there.
    """
    eig = np.linalg.eigvalsh(W)
    top = float(eig[-1])
    if top <= MOBILITY_TOLERANCE:
        return math.inf
    moving = eig[eig > MOBILITY_TOLERANCE * max(1.0, top)]
    return 1.0 / float(moving[0])


def reduced_mass(human_mass: float, robot_mass: float) -> float:
    """``μ = (1/m_H + 1/m_u)⁻¹`` (kg); ``m_u = inf`` gives ``m_H``."""
    if not (human_mass > 0.0 and robot_mass > 0.0):
        raise InvalidInputError(f"masses must be > 0, got m_H={human_mass}, m_u={robot_mass}")
    return 1.0 / (1.0 / human_mass + 1.0 / robot_mass)


def speed_limit(region: str | BodyRegion, robot_mass: float, contact: str = "transient") -> float:
    """``v_max = F_max / √(μ k)`` (m/s): the relative speed whose impact peaks at ``F_max``."""
    body = body_region(region)
    mu = reduced_mass(body.human_mass, robot_mass)
    return body.force_limit(contact) / math.sqrt(mu * body.stiffness)


def predicted_peak_force(region: str | BodyRegion, robot_mass: float, speed: float) -> float:
    """``F_peak = v √(μ k)`` (N) of a transient impact at relative speed ``speed``."""
    body = body_region(region)
    return abs(speed) * math.sqrt(reduced_mass(body.human_mass, robot_mass) * body.stiffness)
