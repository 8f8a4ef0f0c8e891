"""A loaded ``pinocchio.Model`` as the plain arrays the core rebuilds it from.

Only numbers and names cross the boundary (no Python object), so the compiled module needs
no Pinocchio library at run time: the joint tree (parents, types, axes, placements), the body
inertias and the frames. :func:`compiled_kinematics` checks that the rebuilt model has the
same dimensions and velocity indices.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from wbc.compiled.loader import load_core
from wbc.errors import InvalidInputError

#: Joint codes of src/wbc_core/kinematics.hpp (``JointCode``).
JOINT_CODES = {
    "JointModelRX": 0,
    "JointModelRY": 1,
    "JointModelRZ": 2,
    "JointModelRevoluteUnaligned": 3,
    "JointModelPX": 4,
    "JointModelPY": 5,
    "JointModelPZ": 6,
    "JointModelPrismaticUnaligned": 7,
}


def _placement_row(placement: pin.SE3) -> np.ndarray:
    return np.concatenate([placement.rotation.reshape(-1), placement.translation])


def _joint_axis(joint: Any) -> np.ndarray:
    specific = joint.extract()
    return np.asarray(getattr(specific, "axis", np.zeros(3)), dtype=float)


def model_arrays(model: pin.Model) -> dict[str, Any]:
    """Keyword arguments of ``_wbc_core.Kinematics`` for ``model`` (joints 1…, frames 1…)."""
    joints = range(1, model.njoints)
    kinds = [model.joints[i].shortname() for i in joints]
    unknown = sorted({k for k in kinds if k not in JOINT_CODES})
    if unknown:
        raise InvalidInputError(f"the compiled core has no joint type {unknown}")
    inertias = [model.inertias[i] for i in joints]
    frames = range(1, model.nframes)  # frame 0 is the universe, made by the Model itself
    return {
        "parents": [int(model.parents[i]) for i in joints],
        "codes": [JOINT_CODES[k] for k in kinds],
        "axes": np.array([_joint_axis(model.joints[i]) for i in joints]).reshape(-1, 3),
        "joint_placements": np.array(
            [_placement_row(model.jointPlacements[i]) for i in joints]
        ).reshape(-1, 12),
        "inertias": np.array(
            [np.concatenate([[y.mass], y.lever, y.inertia.reshape(-1)]) for y in inertias]
        ).reshape(-1, 13),
        "joint_names": [str(model.names[i]) for i in joints],
        "frame_joints": [int(model.frames[k].parentJoint) for k in frames],
        "frame_parents": [int(model.frames[k].parentFrame) for k in frames],
        "frame_types": [int(model.frames[k].type) for k in frames],
        "frame_placements": np.array(
            [_placement_row(model.frames[k].placement) for k in frames]
        ).reshape(-1, 12),
        "frame_names": [str(model.frames[k].name) for k in frames],
    }


def compiled_kinematics(model: pin.Model) -> Any:
    """A ``_wbc_core.Kinematics`` rebuilt from ``model``; ``RuntimeError`` without the core."""
    core = load_core()
    if core is None:
        raise RuntimeError("the compiled core _wbc_core is not built (docs/compiled_core.md)")
    kinematics = core.Kinematics(**model_arrays(model))
    expected = [int(model.joints[i].idx_v) for i in range(1, model.njoints)]
    if (kinematics.nv, kinematics.nframes, list(kinematics.idx_v())) != (
        model.nv,
        model.nframes,
        expected,
    ):
        raise InvalidInputError(
            "the compiled model does not match the Pinocchio model's dimensions"
        )
    return kinematics
