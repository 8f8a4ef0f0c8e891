"""Loading a :class:`~wbc.robot.Robot`: by catalogue name, URDF path or MJCF path.

The catalogue (:mod:`wbc.robots_catalog`) says where each named robot's URDF is, its EE
frame and the joints it locks. A URDF is read with its meshes when Pinocchio finds them
(``package://`` paths), else without (kinematics need none; a warning says so). Locked joints
are fixed at their neutral value by ``pinocchio.buildReducedModel``. The robot's kind
(planar or spatial) is guessed from the model when the catalogue does not say.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from wbc.errors import RobotModelError
from wbc.robot import Robot
from wbc.robots_catalog import resolve_robot_spec


def load_robot(
    name_or_path: str | Path,
    m: int | None = None,
    ee_frame: str | None = None,
    *,
    package_dirs: Sequence[str | Path] = (),
    locked_joints: Sequence[str] = (),
) -> Robot:
    """Load a robot by name (``"planar4"``, ``"panda"``, ``"ur5"``, ``"talos"``) or a file path.

    Args:
        name_or_path: a name from :data:`wbc.robots_catalog.ROBOTS`, a path to a URDF file, or
            a path to an MJCF file (``.xml``/``.mjcf``; :class:`wbc.simulation.MujocoPlant`
            then simulates that file as is).
        m: operational dimension; default 2 for planar arms and 6 for spatial ones.
        ee_frame: EE frame name; default from the catalogue, or the last frame of the URDF.
        package_dirs: extra folders in which ``package://NAME/...`` mesh paths are looked up
            (each holds ``NAME/``), searched before the defaults: for a catalogue robot its
            data package, for a URDF path the URDF's folder and its four parents.
        locked_joints: joints to fix at their neutral value (e.g. gripper fingers), on top of
            the catalogue's own; the model is reduced with ``pinocchio.buildReducedModel``.

    Without its meshes a robot still loads (kinematics need none) but a ``UserWarning`` says
    so: the viewer then draws no meshes and the plant has no collision geometry.

    Raises:
        ValueError: unknown name, missing file, a URDF Pinocchio cannot parse, or an unknown
            joint in ``locked_joints``.
    """
    spec = resolve_robot_spec(name_or_path)
    dirs = [str(Path(d).expanduser()) for d in package_dirs] + list(spec.package_dirs)
    if spec.urdf_path.suffix.lower() in MJCF_SUFFIXES:
        model, collision_model, visual_model = _models_from_mjcf(spec.urdf_path)
    else:
        try:
            model, collision_model, visual_model = pin.buildModelsFromUrdf(
                str(spec.urdf_path), package_dirs=dirs
            )
        except Exception as err:  # meshes missing: kinematics still work without geometry
            try:
                model = pin.buildModelFromUrdf(str(spec.urdf_path))
            except Exception as parse_error:
                raise RobotModelError(
                    f"cannot parse URDF {spec.urdf_path}: {parse_error}"
                ) from None
            collision_model = visual_model = None
            first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            warnings.warn(
                f"robot {spec.name!r}: meshes could not be loaded ({first}); kinematics work, "
                "but viewers show no meshes and the plant has no collision geometry. "
                "Pass load_robot(..., package_dirs=[folder holding the mesh package]).",
                UserWarning,
                stacklevel=2,
            )
    unknown = [j for j in locked_joints if not model.existJointName(j)]
    if unknown:
        raise RobotModelError(
            f"robot {spec.name!r}: unknown joint(s) {unknown} in locked_joints; joints: "
            f"{list(model.names)[1:]}"
        )
    lock = [*spec.locked_joints, *(j for j in locked_joints if j not in spec.locked_joints)]
    if lock:
        ids = [model.getJointId(j) for j in lock if model.existJointName(j)]
        q0 = pin.neutral(model)
        if collision_model is not None and visual_model is not None:
            model, (collision_model, visual_model) = pin.buildReducedModel(
                model, [collision_model, visual_model], ids, q0
            )
        else:
            model = pin.buildReducedModel(model, ids, q0)
    kind = spec.kind
    if kind is None:
        kind = _guess_kind(model)
    frame = ee_frame or spec.ee_frame or model.frames[len(model.frames) - 1].name
    dim = m if m is not None else (2 if kind == "planar" else 6)
    return Robot(
        model=model,
        data=model.createData(),
        ee_frame=frame,
        m=dim,
        kind=kind,
        name=spec.name,
        urdf_path=spec.urdf_path,
        visual_model=visual_model,
        collision_model=collision_model,
        package_dirs=tuple(dirs),
    )


#: Robot files read as MJCF (Pinocchio's MJCF parser); the MuJoCo plant then uses the file as is.
MJCF_SUFFIXES = (".xml", ".mjcf")


def _models_from_mjcf(path: Path) -> tuple[pin.Model, None, None]:
    """A fixed-base model from an MJCF file (its geometry is MuJoCo's, not loaded here).

    Pinocchio reads the joints' ``range`` and ``actuatorfrcrange``; the effort limits MJCF keeps
    on actuators and the velocity limits (MJCF has no such attribute) are read by
    :func:`wbc.mjcf_limits.apply_mjcf_limits`. A limit the file does not give stays ``inf``.
    """
    from wbc.mjcf_limits import apply_mjcf_limits

    try:
        model = pin.buildModelFromMJCF(str(path))
    except Exception as exc:
        raise RobotModelError(f"Pinocchio cannot read the MJCF file {path}: {exc}") from exc
    apply_mjcf_limits(model, path)
    return model, None, None


def _guess_kind(model: pin.Model) -> str:
    """Planar when every joint is a revolute about world z at the neutral configuration."""
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    for j in range(1, model.njoints):
        Jj = pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED)
        col = Jj[:, model.joints[j].idx_v]
        if not np.allclose(col[3:], [0.0, 0.0, 1.0]) or abs(col[2]) > 1e-12:
            return "spatial"
    return "planar"
