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

Size: about 385 lines, over the ~300 of the other modules: the estimator and its
:class:`EstimatorConfig`, whose docstring documents every setting (the API reference is
generated from it); the stages themselves live in :mod:`.observer`, :mod:`.isolation`,
:mod:`.identification`, :mod:`.drift` and :mod:`.thresholds`. The config is the part to move
out if the module grows again.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from wbc.contact import Contact
from wbc.defaults import DEFAULT_PERIOD
from wbc.errors import InvalidInputError
from wbc.estimation.drift import DEFAULT_BASELINE_TIME, ResidualBaseline
from wbc.estimation.identification import Identification, identify_contact
from wbc.estimation.isolation import ContactDetector
from wbc.estimation.observer import MomentumObserver
from wbc.estimation.rehearsal import default_gravity
from wbc.estimation.thresholds import (
    CALIBRATION_COULOMB,
    CALIBRATION_VISCOUS,
    TORQUE_RATIO_PER_MASS_ERROR,
    calibration_speeds,
    default_drift_thresholds,
    default_thresholds,
    mass_error_level,
)
from wbc.robot import Robot
from wbc.simulation.geometry import LinkGeometry

#: Default observer gain ``k_i`` (1/s): a 2 ms time constant, ``k T = 0.5`` at 1 kHz.
DEFAULT_GAIN = 500.0


@dataclass(frozen=True)
class EstimatorConfig:
    """Settings of :class:`ContactEstimator`.

    Args:
        period: sampling period ``T`` (s), the controller's.
        gain: observer gain ``k_i`` (1/s), one value or one per joint; ``k_i T < 1``.
        mass_error: the relative error ``δ`` of the model's link masses the thresholds must
            tolerate (calibrated levels 0, 2, 5 and 10 %; a value in between takes the next
            level up).
        thresholds: fixed part ``ε_{0,j}`` of the detection thresholds (N·m), one per joint;
            ``None`` takes the calibrated defaults of :mod:`wbc.estimation.thresholds` for
            the shipped robots at ``mass_error``.
        torque_ratio: ``ρ``, the part of the threshold that follows the low-passed joint
            torque, ``ε_j = ε_{0,j} + ρ |τ̄_j|``; ``None``: ``1.5 · mass_error``.
        release_ratio: hysteresis, the contact is released below ``release_ratio · ε_j``.
        link_radius: capsule radius of every link or one per link (m), as in the plant.
        gravity: the model's gravity (m/s²); ``None``: off for planar arms, ``−9.81 z`` else.
        viscous, coulomb: a known joint friction ``−(f_v q̇ + f_c tanh(q̇/v_s))`` that the
            estimator adds to the measured torque (default none).
        coulomb_speed: ``v_s`` (rad/s).
        baseline_time: ``T_b`` (s) of the drift test (:mod:`wbc.estimation.drift`), which
            runs beside the absolute one; ``None`` turns it off.
        drift_thresholds: ``ε^d_{0,j}`` of the drift test (N·m); ``None`` takes the
            calibrated defaults at ``mass_error`` (shipped robots, default ``T_b`` only).
        friction_error_viscous, friction_error_coulomb: the friction model error ``f̃_v``
            (N·m·s/rad), ``f̃_c`` (N·m) the drift test tolerates on top of ``ε^d_0``:
            ``ε^d_j += |φ_j − φ_{b,j}|``, ``φ = f̃_v q̇ + f̃_c tanh(q̇/v_s)``
            (:mod:`wbc.estimation.drift`); default the unmodelled friction the thresholds
            were calibrated with. One value or one per joint; 0 turns the term off.
        calibration_speed: the joint speeds ``v_cal`` (rad/s) up to which ``ε_0`` already
            holds the friction error; above them the thresholds grow with it,
            ``ε_j += f̃_v (|q̄̇_j| − v_cal,j)⁺`` (``q̄̇``: the velocity through the residual's
            lag). ``None``: the calibration motions' speeds
            (:func:`~wbc.estimation.thresholds.calibration_speeds`) with the calibrated
            thresholds, no such term with your own ``thresholds``.
    """

    period: float = DEFAULT_PERIOD
    gain: float | tuple[float, ...] = DEFAULT_GAIN
    mass_error: float = 0.10
    thresholds: tuple[float, ...] | None = None
    torque_ratio: float | None = None
    release_ratio: float = 0.5
    link_radius: float | tuple[float, ...] | None = None
    gravity: tuple[float, float, float] | None = None
    viscous: float | tuple[float, ...] = 0.0
    coulomb: float | tuple[float, ...] = 0.0
    coulomb_speed: float = 0.01
    baseline_time: float | None = DEFAULT_BASELINE_TIME
    drift_thresholds: tuple[float, ...] | None = None
    friction_error_viscous: float | tuple[float, ...] = CALIBRATION_VISCOUS
    friction_error_coulomb: float | tuple[float, ...] = CALIBRATION_COULOMB
    calibration_speed: float | tuple[float, ...] | None = None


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
        geometry: the link capsules to identify contacts on (e.g. the plant's
            ``PlantConfig.link_geometry(robot)`` when they are fitted to meshes); default the
            joint-to-joint capsules of radius ``config.link_radius``.

    Raises:
        ValueError: a non-serial kinematic tree, missing thresholds for a robot without
            calibrated defaults, or invalid settings.
    """

    def __init__(
        self,
        robot: Robot,
        config: EstimatorConfig | None = None,
        geometry: LinkGeometry | None = None,
    ) -> None:
        self.robot = robot
        self.config = cfg = config or EstimatorConfig()
        model = robot.model
        if any(model.parents[j] != j - 1 for j in range(1, model.njoints)) or any(
            model.joints[j].nv != 1 for j in range(1, model.njoints)
        ):
            raise InvalidInputError(
                f"robot {robot.name!r}: the contact estimator needs a serial chain of "
                "1-DOF joints (isolation reads the residual joint by joint along the chain)"
            )
        gravity = cfg.gravity if cfg.gravity is not None else default_gravity(robot)
        self.observer = MomentumObserver(model, cfg.gain, cfg.period, gravity)
        if not (np.isfinite(cfg.mass_error) and cfg.mass_error >= 0.0):
            raise InvalidInputError(f"mass_error must be ≥ 0, got {cfg.mass_error}")
        eps = cfg.thresholds
        if eps is None:
            eps = default_thresholds(robot.name, cfg.mass_error)
        self.torque_ratio = cfg.torque_ratio
        if self.torque_ratio is None:
            level = mass_error_level(cfg.mass_error) if cfg.thresholds is None else cfg.mass_error
            self.torque_ratio = TORQUE_RATIO_PER_MASS_ERROR * level
        if eps is None:
            raise InvalidInputError(
                f"robot {robot.name!r} has no calibrated detection thresholds: pass "
                "EstimatorConfig(thresholds=...) (see wbc.estimation.calibrate_thresholds)"
            )
        thresholds = np.broadcast_to(np.asarray(eps, dtype=float), (robot.nv,)).copy()
        self.detector = ContactDetector(thresholds, cfg.release_ratio)
        self.baseline: ResidualBaseline | None = None
        self._drift_eps: np.ndarray | None = None
        if cfg.baseline_time is not None:
            drift = cfg.drift_thresholds
            if drift is None and cfg.thresholds is None:
                if cfg.baseline_time == DEFAULT_BASELINE_TIME:
                    drift = default_drift_thresholds(robot.name, cfg.mass_error)
            if drift is not None:  # no calibration for it: the absolute test alone
                self.baseline = ResidualBaseline(cfg.baseline_time, cfg.period)
                # Validated like the absolute thresholds (finite, > 0).
                checked = ContactDetector(np.asarray(drift, dtype=float), cfg.release_ratio)
                self._drift_eps = checked.thresholds
                if self._drift_eps.shape != (robot.nv,):
                    raise InvalidInputError(
                        f"drift_thresholds need {robot.nv} values, got {drift!r}"
                    )
        self.geometry = geometry if geometry is not None else LinkGeometry(robot, cfg.link_radius)
        self.model = model
        self.data = model.createData()
        self._ee = model.getFrameId(robot.ee_frame)
        self._fv = np.broadcast_to(np.asarray(cfg.viscous, dtype=float), (robot.nv,)).copy()
        self._fc = np.broadcast_to(np.asarray(cfg.coulomb, dtype=float), (robot.nv,)).copy()
        self._fv_error = _per_joint(cfg.friction_error_viscous, robot.nv, "friction_error_viscous")
        self._fc_error = _per_joint(cfg.friction_error_coulomb, robot.nv, "friction_error_coulomb")
        if not (np.isfinite(self.torque_ratio) and 0.0 <= self.torque_ratio < 1.0):
            raise InvalidInputError(f"torque_ratio must be in [0, 1), got {self.torque_ratio}")
        if cfg.calibration_speed is not None:
            speed = np.nan_to_num(np.asarray(cfg.calibration_speed, dtype=float), posinf=1e300)
            self._v_cal = _per_joint(speed, robot.nv, "calibration_speed")  # inf: off
        elif cfg.thresholds is None:
            self._v_cal = calibration_speeds(robot)
        else:
            self._v_cal = np.full(robot.nv, np.inf)
        self._tau_filtered: np.ndarray | None = None
        self._v_filtered = np.zeros(robot.nv)
        self._qdot = np.zeros(robot.nv)
        self.last: ContactEstimate | None = None

    @property
    def thresholds(self) -> np.ndarray:
        """The thresholds ``ε_j`` of the last sample (fixed part before the first)."""
        return self.detector.current.copy()

    def reset(self) -> None:
        self.observer.reset()
        self.detector.reset()
        if self.baseline is not None:
            self.baseline.reset()
        self._tau_filtered = None
        self._v_filtered = np.zeros(self.robot.nv)
        self.last = None

    def update(
        self,
        q: np.ndarray,
        qdot: np.ndarray,
        tau: np.ndarray,
        ee_force: Sequence[float] | np.ndarray | None = None,
    ) -> ContactEstimate:
        """One sample: measured ``q``, ``q̇``, joint torque ``τ`` and the wrist sensor's force.

        Same as :meth:`observe` then :meth:`hold`.

        Args:
            q, qdot: measured joint state.
            tau: measured joint torque applied by the drives (N·m), held until the next call.
            ee_force: measured world force on the end effector (N), e.g. the cooperative
                hand; it is added to the known torques so that it is not taken for a
                collision. ``None``: no wrist sensor.
        """
        # Validate everything first so that a bad input leaves the estimator untouched.
        self.robot.check_q(tau, "tau")
        _check_force(ee_force)
        estimate = self.observe(q, qdot)
        self.hold(tau, ee_force)
        return estimate

    def observe(self, q: np.ndarray, qdot: np.ndarray) -> ContactEstimate:
        """The estimate at a new sample, from the torques :meth:`hold` gave for the period.

        For a loop that knows a period's torque only once it is over (a simulated tick's
        mean torque): ``hold(τ over the tick, F_ee)`` then ``observe(q, q̇)`` at its end.
        """
        q = self.robot.check_q(q)
        qdot = self.robot.check_q(qdot, "qdot")
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        self._qdot = qdot
        residual = self.observer.observe(q, qdot)
        extra = None
        if self._tau_filtered is not None:
            # The friction error beyond what ε_0 was calibrated on grows with the speed.
            faster = np.maximum(np.abs(self._v_filtered) - self._v_cal, 0.0)
            extra = self.torque_ratio * np.abs(self._tau_filtered) + self._fv_error * faster
        drift = None
        if self.baseline is not None and self._drift_eps is not None:
            tau_bar = self._tau_filtered if self._tau_filtered is not None else 0.0 * residual
            # Frozen while a contact is held: the baseline must not absorb it.
            held = self.detector.detected
            d, dtau = self.baseline.deviation(residual, tau_bar, held)
            # The friction model's error follows the velocity, not the torque.
            friction = self._fv_error * qdot + self._fc_error * np.tanh(
                qdot / self.config.coulomb_speed
            )
            dphi = self.baseline.friction_deviation(friction, held)
            eps_d = self._drift_eps + self.torque_ratio * np.abs(dtau) + np.abs(dphi)
            drift = (d, eps_d)
        held = self.detector.detected
        link = self.detector.update(residual, extra, drift)
        if drift is not None and held and not self.detector.detected:
            assert self.baseline is not None
            self.baseline.restart(residual, tau_bar, friction, self.detector.current)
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

    def hold(self, tau: np.ndarray, ee_force: Sequence[float] | np.ndarray | None = None) -> None:
        """The measured drive torque (and wrist force) from the last :meth:`observe` on.

        The known torque is ``τ − τ_f,nominal(q̇) + J_eeᵀ F_ee`` at the observed sample.
        """
        tau = self.robot.check_q(tau, "tau")
        qdot = self._qdot
        known = tau - self._fv * qdot - self._fc * np.tanh(qdot / self.config.coulomb_speed)
        f = _check_force(ee_force)
        if f is not None:
            J = pin.getFrameJacobian(self.model, self.data, self._ee, pin.LOCAL_WORLD_ALIGNED)
            known = known + J[:3].T @ f
        self.observer.hold(known)
        # τ̄: the known torque through the residual's own lag, for ε = ε_0 + ρ |τ̄|.
        if self._tau_filtered is None:
            self._tau_filtered = known.copy()
            self._v_filtered = qdot.copy()
        else:
            a = self.observer.gains * self.observer.period
            self._tau_filtered = (1.0 - a) * self._tau_filtered + a * known
            # q̄̇: the velocity of the friction error held over the period, through the same lag.
            self._v_filtered = (1.0 - a) * self._v_filtered + a * qdot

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
            J6,
            data.oMi[link].translation.copy(),
            self.robot.upstream_joints(link),
            residual,
            segment,
            float(self.geometry.radii[link - 1]),
            self.robot.kind == "planar",
            link,
        )


def _per_joint(value: float | Sequence[float], n: int, name: str) -> np.ndarray:
    """``value`` broadcast to one finite, non-negative entry per joint."""
    try:
        out = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except ValueError:
        raise InvalidInputError(f"{name} needs one value or {n}, got {value!r}") from None
    if not np.all(np.isfinite(out)) or np.any(out < 0.0):
        raise InvalidInputError(f"{name} must be finite and ≥ 0, got {value!r}")
    return out


def _check_force(ee_force: Sequence[float] | np.ndarray | None) -> np.ndarray | None:
    if ee_force is None:
        return None
    f = np.asarray(ee_force, dtype=float).reshape(-1)
    if f.shape != (3,) or not np.all(np.isfinite(f)):
        raise InvalidInputError(f"ee_force must be a finite 3-vector (N), got {ee_force!r}")
    return f
