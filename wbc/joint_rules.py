"""How a URDF's joint limits become the controller's bounds: the rules, one function each.

=====================================  ==================================================
URDF                                   what the controller does
=====================================  ==================================================
no movable joint (all ``fixed``)       ``ValueError`` when the ``Robot`` is built
``lower > upper`` (inverted)           ``ValueError`` naming the joint, when built
negative ``velocity``                  ``ValueError`` naming the joint, when built
``velocity="0"`` (urdfdom also reads   the joint is *held*: never commanded (velocity
a missing ``velocity`` as 0)           bound ``[0, 0]``, its Jacobian columns zeroed)
``lower == upper``                     held as well: its range is the single position
``<mimic joint="…">`` follower         held: the controller cannot keep the coupling, so
                                       it never commands the follower on its own (lock it
                                       at load to remove it from the problem)
velocity or position limit ±inf        no bound on that side
=====================================  ==================================================

Holding a joint by zeroing its columns (not only by a ``[0, 0]`` bound) keeps the closed
forms' uniform scaling (``kkt``, ``paper``) from stopping the whole arm: the free solution
never asks the held joint to move. The README's failure-behaviour section lists each rule
with its test.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from wbc.errors import RobotModelError


def check_model_limits(model: pin.Model, name: str) -> None:
    """Reject a model the controller cannot run: no movable joint, or inverted limits."""
    if model.nv == 0:
        raise RobotModelError(f"robot {name!r} has no movable joints: nothing to control")
    speed = np.asarray(model.velocityLimit, dtype=float)
    negative = [
        model.names[j]
        for j in range(1, model.njoints)
        if np.any(speed[model.joints[j].idx_v :][: model.joints[j].nv] < 0.0)
    ]
    if negative:
        raise RobotModelError(f"robot {name!r}: joint(s) {negative} have a negative velocity limit")
    lower = np.asarray(model.lowerPositionLimit, dtype=float)
    upper = np.asarray(model.upperPositionLimit, dtype=float)
    inverted = [
        model.names[j]
        for j in range(1, model.njoints)
        for i in range(model.joints[j].idx_q, model.joints[j].idx_q + model.joints[j].nq)
        if lower[i] > upper[i]
    ]
    if inverted:
        raise RobotModelError(
            f"robot {name!r}: joint(s) {inverted} have lower > upper position limits "
            "(inverted in the URDF); fix the URDF or lock the joint"
        )


def mimic_followers(urdf_path: Path | str | None) -> tuple[str, ...]:
    """Names of the joints with a ``<mimic>`` element in the URDF (none if it can't be read)."""
    if urdf_path is None:
        return ()
    try:
        root = ET.parse(str(urdf_path)).getroot()
    except (OSError, ET.ParseError):
        return ()
    return tuple(str(j.get("name")) for j in root.iter("joint") if j.find("mimic") is not None)


def held_joints(
    model: pin.Model, followers: tuple[str, ...] = ()
) -> tuple[np.ndarray, dict[str, str]]:
    """Velocity indices of the joints the controller never commands, and why (by name).

    Held: velocity limit 0, equal position limits, or a mimic follower still in the model.
    """
    speed = np.asarray(model.velocityLimit, dtype=float)
    lower = np.asarray(model.lowerPositionLimit, dtype=float)
    upper = np.asarray(model.upperPositionLimit, dtype=float)
    reasons: dict[str, str] = {}
    held: list[int] = []
    for j in range(1, model.njoints):
        joint, name = model.joints[j], model.names[j]
        v = range(joint.idx_v, joint.idx_v + joint.nv)
        q = range(joint.idx_q, joint.idx_q + joint.nq)
        if any(speed[i] == 0.0 for i in v):
            reasons[name] = "velocity limit 0"
        elif any(lower[i] == upper[i] for i in q):
            reasons[name] = "lower == upper position limit"
        elif name in followers:
            reasons[name] = "mimic follower"
        else:
            continue
        held.extend(v)
    return np.array(sorted(held), dtype=int), reasons
