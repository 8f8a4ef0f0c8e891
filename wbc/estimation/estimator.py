"""``wbc.ContactEstimator``: measured ``q``, ``q̇``, ``τ`` in, ``wbc.Contact``\\ s out.

Each control period the estimator

1. runs the generalised-momentum observer (:mod:`wbc.estimation.observer`) on the measured
   state and joint torques, plus the torques it is told about: a known friction model and
   ``J_eeᵀ F_ee`` of the wrist force/torque sensor's reading (the cooperative hand is a
   known force, not a collision);
2. detects and isolates the touched link from the residual (:mod:`wbc.estimation.isolation`);
3. identifies the force and the point on that link's capsule
   (:mod:`wbc.estimation.identification`) and hands them to ``UnifiedController.step()``
   as ``[wbc.Contact(link, force, point)]``.

Delay, thresholds and uncertainty are documented in ``docs/estimation.md``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from wbc.controller.contact import Contact
from wbc.estimation.identification import Identification, identify_contact
from wbc.estimation.isolation import ContactDetector
from wbc.estimation.observer import MomentumObserver
from wbc.estimation.rehearsal import default_gravity
from wbc.estimation.thresholds import TORQUE_RATIO, default_thresholds
from wbc.robot import Robot
from wbc.simulation.geometry import LinkGeometry

#: Default observer gain ``k_i`` (1/s): a 5 ms time constant, ``k T = 0.2`` at 1 kHz.
DEFAULT_GAIN = 200.0


@dataclass(frozen=True)
class EstimatorConfig:
    """Settings of :class:`ContactEstimator`.

    Args:
        period: sampling period ``T`` (s), the controller's.
        gain: observer gain ``k_i`` (1/s), one value or one per joint; ``k_i T < 1``.
        thresholds: fixed part ``ε_{0,j}`` of the detection thresholds (N·m), one per joint;
            ``None`` takes the calibrated defaults of :mod:`wbc.estimation.thresholds` for
            the shipped robots.
        torque_ratio: ``ρ``, the part of the threshold that follows the low-passed joint
            torque, ``ε_j = ε_{0,j} + ρ |τ̄_j|`` (covers relative mass errors up to ``ρ``).
        release_ratio: hysteresis, the contact is released below ``release_ratio · ε_j``.
        link_radius: capsule radius of every link or one per link (m), as in the plant.
        gravity: the model's gravity (m/s²); ``None``: off for planar arms, ``−9.81 z`` else.
        viscous, coulomb: a known joint friction ``−(f_v q̇ + f_c tanh(q̇/v_s))`` that the
            estimator adds to the measured torque (default none).
        coulomb_speed: ``v_s`` (rad/s).
    """

    period: float = 1e-3
    gain: float | tuple[float, ...] = DEFAULT_GAIN
    thresholds: tuple[float, ...] | None = None
    torque_ratio: float = TORQUE_RATIO
    release_ratio: float = 0.5
    link_radius: float | tuple[float, ...] | None = None
    gravity: tuple[float, float, float] | None = None
    viscous: float | tuple[float, ...] = 0.0
    coulomb: float | tuple[float, ...] = 0.0
    coulomb_speed: float = 0.01


@dataclass(frozen=True)
class ContactEstimate:
    """What the estimator concluded at one sample.

    Attributes:
        residual: observer residual ``r`` (n, N·m).
        detected: whether a contact is detected (after hysteresis).
        link: isolated link (1-based), 0 when none.
        identification: force and point, ``None`` when nothing is detected.
    """

    residual: np.ndarray
    detected: bool
    link: int
    identification: Identification | None

    @property
    def contacts(self) -> list[Contact]:
        """The estimate as ``UnifiedController.step(contacts=…)`` wants it."""
        ident = self.identification
        if ident is None:
            return []
        return [Contact(ident.link, force=ident.force, point=ident.point)]


class ContactEstimator:
    """Sensorless contact detection, isolation and identification for a serial arm.

    Args:
        robot: the arm (its nominal model; the estimator keeps its own Pinocchio data).
        config: settings; default :class:`EstimatorConfig`.

    Raises:
        ValueError: a non-serial kinematic tree, missing thresholds for a robot without
            calibrated defaults, or invalid settings.
    """

    def __init__(self, robot: Robot, config: EstimatorConfig | None = None) -> None:
        self.robot = robot
        self.config = cfg = config or EstimatorConfig()
        model = robot.model
        if any(model.parents[j] != j - 1 for j in range(1, model.njoints)) or any(
            model.joints[j].nv != 1 for j in range(1, model.njoints)
        ):
            raise ValueError(
                f"robot {robot.name!r}: the contact estimator needs a serial chain of "
                "1-DOF joints (isolation reads the residual joint by joint along the chain)"
            )
        gravity = cfg.gravity if cfg.gravity is not None else default_gravity(robot)
        self.observer = MomentumObserver(model, cfg.gain, cfg.period, gravity)
        eps = cfg.thresholds if cfg.thresholds is not None else default_thresholds(robot.name)
        if eps is None:
            raise ValueError(
                f"robot {robot.name!r} has no calibrated detection thresholds: pass "
                "EstimatorConfig(thresholds=...) (see wbc.estimation.calibrate_thresholds)"
            )
        eps = np.broadcast_to(np.asarray(eps, dtype=float), (robot.nv,)).copy()
        self.detector = ContactDetector(eps, cfg.release_ratio)
        self.geometry = LinkGeometry(robot, cfg.link_radius)
        self.model = model
        self.data = model.createData()
        self._ee = model.getFrameId(robot.ee_frame)
        self._fv = np.broadcast_to(np.asarray(cfg.viscous, dtype=float), (robot.nv,)).copy()
        self._fc = np.broadcast_to(np.asarray(cfg.coulomb, dtype=float), (robot.nv,)).copy()
        if not (np.isfinite(cfg.torque_ratio) and 0.0 <= cfg.torque_ratio < 1.0):
            raise ValueError(f"torque_ratio must be in [0, 1), got {cfg.torque_ratio}")
        self._tau_filtered: np.ndarray | None = None
        self.last: ContactEstimate | None = None

    @property
    def thresholds(self) -> np.ndarray:
        """The thresholds ``ε_j`` of the last sample (fixed part before the first)."""
        return self.detector.current.copy()

    def reset(self) -> None:
        self.observer.reset()
        self.detector.reset()
        self._tau_filtered = None
        self.last = None

    def update(
        self,
        q: np.ndarray,
        qdot: np.ndarray,
        tau: np.ndarray,
        ee_force: Sequence[float] | np.ndarray | None = None,
    ) -> ContactEstimate:
        """One sample: measured ``q``, ``q̇``, joint torque ``τ`` and the wrist sensor's force.

        Args:
            q, qdot: measured joint state.
            tau: measured joint torque applied by the drives (N·m), held until the next call.
            ee_force: measured world force on the end effector (N), e.g. the cooperative
                hand; it is added to the known torques so that it is not taken for a
                collision. ``None``: no wrist sensor.
        """
        q = self.robot.check_q(q)
        qdot = self.robot.check_q(qdot, "qdot")
        tau = self.robot.check_q(tau, "tau")
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        known = tau - self._fv * qdot - self._fc * np.tanh(qdot / self.config.coulomb_speed)
        if ee_force is not None:
            f = np.asarray(ee_force, dtype=float).reshape(-1)
            if f.shape != (3,) or not np.all(np.isfinite(f)):
                raise ValueError(f"ee_force must be a finite 3-vector (N), got {ee_force!r}")
            J = pin.getFrameJacobian(model, data, self._ee, pin.LOCAL_WORLD_ALIGNED)[:3]
            known = known + J.T @ f
        residual = self.observer.update(q, qdot, known)
        # τ̄: the known torque through the residual's own lag, for ε = ε_0 + ρ |τ̄|.
        if self._tau_filtered is None:
            self._tau_filtered = known.copy()
        else:
            a = self.observer.gains * self.observer.period
            self._tau_filtered = (1.0 - a) * self._tau_filtered + a * known
        extra = self.config.torque_ratio * np.abs(self._tau_filtered)
        link = self.detector.update(residual, extra)
        ident = None
        if link > 0:
            ident = self.identify(link, residual)
            # A frictionless touch on a capsule lying on its own joint's axis (the Panda's
            # last link) leaves that joint's residual at zero and is isolated one link early:
            # such later links are tried too, and the better fit wins.
            for later in self._axial_links_after(link):
                other = self.identify(later, residual)
                if other.observable and other.fit_error < 0.5 * ident.fit_error:
                    ident = other
            link = ident.link
        self.last = ContactEstimate(residual, link > 0, link, ident)
        return self.last

    def _axial_links_after(self, link: int) -> list[int]:
        """Links ``j > link`` reached through capsules that lie on their joints' axes."""
        out = []
        segments = self.geometry.segments(self.data)
        for j in range(link + 1, self.robot.nv + 1):
            placement = self.data.oMi[j]
            J = pin.getJointJacobian(self.model, self.data, j, pin.LOCAL_WORLD_ALIGNED)
            z = J[3:, j - 1]  # joint j's axis in the world (zero for a prismatic joint)
            if np.linalg.norm(z) < 0.5:
                break
            off = [p - placement.translation for p in segments[j - 1]]
            if max(np.linalg.norm(np.cross(z, d)) for d in off) > 1e-6:
                break
            out.append(j)
        return out

    def identify(self, link: int, residual: np.ndarray) -> Identification:
        """Force and point on ``link`` from ``residual`` at the last updated configuration."""
        data = self.data
        J6 = pin.getJointJacobian(self.model, data, link, pin.LOCAL_WORLD_ALIGNED)
        segment = self.geometry.segments(data)[link - 1]
        return identify_contact(
            J6, data.oMi[link].translation.copy(), self.robot.upstream_joints(link), residual,
            segment, float(self.geometry.radii[link - 1]), self.robot.kind == "planar", link,
        )
