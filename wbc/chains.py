"""The joints that matter to a tick: the chains from the base to the EE and to the contacts.

A 44-DOF humanoid (Talos) with its EE on one arm and a contact on that arm moves only the
joints that support those bodies. Every other column of the EE Jacobian ``J`` (Eq. 20) and of
each contact Jacobian ``J*`` (Eq. 24) is exactly zero, because a joint that does not support a
body cannot move it (Pinocchio writes those columns as zeros, not as round-off). So the tick's
task and contact rows are exact on the reduced joint set :func:`chain_columns` returns: the
kinematics restricted to those columns lose nothing (``tests/unit/test_chains.py``).

For the solve, ``min ½‖J q̇ − ṗ_o‖² + ½ε‖q̇‖²`` over ``S q̇ = ṗ_c`` with ``ε > 0`` puts
``q̇ = 0`` on every other joint (they enter only the damping term), so the reduced problem has
the same minimiser, padded with zeros. That holds while no row or bound acts on those joints.
A joint found beyond its position limit, for example, gets a recovery bound that asks it to
move. The Python tick reduces with ``ControllerConfig.chain_reduction``
(:mod:`wbc.controller.chain_solve`); the compiled core always does where it is exact
(src/wbc_core/chains.hpp, docs/compiled_core.md, "The chain reduction").
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from wbc.robot import Robot


def chain_columns(robot: Robot, links: Iterable[int | str] = ()) -> np.ndarray:
    """Sorted velocity indices of the joints that support the EE or any of ``links``.

    ``links`` are the contact links (1-based indices or URDF names, :meth:`Robot.link_index`).
    """
    ee_joint = int(robot.model.frames[robot.model.getFrameId(robot.ee_frame)].parentJoint)
    supports = [robot.upstream_joints(ee_joint)] if ee_joint > 0 else []
    supports += [robot.upstream_joints(link) for link in links]
    if not supports:
        return np.zeros(0, dtype=int)
    return np.unique(np.concatenate(supports)).astype(int)
