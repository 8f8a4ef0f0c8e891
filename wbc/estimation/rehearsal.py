"""A torque-controlled "true" arm for exercising the estimator without the full plant.

The observer needs measured joint torques, which the velocity-servoed scenario plant does
not have to model; this small simulator gives the estimator its own ground truth:

* the true arm is the nominal model with a :class:`~wbc.estimation.sensing.ModelMismatch`
  applied (mass errors, unmodelled friction);
* a computed-torque law on the *nominal* model tracks a smooth joint reference,
  ``τ = M̂ (q̈_r + K_d (q̇_r − q̇) + K_p (q_r − q)) + ĥ``, held over each control period;
* optional touches — point forces fixed on a link, with a smooth onset — and a cooperative
  hand pushing on the end effector (which the estimator is told about, as a wrist
  force/torque sensor would);
* the true dynamics ``M q̈ + h = τ + τ_f + τ_ext`` are integrated by Pinocchio's ABA with
  semi-implicit Euler at ``period / substeps``.

Sampled every period: ``q``, ``q̇``, the measured torque (with :class:`TorqueNoise`), the true
external joint torque of the touches and the hand force.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from wbc.defaults import DEFAULT_PERIOD
from wbc.errors import InvalidInputError
from wbc.estimation.sensing import ModelMismatch, TorqueNoise
from wbc.robot import Robot

#: ``f(t) -> (q_r, q̇_r, q̈_r)``: a joint reference.
Reference = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


def default_gravity(robot: Robot) -> np.ndarray:
    """wbc's convention: planar arms lie in a horizontal plane, spatial arms feel −9.81 z."""
    return np.zeros(3) if robot.kind == "planar" else np.array([0.0, 0.0, -9.81])


def sinusoid_reference(
    q0: np.ndarray,
    amplitude: float | Sequence[float] | np.ndarray,
    frequency: float | Sequence[float] | np.ndarray,
    phase: float | Sequence[float] | np.ndarray = 0.0,
) -> Reference:
    """``q_r = q0 + A sin(2π f t + φ) − A sin φ`` per joint (starts at ``q0``)."""
    q0 = np.asarray(q0, dtype=float)
    A, f, phi = (
        np.broadcast_to(np.asarray(x, dtype=float), q0.shape) for x in (amplitude, frequency, phase)
    )
    w = 2.0 * np.pi * f

    def ref(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        arg = w * t + phi
        return (q0 + A * (np.sin(arg) - np.sin(phi)), A * w * np.cos(arg), -A * w**2 * np.sin(arg))

    return ref


@dataclass(frozen=True)
class Touch:
    """A point force on a link: ``force`` (N) at ``local_point`` (link frame, m).

    ``force`` is in world axes, or in the link's axes when ``in_link_frame`` (it then turns
    with the link, like a contact normal). The force ramps in over ``rise`` seconds from
    ``onset`` (raised cosine) and stays on for ``duration`` seconds after the ramp ends
    (``inf``: to the end of the run).
    """

    link: int
    local_point: np.ndarray
    force: np.ndarray
    onset: float = 0.0
    rise: float = 0.02
    duration: float = np.inf
    in_link_frame: bool = False

    def magnitude(self, t: float) -> float:
        """Profile factor in ``[0, 1]``."""
        if t < self.onset:
            return 0.0
        if t < self.onset + self.rise:
            return 0.5 - 0.5 * np.cos(np.pi * (t - self.onset) / self.rise)
        return 1.0 if t <= self.onset + self.rise + self.duration else 0.0


@dataclass
class RehearsalLog:
    """Samples at every control period (``T`` rows)."""

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    tau_measured: np.ndarray
    tau_ext: np.ndarray
    hand_force: np.ndarray
    touch_points: np.ndarray  # T × 3, world point of the first touch (NaN when none)
    touch_forces: np.ndarray  # T × 3, world force of the first touch
    meta: dict = field(default_factory=dict)


def rehearse(
    robot: Robot,
    reference: Reference,
    duration: float,
    period: float = DEFAULT_PERIOD,
    substeps: int = 10,
    mismatch: ModelMismatch | None = None,
    noise: TorqueNoise | None = None,
    touches: Sequence[Touch] = (),
    hand: Callable[[float], np.ndarray] | None = None,
    gains: tuple[float, float] = (400.0, 40.0),
) -> RehearsalLog:
    """Run the true arm under computed torque and sample it (see the module docstring)."""
    nominal = pin.Model(robot.model)
    nominal.gravity.linear = default_gravity(robot)
    mismatch = mismatch or ModelMismatch()
    true = mismatch.true_model(nominal)
    nd, td = nominal.createData(), true.createData()
    ee = true.getFrameId(robot.ee_frame)
    kp, kd = gains
    steps = int(round(duration / period))
    dt = period / substeps
    q, qdot, _ = reference(0.0)
    q, qdot = q.copy(), qdot.copy()
    n = robot.nv
    out = {k: np.zeros((steps, n)) for k in ("q", "qdot", "tau", "tau_ext")}
    hand_f = np.zeros((steps, 3))
    points = np.full((steps, 3), np.nan)
    forces = np.zeros((steps, 3))

    def external(
        t: float, q: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
        pin.computeJointJacobians(true, td, q)
        pin.updateFramePlacements(true, td)
        tau_ext = np.zeros(n)
        first_point, first_force = None, np.zeros(3)
        for touch in touches:
            f = touch.magnitude(t) * np.asarray(touch.force, dtype=float)
            if touch.in_link_frame:
                f = td.oMi[touch.link].rotation @ f
            x = td.oMi[touch.link].act(np.asarray(touch.local_point, dtype=float))
            J = pin.getJointJacobian(true, td, touch.link, pin.LOCAL_WORLD_ALIGNED)
            Jv = J[:3] - pin.skew(x - td.oMi[touch.link].translation) @ J[3:]
            tau_ext += Jv.T @ f
            if first_point is None:
                first_point, first_force = x, f
        fh = np.zeros(3) if hand is None else np.asarray(hand(t), dtype=float)
        if hand is not None:
            Jee = pin.getFrameJacobian(true, td, ee, pin.LOCAL_WORLD_ALIGNED)[:3]
            tau_ext = tau_ext + Jee.T @ fh
        return tau_ext, fh, first_point, first_force

    for k in range(steps):
        t = k * period
        qr, vr, ar = reference(t)
        tau = pin.rnea(nominal, nd, q, qdot, ar + kd * (vr - qdot) + kp * (qr - q))
        tau = np.asarray(tau).copy()
        tau_ext, fh, point, force = external(t, q)
        out["q"][k], out["qdot"][k] = q, qdot
        out["tau"][k] = tau if noise is None else noise.measure(tau)
        hand_f[k] = fh
        out["tau_ext"][k] = tau_ext - (0.0 if hand is None else _ee_torque(true, td, ee, fh))
        if point is not None:
            points[k], forces[k] = point, force
        for i in range(substeps):
            ts = t + i * dt
            ext = tau_ext if i == 0 else external(ts, q)[0]
            acc = pin.aba(true, td, q, qdot, tau + ext + mismatch.friction_torque(qdot))
            qdot = qdot + dt * acc
            q = q + dt * qdot
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qdot))):
            raise InvalidInputError("rehearsal diverged: lower the reference speed or the gains")
    return RehearsalLog(
        np.arange(steps) * period,
        out["q"],
        out["qdot"],
        out["tau"],
        out["tau_ext"],
        hand_f,
        points,
        forces,
        {"period": period, "substeps": substeps},
    )


def _ee_torque(model: pin.Model, data: pin.Data, ee: int, force: np.ndarray) -> np.ndarray:
    return pin.getFrameJacobian(model, data, ee, pin.LOCAL_WORLD_ALIGNED)[:3].T @ force
