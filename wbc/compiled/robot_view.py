"""A :class:`~wbc.robot.Robot` view whose tick kinematics run in the compiled core.

:meth:`CompiledRobot.update` runs the core's forward kinematics and joint Jacobians
(``_wbc_core.Kinematics``, rebuilt from the loaded model by :mod:`.model_export`) instead of
Pinocchio's Python bindings. The queries of the control tick read the core: the EE Jacobian
``J`` (Eq. 20), the EE placement, the joint placements, the equivalent points and the
contact Jacobians ``J*`` of world points (Eq. 24).

Everything else stays exact rather than fast: ``data`` (the ``pinocchio.Data`` that the rest
of wbc may read, e.g. the power-and-force limiter) is
brought up to the last :meth:`update`'s ``q`` by Pinocchio itself the first time it is read
after an update. So no caller ever sees stale kinematics; it only pays Python's price for
what the core does not serve.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from wbc.compiled.model_export import compiled_kinematics
from wbc.robot import Robot

#: ``pinocchio::ReferenceFrame`` code of ``LOCAL_WORLD_ALIGNED`` (src/wbc_core/kinematics.hpp).
LOCAL_WORLD_ALIGNED = 2


class CompiledRobot(Robot):
    """The same robot; :meth:`update` and the tick's queries by the compiled core.

    Build it with :meth:`from_robot` (it needs the core: ``RuntimeError`` without it).
    """

    _kinematics: Any
    _q: np.ndarray | None
    _data_stale: bool

    @classmethod
    def from_robot(cls, robot: Robot) -> CompiledRobot:
        """A compiled view of ``robot`` with its own ``pinocchio.Data`` and core workspace."""
        view = object.__new__(cls)
        view.__dict__.update(robot.with_own_data().__dict__)
        view.__dict__["_kinematics"] = compiled_kinematics(robot.model)
        view.__dict__["_q"] = None
        view.__dict__["_data_stale"] = False
        return view

    def with_own_data(self) -> Robot:
        """A compiled view with its own workspaces (see :meth:`Robot.with_own_data`)."""
        plain = Robot.__new__(Robot)
        plain.__dict__.update(
            {k: v for k, v in self.__dict__.items() if k not in ("_kinematics", "_q")}
        )
        plain.__dict__.pop("_data_stale", None)
        return CompiledRobot.from_robot(plain)

    @property
    def data(self) -> pin.Data:
        """Pinocchio's data at the last :meth:`update` (brought up to date when read)."""
        state = self.__dict__
        if state["_data_stale"]:
            pin.computeJointJacobians(self.model, state["data"], state["_q"])
            pin.updateFramePlacements(self.model, state["data"])
            state["_data_stale"] = False
        return state["data"]

    @data.setter
    def data(self, value: pin.Data) -> None:
        self.__dict__["data"] = value

    def update(self, q: np.ndarray) -> None:
        """Placements and joint Jacobians at ``q``, by the core."""
        self._kinematics.update(q)
        self.__dict__["_q"] = np.array(q, dtype=float)
        self.__dict__["_data_stale"] = True

    def ee_placement(self, q: np.ndarray | None = None) -> pin.SE3:
        if q is not None:
            self.update(self.check_q(q))
        return pin.SE3(self._kinematics.frame_placement(self._ee_frame_id))

    def ee_position(self, q: np.ndarray | None = None) -> np.ndarray:
        return self.ee_placement(q).translation.copy()

    def ee_jacobian(self, q: np.ndarray | None = None) -> np.ndarray:
        if q is not None:
            self.update(self.check_q(q))
        J6 = self._kinematics.frame_jacobian(self._ee_frame_id, LOCAL_WORLD_ALIGNED)
        return J6 if self._axes.size == 6 else J6[self._axes]

    def joint_placement(self, joint: int) -> pin.SE3:
        return pin.SE3(self._kinematics.joint_placement(joint))

    def equivalent_point(self, link: int | str, q: np.ndarray | None = None) -> np.ndarray:
        if q is not None:
            self.update(self.check_q(q))
        i = self.link_index(link)
        child = self._child_joint[i - 1]
        if child > 0:
            return self._kinematics.joint_placement(child)[:3, 3].copy()
        if self._ee_parent_joint == i:
            return self._kinematics.frame_placement(self._ee_frame_id)[:3, 3].copy()
        return self._kinematics.joint_placement(i)[:3, 3].copy()

    def point_jacobian(self, joint: int, point: np.ndarray) -> np.ndarray:
        J = self._kinematics.point_jacobian(joint, point)
        return J if self._axes.size == 6 else J[self._axes]
