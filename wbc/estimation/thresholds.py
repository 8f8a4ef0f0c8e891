"""Detection thresholds above the model-error level, and how they were calibrated.

A threshold ``ε_j`` must exceed what the residual shows *without* any contact: the model
error of a real arm (mass and inertia errors, unmodelled friction) and the torque noise.
:func:`calibrate_thresholds` measures that level directly: it runs free motions of the true
arm (:func:`~wbc.estimation.rehearsal.rehearse`) for a set of mismatched models and noise,
runs the observer on each, and returns per joint

    ε_{0,j} = margin · max_t (|r_j(t)| − ρ |τ̄_j(t)|)⁺ + floor,

the fixed part of the thresholds ``ε_j(t) = ε_{0,j} + ρ |τ̄_j(t)|`` used by the estimator
(``τ̄``: the measured torque through the residual's lag, ``ρ = 1.5 δ`` for mass errors up to
``δ``).

The shipped defaults (:data:`CALIBRATED_THRESHOLDS`, one set per robot and per mass-error
level ``δ`` of :data:`MASS_ERROR_LEVELS`) were printed by
``python -c "from wbc.estimation.thresholds import _main; _main()"`` with
:func:`calibration_motions` (joint speeds and accelerations above those of the shipped
scenarios), mass errors of ``±δ`` (uniform and alternating per link), an unmodelled friction
of ``f_v = 0.2 N·m·s/rad``, ``f_c = 0.3 N·m`` on every joint, the default noise
(``σ = 0.05 N·m``), the default gain, ``margin = 1.5`` and ``floor = 0.5 N·m``. They are
fitted to those assumptions, not to a particular robot. The smaller the model error the
estimator is told to expect, the lower the thresholds and the earlier the detection.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wbc.defaults import DEFAULT_PERIOD
from wbc.errors import InvalidInputError
from wbc.estimation.drift import DEFAULT_BASELINE_TIME, baseline_deviation
from wbc.estimation.observer import MomentumObserver
from wbc.estimation.rehearsal import Reference, default_gravity, rehearse, sinusoid_reference
from wbc.estimation.sensing import ModelMismatch, TorqueNoise, mismatch_corners
from wbc.robot import Robot

#: Mass-error levels ``δ`` with calibrated thresholds.
MASS_ERROR_LEVELS: tuple[float, ...] = (0.0, 0.02, 0.05, 0.10)

#: ``ε_0`` (N·m) per robot and ``δ``, printed by ``_main()`` (see above). Fitted.
CALIBRATED_THRESHOLDS: dict[str, dict[float, tuple[float, ...]]] = {
    "planar4": {
        0.0: (1.83, 1.81, 2.06, 2.19),
        0.02: (1.83, 1.95, 2.01, 2.17),
        0.05: (2.07, 2.19, 2.05, 2.22),
        0.1: (2.48, 2.54, 2.15, 2.33),
    },
    "panda": {
        0.0: (1.38, 1.45, 1.54, 1.61, 1.64, 1.66, 1.59),
        0.02: (1.40, 1.47, 1.52, 1.36, 1.63, 1.71, 1.57),
        0.05: (1.39, 1.50, 1.52, 1.23, 1.66, 1.74, 1.57),
        0.1: (1.43, 1.53, 1.55, 0.98, 1.70, 1.80, 1.61),
    },
}

#: ``ε^d_0`` (N·m) of the drift test (:mod:`wbc.estimation.drift`, ``T_b`` =
#: :data:`~wbc.estimation.drift.DEFAULT_BASELINE_TIME`), printed by ``_main()`` with the same
#: motions, models, friction, noise, margin and floor as :data:`CALIBRATED_THRESHOLDS`. Fitted.
CALIBRATED_DRIFT_THRESHOLDS: dict[str, dict[float, tuple[float, ...]]] = {
    "planar4": {
        0.0: (1.64, 1.68, 1.82, 1.96),
        0.02: (1.55, 1.53, 1.75, 1.85),
        0.05: (1.57, 1.61, 1.64, 1.75),
        0.1: (1.66, 1.73, 1.67, 1.81),
    },
    "panda": {
        0.0: (1.29, 1.42, 1.47, 1.48, 1.49, 1.52, 1.49),
        0.02: (1.27, 1.45, 1.43, 1.51, 1.45, 1.54, 1.48),
        0.05: (1.25, 1.44, 1.36, 1.50, 1.43, 1.53, 1.50),
        0.1: (1.31, 1.46, 1.24, 1.54, 1.41, 1.55, 1.54),
    },
}

#: ``ρ = TORQUE_RATIO_PER_MASS_ERROR · δ``: the threshold part that follows the torque.
TORQUE_RATIO_PER_MASS_ERROR = 1.5

#: Friction the calibration assumes the observer does not know (every joint).
CALIBRATION_VISCOUS = 0.2
CALIBRATION_COULOMB = 0.3


def mass_error_level(mass_error: float) -> float:
    """The smallest calibrated level ``≥ mass_error``; ``ValueError`` above the largest."""
    for level in MASS_ERROR_LEVELS:
        if mass_error <= level + 1e-12:
            return level
    raise InvalidInputError(
        f"mass_error {mass_error} is above the calibrated levels {MASS_ERROR_LEVELS}: pass "
        "EstimatorConfig(thresholds=..., torque_ratio=...) from calibrate_thresholds"
    )


def default_thresholds(robot_name: str, mass_error: float = 0.10) -> tuple[float, ...] | None:
    """The calibrated ``ε_0`` of a shipped robot for mass errors up to ``mass_error``.

    ``None`` for a robot without calibration.
    """
    table = CALIBRATED_THRESHOLDS.get(robot_name)
    return None if table is None else table[mass_error_level(mass_error)]


def default_drift_thresholds(robot_name: str, mass_error: float = 0.10) -> tuple[float, ...] | None:
    """The calibrated ``ε^d_0`` of the drift test for mass errors up to ``mass_error``."""
    table = CALIBRATED_DRIFT_THRESHOLDS.get(robot_name)
    return None if table is None else table[mass_error_level(mass_error)]


def corners(n: int, mass_error: float) -> list[ModelMismatch]:
    """The mismatched models a level is calibrated on (friction always unmodelled)."""
    if mass_error == 0.0:
        return [ModelMismatch(1.0, CALIBRATION_VISCOUS, CALIBRATION_COULOMB)]
    return mismatch_corners(n, mass_error, CALIBRATION_VISCOUS, CALIBRATION_COULOMB)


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


def calibration_speeds(robot: Robot, period: float = DEFAULT_PERIOD) -> np.ndarray:
    """The fastest each joint moves in :func:`calibration_motions` (rad/s, its references).

    ``ε_0`` holds the friction error ``f̃_v |q̇| + f̃_c`` only up to these speeds; the
    estimator adds ``f̃_v (|q̇| − v_cal)⁺`` above them (:class:`~wbc.estimation.estimator.
    ContactEstimator`). planar4: 2.51, 2.51, 3.14, 3.77 rad/s; Panda: 1.10 to 2.42 rad/s.
    """
    fastest = np.zeros(robot.nv)
    for reference, duration in calibration_motions(robot):
        for t in np.arange(0.0, duration + 0.5 * period, period):
            fastest = np.maximum(fastest, np.abs(reference(float(t))[1]))
    return fastest


def residual_history(
    robot: Robot,
    reference: Reference,
    duration: float,
    mismatch: ModelMismatch,
    noise: TorqueNoise | None,
    gain: float,
    period: float = DEFAULT_PERIOD,
    substeps: int = 5,
) -> tuple[np.ndarray, np.ndarray]:
    """Observer residuals and low-passed torques ``τ̄`` (T × n each) over one free motion."""
    log = rehearse(robot, reference, duration, period, substeps, mismatch, noise)
    observer = MomentumObserver(robot.model, gain, period, default_gravity(robot))
    a = gain * period
    residuals, filtered = [], []
    tau_bar = np.zeros(robot.nv)  # as in the estimator: the torques held before this sample
    for k, (q, v, tau) in enumerate(zip(log.q, log.qdot, log.tau_measured, strict=True)):
        residuals.append(observer.update(q, v, tau))
        filtered.append(tau_bar.copy())
        tau_bar = tau.copy() if k == 0 else (1.0 - a) * tau_bar + a * tau
    return np.array(residuals), np.array(filtered)


def calibrate_thresholds(
    robot: Robot,
    gain: float,
    motions: Sequence[tuple[Reference, float]] | None = None,
    mismatches: Sequence[ModelMismatch] | None = None,
    noise_std: float = 0.05,
    margin: float = 1.5,
    floor: float = 0.5,
    period: float = DEFAULT_PERIOD,
    mass_error: float = 0.10,
    torque_ratio: float | None = None,
    baseline_time: float | None = None,
) -> np.ndarray:
    """``ε_0 = margin · max (|r| − ρ|τ̄|)⁺ + floor`` over free motions and mismatched models.

    ``mismatches`` default to :func:`corners` of ``mass_error``; ``torque_ratio`` to
    ``1.5 · mass_error``. With ``baseline_time`` (s): the drift test's ``ε^d_0``, from
    ``r − r_b`` and ``τ̄ − τ̄_b`` instead of ``r`` and ``τ̄`` (:mod:`wbc.estimation.drift`).
    """
    motions = list(motions) if motions is not None else calibration_motions(robot)
    if mismatches is None:
        mismatches = corners(robot.nv, mass_error)
    if torque_ratio is None:
        torque_ratio = TORQUE_RATIO_PER_MASS_ERROR * mass_error
    peak = np.zeros(robot.nv)
    for i, mismatch in enumerate(mismatches):
        for j, (reference, duration) in enumerate(motions):
            noise = TorqueNoise(std=noise_std, seed=100 * i + j)
            r, tau_bar = residual_history(robot, reference, duration, mismatch, noise, gain, period)
            if baseline_time is not None:
                r, tau_bar = baseline_deviation(r, tau_bar, baseline_time, period)
            excess = np.maximum(np.abs(r) - torque_ratio * np.abs(tau_bar), 0.0)
            peak = np.maximum(peak, excess.max(axis=0))
    return margin * peak + floor


def _main() -> None:  # pragma: no cover - prints the tables pasted above
    from wbc.estimation.estimator import DEFAULT_GAIN
    from wbc.robot_loading import load_robot

    for table, baseline in (("CALIBRATED_THRESHOLDS", None), ("DRIFT", DEFAULT_BASELINE_TIME)):
        print(f"{table} (baseline_time={baseline}):")
        for name in ("planar4", "panda"):
            robot = load_robot(name)
            print(f"    {name!r}: {{")
            for level in MASS_ERROR_LEVELS:
                eps = calibrate_thresholds(
                    robot, DEFAULT_GAIN, mass_error=level, baseline_time=baseline
                )
                print(f"        {level}: ({', '.join(f'{e:.2f}' for e in eps)}),", flush=True)
            print("    },")


if __name__ == "__main__":  # pragma: no cover
    _main()
