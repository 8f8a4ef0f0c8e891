"""Discrete admittance per axis (Eqs. 21–22) and its stiffness-capable counterpart.

The continuous law on one axis is ``m v̇ + c v + k (p − p_d) = f`` (Eq. 1 with the sign of
DESIGN §1). With the force held over one period ``T_s`` (zero-order hold):

* ``k = 0`` — exact ZOH: ``v(k+1) = A v(k) + b f(k)`` with ``A = exp(−T_s c/m)`` and
  ``b = (1 − A)/c`` (→ ``T_s/m`` as ``c → 0``). Stable (``0 < A ≤ 1``) for every positive
  ``m`` and ``c ≥ 0``.
* ``k = 0``, forward Euler — the paper's Eq. 21 with Eq. 22: ``A = 1 − T_s c/m``,
  ``b = T_s/m``. It diverges when ``T_s c/m > 2`` (e.g. ``m = 0.5``, ``c = 1500``, 1 ms);
  kept as an option for comparison with the paper.
* ``k ≥ 0`` — exact ZOH of the mass–spring–damper ``ẋ = [[0, 1], [−k/m, −c/m]] x + [0, 1/m] f``
  through the closed-form 2 × 2 matrix exponential. With ``s = −c/(2m)`` and
  ``d² = s² − k/m`` (real or imaginary ``d``)::

      e^{F T} = e^{sT} [cosh(dT) I + sinh(dT)/d (F − s I)]

  whose velocity row gives ``v(k+1) = a_x (p − p_d) + a_v v(k) + b f`` with
  ``a_x = −(k/m) e^{sT} S``, ``a_v = e^{sT} (C + s S)``, ``b = e^{sT} S / m``
  (``C = cosh(dT)``, ``S = sinh(dT)/d``, both entire in ``d²`` and evaluated without
  cancellation at critical damping ``d = 0``). For ``k = 0`` it reduces to the first case.
"""

from __future__ import annotations

import math

import numpy as np

#: Below this ``|d² T²|`` the series of ``cosh`` and ``sinh(x)/x`` are used (error < 1e-17).
_SERIES_LIMIT = 1e-3


def _as_axes(name: str, value: np.ndarray | float, positive: bool) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value}")
    if positive and np.any(arr <= 0.0):
        raise ValueError(f"{name} must be > 0, got {value}")
    if not positive and np.any(arr < 0.0):
        raise ValueError(f"{name} must be ≥ 0, got {value}")
    return arr


def zoh_coefficients(
    mass: np.ndarray | float, damping: np.ndarray | float, period: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH of ``m v̇ + c v = f``: ``(A, b)`` with ``v⁺ = A v + b f`` per axis.

    ``A = exp(−T_s c/m)``, ``b = (1 − A)/c = (T_s/m) · (1 − e^{−x})/x`` with ``x = T_s c/m``;
    the second form is evaluated with ``expm1`` so that ``c → 0`` gives ``T_s/m`` exactly.
    """
    m = _as_axes("mass", mass, positive=True)
    c = _as_axes("damping", damping, positive=False)
    if not period > 0.0:
        raise ValueError(f"period must be > 0, got {period}")
    x = period * c / m
    A = np.exp(-x)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(x > 0.0, -np.expm1(-x) / np.where(x > 0.0, x, 1.0), 1.0)
    return A, period / m * ratio


def euler_coefficients(
    mass: np.ndarray | float, damping: np.ndarray | float, period: float
) -> tuple[np.ndarray, np.ndarray]:
    """The paper's forward-Euler step (Eqs. 21–22): ``A = 1 − T_s c/m``, ``b = T_s/m``."""
    m = _as_axes("mass", mass, positive=True)
    c = _as_axes("damping", damping, positive=False)
    if not period > 0.0:
        raise ValueError(f"period must be > 0, got {period}")
    shape = np.broadcast(m, c).shape
    return 1.0 - period * c / m, np.broadcast_to(period / m, shape).copy()


def _cosh_sinhc(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``cosh(√z)`` and ``sinh(√z)/√z`` for real ``z`` (``cos``, ``sin`` when ``z < 0``)."""
    small = np.abs(z) < _SERIES_LIMIT
    root = np.sqrt(np.abs(z))
    safe = np.where(small, 1.0, root)
    pos = z > 0.0
    C = np.where(pos, np.cosh(root), np.cos(root))
    S = np.where(pos, np.sinh(root), np.sin(root)) / safe
    C_series = 1.0 + z / 2.0 + z * z / 24.0
    S_series = 1.0 + z / 6.0 + z * z / 120.0
    return np.where(small, C_series, C), np.where(small, S_series, S)


def spring_zoh_coefficients(
    mass: np.ndarray | float,
    damping: np.ndarray | float,
    stiffness: np.ndarray | float,
    period: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Velocity row of the exact ZOH of ``m v̇ + c v + k x = f``: ``(a_x, a_v, b)``.

    ``v(k+1) = a_x x(k) + a_v v(k) + b f(k)`` with ``x = p − p_d``. Exact for any
    ``m > 0``, ``c ≥ 0``, ``k ≥ 0`` (hence stable whenever the continuous axis is).
    """
    m = _as_axes("mass", mass, positive=True)
    c = _as_axes("damping", damping, positive=False)
    k = _as_axes("stiffness", stiffness, positive=False)
    if not period > 0.0:
        raise ValueError(f"period must be > 0, got {period}")
    s = -0.5 * c / m
    C, S = _cosh_sinhc((s * s - k / m) * period * period)
    S = S * period
    decay = np.exp(s * period)
    return -(k / m) * decay * S, decay * (C + s * S), decay * S / m


def spring_zoh_scalar(
    mass: float, damping: float, stiffness: float, period: float
) -> tuple[float, float, float]:
    """:func:`spring_zoh_coefficients` for one axis with ``math`` (no array overhead).

    The controller uses it when every axis shares one mass, so one set of coefficients
    serves all axes (the synchronised case of Eq. 16). Inputs are trusted (validated config).
    """
    s = -0.5 * damping / mass
    z = (s * s - stiffness / mass) * period * period
    if abs(z) < _SERIES_LIMIT:
        C = 1.0 + z / 2.0 + z * z / 24.0
        S = 1.0 + z / 6.0 + z * z / 120.0
    elif z > 0.0:
        root = math.sqrt(z)
        C, S = math.cosh(root), math.sinh(root) / root
    else:
        root = math.sqrt(-z)
        C, S = math.cos(root), math.sin(root) / root
    S *= period
    decay = math.exp(s * period)
    return -(stiffness / mass) * decay * S, decay * (C + s * S), decay * S / mass


def spring_euler_coefficients(
    mass: np.ndarray | float,
    damping: np.ndarray | float,
    stiffness: np.ndarray | float,
    period: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward Euler of ``m v̇ + c v + k x = f`` (Eq. 22 extended by the spring term)."""
    m = _as_axes("mass", mass, positive=True)
    c = _as_axes("damping", damping, positive=False)
    k = _as_axes("stiffness", stiffness, positive=False)
    shape = np.broadcast(m, c, k).shape
    return (
        np.broadcast_to(-period * k / m, shape).copy(),
        np.broadcast_to(1.0 - period * c / m, shape).copy(),
        np.broadcast_to(period / m, shape).copy(),
    )


def closed_loop_matrix(a_x: float, a_v: float, period: float) -> np.ndarray:
    """Map ``(x, v)(k) → (x, v)(k+1)`` of one axis driving a kinematic plant.

    The plant integrates the commanded velocity over the next period,
    ``x(k+1) = x(k) + T_s v(k+1)``, from the *measured* position (how the controller uses
    the stiffness: ``x = p − p_d`` is measured each tick). Its spectral radius < 1 is the
    stability condition for the stiffness cap ``K_max`` at ``T_s`` (tested).
    """
    return np.array([[1.0 + period * a_x, period * a_v], [a_x, a_v]])
