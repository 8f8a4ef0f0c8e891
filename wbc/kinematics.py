"""Point Jacobians: the one place where a joint's twist Jacobian is moved to a point.

A point ``p`` fixed on the body of joint ``j`` moves with ``v_p = v_r + ω × r = v_r − [r]× ω``,
where ``(v_r, ω)`` is the body's twist at a reference point and ``r = p − (reference)``. With
Pinocchio's joint Jacobian ``J_j = [J_v; J_ω]`` (6 × n) that gives the linear rows

    J_p = J_v − [r]× J_ω,

whose columns are zero for the joints that do not move the body (Eq. 24's ``J*``). The
reference depends on the frame of ``J_j`` (docs/conventions.md: frames):

* ``LOCAL_WORLD_ALIGNED`` — world axes, twist at the joint origin: ``r = p − o_j`` with ``p``
  in world coordinates (the controller's and the simulator's frame);
* ``WORLD`` — world axes, twist at the world origin: ``r = p``;
* ``LOCAL`` — the joint's axes, twist at its origin: ``r = p`` given in the joint frame.

Every function needs ``pinocchio.computeJointJacobians`` (or a forward kinematics that fills
``data.J``) at the current ``q``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wbc.errors import InvalidInputError

_FRAMES = {
    "world": pin.WORLD,
    "local_world_aligned": pin.LOCAL_WORLD_ALIGNED,
    "local": pin.LOCAL,
}


def _joint_jacobian(model: pin.Model, data: pin.Data, joint: int, frame: str) -> np.ndarray:
    # Pinocchio returns a flat array when n = 1: keep it 6 × n.
    return np.reshape(pin.getJointJacobian(model, data, joint, _FRAMES[frame]), (6, model.nv))


def _shifted(J6: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """``J_v − [r]× J_ω``: the linear rows of ``J6`` at the point ``offset`` from its reference."""
    return J6[:3] - pin.skew(offset) @ J6[3:]


def point_linear_jacobian(
    model: pin.Model, data: pin.Data, joint: int, point: np.ndarray, frame: str = "world"
) -> np.ndarray:
    """Linear Jacobian ``J_p`` (3 × n) of a point fixed on the body of joint ``joint``.

    ``point`` and the rows of the result are expressed in ``frame``: ``"world"`` or
    ``"local_world_aligned"`` (world axes, world coordinates of the point) or ``"local"``
    (the joint frame's axes and coordinates).
    """
    if frame not in _FRAMES:
        raise InvalidInputError(f"frame must be one of {sorted(_FRAMES)}, got {frame!r}")
    J = _joint_jacobian(model, data, joint, frame)
    if frame == "local_world_aligned":
        return _shifted(J, point - data.oMi[joint].translation)
    return _shifted(J, point)  # WORLD: from the world origin; LOCAL: already from the joint


def point_jacobian(model: pin.Model, data: pin.Data, joint: int, point: np.ndarray) -> np.ndarray:
    """``LOCAL_WORLD_ALIGNED`` Jacobian (6 × n) of a world point fixed on the body of ``joint``.

    The linear rows are :func:`point_linear_jacobian` in ``"local_world_aligned"``; the
    angular rows are the body's (a rigid body has one angular velocity).
    """
    J = _joint_jacobian(model, data, joint, "local_world_aligned")
    J[:3] = _shifted(J, point - data.oMi[joint].translation)
    return J
