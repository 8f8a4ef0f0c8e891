"""Detection thresholds above the model-error level, and how they were calibrated.

A threshold ``ε_j`` must exceed what the residual shows *without* any contact: the model
error of a real arm (mass and inertia errors, unmodelled friction) and the torque noise.
:func:`calibrate_thresholds` measures that level directly: it runs free motions of the true
arm (:func:`~wbc.estimation.rehearsal.rehearse`) for a set of mismatched models and noise,
runs the observer on each, and returns per joint

    ε_{0,j} = margin · max_t (|r_j(t)| − ρ |τ̄_j(t)|)⁺ + floor,

the fixed part of the thresholds ``ε_j(t) = ε_{0,j} + ρ |τ̄_j(t)|`` used by the estimator
(``τ̄``: the measured torque through the residual's lag, ``ρ`` = :data:`TORQUE_RATIO`).

The shipped defaults (:data:`CALIBRATED_THRESHOLDS`) were printed by
``python -m wbc.estimation.thresholds`` with :func:`calibration_motions` (joint speeds and
accelerations above those of the shipped scenarios), mass errors of ±10 % (uniform and
alternating per link), an unmodelled friction of ``f_v = 0.2 N·m·s/rad``,
``f_c = 0.3 N·m`` on every joint, the default noise (``σ = 0.05 N·m``), ``margin = 1.5`` and
``floor = 0.5 N·m``. They are fitted to those assumptions, not to a particular robot.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wbc.estimation.observer import MomentumObserver
from wbc.estimation.rehearsal import Reference, default_gravity, rehearse, sinusoid_reference
from wbc.estimation.sensing import ModelMismatch, TorqueNoise, mismatch_corners
from wbc.robot import Robot

#: ``ε_j`` (N·m) per robot, printed by ``python -m wbc.estimation.thresholds`` (see above).
CALIBRATED_THRESHOLDS: dict[str, tuple[float, ...]] = {
    "planar4": (2.42, 2.49, 2.09, 2.22),
    "panda": (1.38, 1.47, 1.51, 0.94, 1.64, 1.71, 1.44),
}

#: ``ρ``: the threshold part proportional to the low-passed torque (1.5 × a 10 % mass error).
TORQUE_RATIO = 0.15

#: Friction the calibration assumes the observer does not know (every joint).
CALIBRATION_VISCOUS = 0.2
CALIBRATION_COULOMB = 0.3
CALIBRATION_MASS_ERROR = 0.10


def default_thresholds(robot_name: str) -> tuple[float, ...] | None:
    """The calibrated thresholds of a shipped robot, ``None`` for any other."""
    return CALIBRATED_THRESHOLDS.get(robot_name)


def calibration_motions(robot: Robot) -> list[tuple[Reference, float]]:
    """Free motions ``(reference, duration)`` covering the shipped scenarios' speeds."""
    n = robot.nv
    if robot.kind == "planar":
        q0 = np.array([2.37, 0.75, -0.17, -1.72])[:n] if n == 4 else np.full(n, 0.3)
        amp, freq = 0.5, np.array([0.8, 0.8, 1.0, 1.2, 1.2, 1.2, 1.2])[:n]
    else:
        q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])[:n]
        amp, freq = 0.35, np.array([0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1])[:n]
    phases = (np.zeros(n), np.linspace(0.0, np.pi, n))
    return [(sinusoid_reference(q0, amp, freq, ph), 1.5) for ph in phases]


def residual_history(
    robot: Robot, reference: Reference, duration: float, mismatch: ModelMismatch,
    noise: TorqueNoise | None, gain: float, period: float = 1e-3, substeps: int = 5,
) -> tuple[np.ndarray, np.ndarray]:
    """Observer residuals and low-passed torques ``τ̄`` (T × n each) over one free motion."""
    log = rehearse(robot, reference, duration, period, substeps, mismatch, noise)
    observer = MomentumObserver(robot.model, gain, period, default_gravity(robot))
    a = gain * period
    residuals, filtered = [], []
    tau_bar = log.tau_measured[0].copy()
    for q, v, tau in zip(log.q, log.qdot, log.tau_measured, strict=True):
        residuals.append(observer.update(q, v, tau))
        tau_bar = (1.0 - a) * tau_bar + a * tau
        filtered.append(tau_bar.copy())
    return np.array(residuals), np.array(filtered)


def calibrate_thresholds(
    robot: Robot,
    gain: float,
    motions: Sequence[tuple[Reference, float]] | None = None,
    mismatches: Sequence[ModelMismatch] | None = None,
    noise_std: float = 0.05,
    margin: float = 1.5,
    floor: float = 0.5,
    period: float = 1e-3,
    torque_ratio: float = TORQUE_RATIO,
) -> np.ndarray:
    """``ε_0 = margin · max (|r| − ρ|τ̄|)⁺ + floor`` over free motions and mismatched models."""
    motions = list(motions) if motions is not None else calibration_motions(robot)
    if mismatches is None:
        mismatches = mismatch_corners(robot.nv, CALIBRATION_MASS_ERROR,
                                      CALIBRATION_VISCOUS, CALIBRATION_COULOMB)
    peak = np.zeros(robot.nv)
    for i, mismatch in enumerate(mismatches):
        for j, (reference, duration) in enumerate(motions):
            noise = TorqueNoise(std=noise_std, seed=100 * i + j)
            r, tau_bar = residual_history(robot, reference, duration, mismatch, noise, gain,
                                          period)
            excess = np.maximum(np.abs(r) - torque_ratio * np.abs(tau_bar), 0.0)
            peak = np.maximum(peak, excess.max(axis=0))
    return margin * peak + floor


def _main() -> None:  # pragma: no cover - prints the table pasted into CALIBRATED_THRESHOLDS
    import wbc
    from wbc.estimation.estimator import DEFAULT_GAIN

    for name in ("planar4", "panda"):
        eps = calibrate_thresholds(wbc.load_robot(name), DEFAULT_GAIN)
        print(f"{name!r}: ({', '.join(f'{e:.2f}' for e in eps)}),")


if __name__ == "__main__":  # pragma: no cover
    _main()
