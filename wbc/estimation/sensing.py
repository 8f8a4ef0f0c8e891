"""What the observer is up against in simulation: torque-sensor noise and a mismatched model.

**Torque measurement.** The observer needs the torque ``τ`` the drives apply to the links.
On an arm with joint torque sensors (Franka Panda, KUKA iiwa) it is measured on the link side
of the gearbox; on one without (UR5) it is inferred from motor currents, and the gearbox's
friction is then part of what the observer cannot explain. :class:`TorqueNoise` models the
measurement as

    τ_meas = τ + b + σ w_k,       w_k ~ N(0, 1) i.i.d. per joint and sample,

with a constant per-joint bias ``b`` (an offset left after calibration) and white noise of
standard deviation ``σ``. Under the observer's low-pass the white part reaches the residual
with standard deviation ``σ √(k T / (2 − k T))`` (the discrete lag's noise gain), the bias in
full; the detection thresholds must sit above both.

**Model mismatch.** :class:`ModelMismatch` makes the "true" arm differ from the nominal URDF
the observer believes in: every link's mass and rotational inertia scaled by ``1 + δ_i``
(centre of mass kept), and a joint friction the observer does not model,

    τ_f = −(f_v q̇ + f_c tanh(q̇ / v_s)),

viscous ``f_v`` plus a smoothed Coulomb term ``f_c`` (``v_s`` sets the smoothing). In free
motion the residual then reads ``r ≈ ΔM q̈ + ΔC q̇ + Δg + τ_f`` instead of zero.

The numbers shipped with wbc (``NOISE_STD``, the mismatch corners used to set the thresholds
in :mod:`wbc.estimation.thresholds`) are modelling assumptions, not data from a robot.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
import pinocchio as pin

from wbc.errors import InvalidInputError

#: Default white-noise level of the torque measurement (N·m), every joint.
NOISE_STD = 0.05


def _per_joint(value: float | Sequence[float] | np.ndarray, n: int, name: str) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    if np.any(~np.isfinite(arr)):
        raise InvalidInputError(f"{name} must be finite, got {value!r}")
    return arr


@dataclass
class TorqueNoise:
    """Additive bias plus white Gaussian noise on the measured joint torques.

    Args:
        std: ``σ`` (N·m), one value or one per joint, ≥ 0.
        bias: ``b`` (N·m), one value or one per joint.
        seed: seed of the noise generator (runs are reproducible).
    """

    std: float | Sequence[float] = NOISE_STD
    bias: float | Sequence[float] = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if np.any(np.asarray(self.std, dtype=float) < 0.0):
            raise InvalidInputError(f"noise std must be ≥ 0, got {self.std!r}")
        self._rng = np.random.default_rng(self.seed)

    def measure(self, tau: np.ndarray) -> np.ndarray:
        """``τ + b + σ w`` for one sample."""
        tau = np.asarray(tau, dtype=float)
        n = tau.shape[0]
        std = _per_joint(self.std, n, "std")
        bias = _per_joint(self.bias, n, "bias")
        return tau + bias + std * self._rng.standard_normal(n)


@dataclass(frozen=True)
class ModelMismatch:
    """How the true arm differs from the nominal model.

    Args:
        mass_scale: ``1 + δ_i`` per link (or one value): mass and rotational inertia factor.
        viscous: ``f_v`` (N·m·s/rad) per joint (or one value), ≥ 0.
        coulomb: ``f_c`` (N·m) per joint (or one value), ≥ 0.
        coulomb_speed: ``v_s`` (rad/s), > 0, the tanh smoothing of the Coulomb term.
    """

    mass_scale: float | tuple[float, ...] = 1.0
    viscous: float | tuple[float, ...] = 0.0
    coulomb: float | tuple[float, ...] = 0.0
    coulomb_speed: float = 0.01

    def __post_init__(self) -> None:
        if np.any(np.asarray(self.mass_scale, dtype=float) <= 0.0):
            raise InvalidInputError(f"mass_scale must be > 0, got {self.mass_scale!r}")
        if np.any(np.asarray(self.viscous, dtype=float) < 0.0) or np.any(
            np.asarray(self.coulomb, dtype=float) < 0.0
        ):
            raise InvalidInputError("friction coefficients must be ≥ 0")
        if not self.coulomb_speed > 0.0:
            raise InvalidInputError(f"coulomb_speed must be > 0, got {self.coulomb_speed}")

    def true_model(self, nominal: pin.Model) -> pin.Model:
        """A copy of ``nominal`` with every link's inertia scaled by ``mass_scale``."""
        model = pin.Model(nominal)
        scale = _per_joint(self.mass_scale, model.njoints - 1, "mass_scale")
        for j in range(1, model.njoints):
            inertia = model.inertias[j]
            model.inertias[j] = pin.Inertia(
                scale[j - 1] * inertia.mass, inertia.lever.copy(), scale[j - 1] * inertia.inertia
            )
        return model

    def friction_torque(self, qdot: np.ndarray) -> np.ndarray:
        """``τ_f = −(f_v q̇ + f_c tanh(q̇ / v_s))`` (N·m), acting on the joints."""
        qdot = np.asarray(qdot, dtype=float)
        n = qdot.shape[0]
        fv = _per_joint(self.viscous, n, "viscous")
        fc = _per_joint(self.coulomb, n, "coulomb")
        return -(fv * qdot + fc * np.tanh(qdot / self.coulomb_speed))


def mismatch_corners(
    n: int, mass_error: float, viscous: float | Sequence[float], coulomb: float | Sequence[float]
) -> list[ModelMismatch]:
    """The two uniform corners ``1 ± mass_error`` and an alternating pattern, with friction."""
    alternating = tuple(1.0 + mass_error * (-1.0) ** i for i in range(n))
    return [
        ModelMismatch(tuple([1.0 + mass_error] * n), _tuple(viscous), _tuple(coulomb)),
        ModelMismatch(tuple([1.0 - mass_error] * n), _tuple(viscous), _tuple(coulomb)),
        ModelMismatch(alternating, _tuple(viscous), _tuple(coulomb)),
    ]


def _tuple(x: float | Sequence[float]) -> float | tuple[float, ...]:
    if np.isscalar(x):
        return cast(float, x)
    return tuple(float(v) for v in cast(Sequence[float], x))
