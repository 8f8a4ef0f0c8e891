"""Joint limits of an MJCF robot: position, velocity and effort, read where MJCF keeps them.

Pinocchio's MJCF parser reads a joint's ``range`` (position) and ``actuatorfrcrange``
(effort), but MJCF keeps most drive limits elsewhere, and it has no velocity-limit attribute
at all. The file is therefore compiled by MuJoCo (defaults classes and ``autolimits``
resolved) and, per joint of the Pinocchio model (matched by name):

* **position**: ``range`` of a limited joint (``jnt_range``);
* **effort**: the joint's ``actuatorfrcrange`` if limited; otherwise the sum, over the
  actuators driving that joint, of ``forcerange`` × ``|gear|`` (each actuator's largest joint
  torque), if every one of them is force-limited; the bound is ``min(−lo, hi)`` of a range, so
  an asymmetric range gives the smaller side (conservative);
* **velocity**: a ``<custom><numeric name="velocity_limit:JOINT" data="V"/></custom>`` entry
  (what :func:`wbc.simulation.mjcf.robot_mjcf` writes), else the ``ctrlrange`` of a
  ``<velocity>`` actuator on the joint (its control is the joint velocity, divided by
  ``|gear|``).

A limit the file does not give stays unbounded (``inf``), as Pinocchio leaves it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from wbc._optional import require
from wbc.errors import RobotModelError

#: Name prefix of the custom numeric that carries a joint's velocity limit (rad/s or m/s).
VELOCITY_NUMERIC = "velocity_limit:"


def _is_velocity_actuator(mj, model, a: int) -> bool:
    """``<velocity kv=…>`` compiles to gain ``kv`` and affine bias ``(0, 0, −kv)``."""
    gain, bias = model.actuator_gainprm[a], model.actuator_biasprm[a]
    return (
        int(model.actuator_biastype[a]) == int(mj.mjtBias.mjBIAS_AFFINE)
        and int(model.actuator_dyntype[a]) == int(mj.mjtDyn.mjDYN_NONE)
        and gain[0] > 0.0
        and bias[0] == 0.0
        and bias[1] == 0.0
        and bias[2] == -gain[0]
    )


def _bound(lo: float, hi: float) -> float:
    return float(min(-lo, hi))


def apply_mjcf_limits(model: pin.Model, path: Path) -> None:
    """Write ``path``'s joint limits into ``model`` (in place; see the module docstring)."""
    mj = require("mujoco", "loading a robot from an MJCF file")
    try:
        compiled = mj.MjModel.from_xml_path(str(path))
    except Exception as exc:
        raise RobotModelError(f"MuJoCo cannot compile the MJCF file {path}: {exc}") from exc
    numerics = {
        mj.mj_id2name(compiled, mj.mjtObj.mjOBJ_NUMERIC, i): compiled.numeric_data[
            compiled.numeric_adr[i]
        ]
        for i in range(compiled.nnumeric)
    }
    joint_obj, actuator_trn = mj.mjtObj.mjOBJ_JOINT, int(mj.mjtTrn.mjTRN_JOINT)
    for j in range(1, model.njoints):
        name = model.names[j]
        jid = mj.mj_name2id(compiled, joint_obj, name)
        if jid < 0 or model.joints[j].nv != 1:
            continue
        iq, iv = model.joints[j].idx_q, model.joints[j].idx_v
        if compiled.jnt_limited[jid]:
            model.lowerPositionLimit[iq], model.upperPositionLimit[iq] = compiled.jnt_range[jid]
        drives = [
            a
            for a in range(compiled.nu)
            if int(compiled.actuator_trntype[a]) == actuator_trn
            and int(compiled.actuator_trnid[a, 0]) == jid
        ]
        gears = {a: abs(float(compiled.actuator_gear[a, 0])) for a in drives}
        if compiled.jnt_actfrclimited[jid]:
            model.effortLimit[iv] = _bound(*compiled.jnt_actfrcrange[jid])
        elif drives and all(compiled.actuator_forcelimited[a] for a in drives):
            model.effortLimit[iv] = sum(
                _bound(*compiled.actuator_forcerange[a]) * gears[a] for a in drives
            )
        velocity = [
            _bound(*compiled.actuator_ctrlrange[a]) / gears[a]
            for a in drives
            if compiled.actuator_ctrllimited[a]
            and gears[a] > 0.0
            and _is_velocity_actuator(mj, compiled, a)
        ]
        if VELOCITY_NUMERIC + name in numerics:
            model.velocityLimit[iv] = float(numerics[VELOCITY_NUMERIC + name])
        elif velocity:
            model.velocityLimit[iv] = min(velocity)
    if np.any(model.effortLimit < 0.0) or np.any(model.velocityLimit < 0.0):
        raise RobotModelError(f"MJCF file {path}: a joint's force or velocity range excludes zero")
