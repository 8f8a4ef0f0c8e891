"""Robot models: a Pinocchio model plus the two Jacobians the control law needs.

A :class:`Robot` wraps a fixed-base ``pinocchio.Model`` built from a URDF and exposes

* the end-effector (EE) Jacobian ``J`` (Eq. 20, ``ṗ = J q̇``) restricted to the operational
  axes, in Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame (world axes, EE origin as reference);
* the contact Jacobian ``J*`` of a point on link ``i`` (Eq. 24): the Jacobian of a point
  fixed on link ``i``, whose columns for the joints downstream of it are zero — exactly
  what Pinocchio returns for a point attached to that link.

Links are numbered like the paper's members: link ``i`` (1-based) is the body moved by the
``i``-th joint of the chain. The paper's *equivalent point* of a contact on link ``i``
(Section 4.1.2) is the origin of joint ``i + 1``; for the last link it is the EE frame.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from wbc.errors import InvalidInputError, RobotModelError
from wbc.joint_rules import check_model_limits
from wbc.kinematics import point_jacobian

#: Operational axes (indices into Pinocchio's 6-D ``[v; ω]`` twist) by robot kind and ``m``.
OPERATIONAL_AXES = {
    ("planar", 2): (0, 1),
    ("planar", 3): (0, 1, 5),
    ("spatial", 3): (0, 1, 2),
    ("spatial", 6): (0, 1, 2, 3, 4, 5),
}


@dataclass
class Robot:
    """A fixed-base arm: model, data, EE frame and operational space.

    Attributes:
        model: Pinocchio model (revolute/prismatic joints, ``nq == nv``).
        data: Pinocchio data, reused by every kinematic call. One ``Data`` is one workspace:
            a thread (or a controller) that computes kinematics needs its own, see
            :meth:`with_own_data`.
        ee_frame: name of the EE frame.
        m: operational dimension (planar 2 or 3, spatial 3 or 6).
        kind: ``"planar"`` (joints rotate about world z) or ``"spatial"``.
        name: short name of the robot.
        urdf_path: URDF the model was built from.
        visual_model, collision_model: Pinocchio geometry models (for viewers and the plant).
    """

    model: pin.Model
    data: pin.Data
    ee_frame: str
    m: int
    kind: str
    name: str
    urdf_path: Path
    visual_model: pin.GeometryModel | None = None
    collision_model: pin.GeometryModel | None = None
    package_dirs: tuple[str, ...] = ()
    _ee_frame_id: int = field(init=False, repr=False)
    _axes: np.ndarray = field(init=False, repr=False)
    _link_frame_ids: tuple[int, ...] = field(init=False, repr=False)
    _child_joint: tuple[int, ...] = field(init=False, repr=False)
    _support: tuple[np.ndarray, ...] = field(init=False, repr=False)
    _ee_parent_joint: int = field(init=False, repr=False)
    _link_names: tuple[str, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        check_model_limits(self.model, self.name)  # the URDF rules of wbc.joint_rules
        if self.model.nq != self.model.nv:
            raise RobotModelError(
                f"robot {self.name!r}: only nq == nv joints are supported "
                f"(got nq={self.model.nq}, nv={self.model.nv})"
            )
        if not self.model.existFrame(self.ee_frame):
            raise RobotModelError(f"robot {self.name!r}: unknown EE frame {self.ee_frame!r}")
        key = (self.kind, self.m)
        if key not in OPERATIONAL_AXES:
            raise RobotModelError(
                f"robot {self.name!r}: operational dimension m={self.m} is not supported "
                f"for a {self.kind} arm (choose from "
                f"{sorted(m for k, m in OPERATIONAL_AXES if k == self.kind)})"
            )
        self._ee_frame_id = self.model.getFrameId(self.ee_frame)
        self._ee_parent_joint = int(self.model.frames[self._ee_frame_id].parentJoint)
        self._axes = np.array(OPERATIONAL_AXES[key], dtype=int)
        # Link i is the body whose parent joint is joint i (Pinocchio joint ids start at 1).
        ids = []
        for joint_id in range(1, self.model.njoints):
            body = [
                k
                for k, f in enumerate(self.model.frames)
                if f.type == pin.FrameType.BODY and f.parentJoint == joint_id
            ]
            ids.append(body[0] if body else -1)
        self._link_frame_ids = tuple(ids)
        # Constant for the model: built once (rebuilding it cost most of a contact Jacobian).
        self._link_names = tuple(
            self.model.frames[k].name if k >= 0 else self.model.names[i + 1]
            for i, k in enumerate(ids)
        )
        ee_support = set(self.model.supports[self.model.frames[self._ee_frame_id].parentJoint])
        children = []
        support = []
        for joint_id in range(1, self.model.njoints):
            kids = [j for j in range(1, self.model.njoints) if self.model.parents[j] == joint_id]
            on_ee_path = [j for j in kids if j in ee_support]
            children.append((on_ee_path or kids or [0])[0])
            support.append(
                np.array(
                    [self.model.joints[j].idx_v for j in self.model.supports[joint_id] if j > 0],
                    dtype=int,
                )
            )
        self._child_joint = tuple(children)
        self._support = tuple(support)

    def with_own_data(self) -> Robot:
        """The same robot with a fresh ``pinocchio.Data``: cheap, shares everything else.

        The model, geometry and the index tables built at load time are read-only after
        construction and shared; only ``data``, the scratch space every kinematic call writes,
        is new. Two such views can compute kinematics in two threads at once (each controller
        takes one, so controllers built on the same ``Robot`` never share a ``Data``).
        """
        view = copy.copy(self)
        view.data = self.model.createData()
        return view

    # ------------------------------------------------------------------ properties
    @property
    def nv(self) -> int:
        """Number of joints ``n``."""
        return self.model.nv

    @property
    def axes(self) -> np.ndarray:
        """Indices of the operational axes in the 6-D twist ``[v; ω]``."""
        return self._axes

    @property
    def link_names(self) -> tuple[str, ...]:
        """Names of links ``1 … n`` (the body attached to each joint), built at load time."""
        return self._link_names

    @property
    def velocity_limit(self) -> np.ndarray:
        """Joint speed limits from the URDF (rad/s or m/s)."""
        return np.asarray(self.model.velocityLimit, dtype=float).copy()

    @property
    def effort_limit(self) -> np.ndarray:
        """Joint torque/force limits from the URDF (N·m or N)."""
        return np.asarray(self.model.effortLimit, dtype=float).copy()

    @property
    def position_lower(self) -> np.ndarray:
        return np.asarray(self.model.lowerPositionLimit, dtype=float).copy()

    @property
    def position_upper(self) -> np.ndarray:
        return np.asarray(self.model.upperPositionLimit, dtype=float).copy()

    def neutral(self) -> np.ndarray:
        return pin.neutral(self.model)

    # ------------------------------------------------------------------ input checks
    def check_q(self, q: np.ndarray, name: str = "q") -> np.ndarray:
        """Return ``q`` as a float vector of length ``n``; ``ValueError`` if not finite."""
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.nv,):
            raise InvalidInputError(f"{name} must have shape ({self.nv},), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InvalidInputError(f"{name} contains NaN or inf: {arr}")
        return arr

    def link_index(self, link: int | str) -> int:
        """Resolve a link given by 1-based index or URDF link name to its 1-based index."""
        if isinstance(link, (int, np.integer)) and not isinstance(link, bool):
            if not 1 <= int(link) <= self.nv:
                raise RobotModelError(
                    f"link index {link} out of range: links are numbered 1..{self.nv}"
                )
            return int(link)
        if isinstance(link, str):
            names = self.link_names
            if link in names:
                return names.index(link) + 1
            # A fixed child link (e.g. the EE or a flange) counts as its parent joint's link.
            if self.model.existFrame(link):
                frame = self.model.frames[self.model.getFrameId(link)]
                if frame.parentJoint >= 1:
                    return int(frame.parentJoint)
            raise RobotModelError(f"unknown link {link!r}; known links: {list(names)}")
        raise InvalidInputError(
            f"link must be an int index or a link name, got {type(link).__name__}"
        )

    # ------------------------------------------------------------------ kinematics
    def update(self, q: np.ndarray) -> None:
        """Compute joint placements, frame placements and joint Jacobians at ``q``."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)

    def ee_position(self, q: np.ndarray | None = None) -> np.ndarray:
        """EE position in the world (3-vector). Calls :meth:`update` when ``q`` is given."""
        if q is not None:
            self.update(self.check_q(q))
        return self.data.oMf[self._ee_frame_id].translation.copy()

    def ee_placement(self, q: np.ndarray | None = None) -> pin.SE3:
        if q is not None:
            self.update(self.check_q(q))
        return self.data.oMf[self._ee_frame_id].copy()

    def ee_pose(self, q: np.ndarray | None = None) -> np.ndarray:
        """Operational coordinates ``p`` (m-vector): planar ``(x, y[, θ])``, spatial translation.

        For ``m = 6`` only the translation part is a coordinate; orientation errors go through
        ``log3`` (see the autonomous admittance).
        """
        placement = self.ee_placement(q)
        if self.kind == "planar":
            xy = placement.translation[:2]
            if self.m == 2:
                return xy.copy()
            theta = float(np.arctan2(placement.rotation[1, 0], placement.rotation[0, 0]))
            return np.array([xy[0], xy[1], theta])
        return placement.translation.copy()

    def ee_jacobian(self, q: np.ndarray | None = None) -> np.ndarray:
        """EE Jacobian ``J`` (m × n) on the operational axes, ``LOCAL_WORLD_ALIGNED``."""
        if q is not None:
            self.update(self.check_q(q))
        J6 = pin.getFrameJacobian(self.model, self.data, self._ee_frame_id, pin.LOCAL_WORLD_ALIGNED)
        return J6 if self._axes.size == 6 else J6[self._axes]

    def equivalent_point(self, link: int | str, q: np.ndarray | None = None) -> np.ndarray:
        """World position of the paper's equivalent point of link ``i`` (Section 4.1.2).

        The origin of the joint joining link ``i`` to the next link (for a tree, the child on
        the way to the EE, else the first child); for a link with no child joint, the EE frame
        if it is attached to that link, else the link's own origin.
        """
        if q is not None:
            self.update(self.check_q(q))
        i = self.link_index(link)
        child = self._child_joint[i - 1]
        if child > 0:
            return self.data.oMi[child].translation.copy()
        if self._ee_parent_joint == i:
            return self.data.oMf[self._ee_frame_id].translation.copy()
        return self.data.oMi[i].translation.copy()

    def joint_placement(self, joint: int) -> pin.SE3:
        """World placement of joint ``joint`` (the body frame of link ``joint``), from the last
        :meth:`update`; the live ``data.oMi`` entry, not a copy: read it, don't keep it."""
        return self.data.oMi[joint]

    def upstream_joints(self, link: int | str) -> np.ndarray:
        """Velocity indices of the joints that move link ``i`` (``B``'s columns, Eq. 23)."""
        return self._support[self.link_index(link) - 1].copy()

    def contact_jacobian(
        self,
        link: int | str,
        point: Sequence[float] | np.ndarray | None = None,
        q: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Contact Jacobian ``J*`` (m × n, Eq. 24) and the upstream joint indices.

        Args:
            link: link ``i`` (1-based index or URDF link name).
            point: a world-frame point fixed on link ``i``; ``None`` uses the paper's
                equivalent point (origin of joint ``i + 1``, or the EE for the last link).
            q: configuration; ``None`` reuses the last :meth:`update`.

        The columns of joints that do not move link ``i`` are exactly zero. For a serial chain
        the upstream indices are ``0 … i−1`` (``n_c = i``), and ``J_c = J* B`` (Eq. 24) is the
        first ``n_c`` columns.
        """
        if q is not None:
            self.update(self.check_q(q))
        i = self.link_index(link)
        if point is None:
            point_world = self.equivalent_point(i)
        else:
            point_world = np.asarray(point, dtype=float)
            if point_world.shape != (3,) or not np.all(np.isfinite(point_world)):
                raise InvalidInputError(f"contact point must be a finite 3-vector, got {point!r}")
        return self.point_jacobian(i, point_world), self._support[i - 1].copy()

    def point_jacobian(self, joint: int, point: np.ndarray) -> np.ndarray:
        """``J*`` (m × n) of a world point fixed on link ``joint``, from the last :meth:`update`.

        The unchecked core of :meth:`contact_jacobian` for callers that have validated
        ``joint`` (1-based index) and ``point`` (finite 3-vector), e.g. the controller's tick.
        """
        J = point_jacobian(self.model, self.data, joint, point)
        return J if self._axes.size == 6 else J[self._axes]
