"""Discrete admittance per axis (Eqs. 21–22) and its stiffness-capable counterpart.

The continuous law on one axis is ``m v̇ + c v + k (p − p_d) = f`` (Eq. 1 with the sign of
docs/conventions.md §2). With the force held over one period ``T_s`` (zero-order hold):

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

from wbc.errors import InvalidInputError

#: Below this ``|d² T²|`` the series of ``cosh`` and ``sinh(x)/x`` are used (error < 1e-17).
_SERIES_LIMIT = 1e-3


def _as_axes(name: str, value: np.ndarray | float, positive: bool) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} must be finite, got {value}")
    if positive and np.any(arr <= 0.0):
        raise InvalidInputError(f"{name} must be > 0, got {value}")
    if not positive and np.any(arr < 0.0):
        raise InvalidInputError(f"{name} must be ≥ 0, got {value}")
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
        raise InvalidInputError(f"period must be > 0, got {period}")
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
        raise InvalidInputError(f"period must be > 0, got {period}")
    shape = np.broadcast(m, c).shape
    return 1.0 - period * c / m, np.broadcast_to(period / m, shape).copy()


def _decayed_cosh_sinhc(
    s: np.ndarray, d2: np.ndarray, period: float
) -> tuple[np.ndarray, np.ndarray]:
    """``e^{sT} cosh(dT)`` and ``e^{sT} sinh(dT)/d`` for real ``d² `` of any sign, ``s ≤ 0``.

    Underdamped (``d² < 0``): ``cos``/``sin``. Overdamped: through the two real poles
    ``λ₁ = −(k/m)/(|s| + d)`` (no cancellation) and ``λ₂ = s − d``, so a large ``T_s c/m``
    never forms ``∞ · 0``. Near ``d = 0`` (critical damping): the series in ``d² T²``.
    """
    z = d2 * period * period
    small = np.abs(z) < _SERIES_LIMIT
    root = np.sqrt(np.abs(d2))
    safe = np.where(small | (root == 0.0), 1.0, root)
    decay = np.exp(s * period)
    with np.errstate(over="ignore", invalid="ignore"):
        lam1 = (s * s - d2) / (s - root)  # = s + d, written without cancellation
        e1, e2 = np.exp(lam1 * period), np.exp((s - root) * period)
        C_over, S_over = 0.5 * (e1 + e2), 0.5 * (e1 - e2) / safe
    C_under = decay * np.cos(root * period)
    S_under = decay * np.sin(root * period) / safe
    C_series = decay * (1.0 + z / 2.0 + z * z / 24.0)
    S_series = decay * period * (1.0 + z / 6.0 + z * z / 120.0)
    over = z > 0.0
    C = np.where(small, C_series, np.where(over, C_over, C_under))
    S = np.where(small, S_series, np.where(over, S_over, S_under))
    return C, S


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
        raise InvalidInputError(f"period must be > 0, got {period}")
    s = -0.5 * c / m
    C, S = _decayed_cosh_sinhc(s, s * s - k / m, period)  # both already times e^{sT}
    return -(k / m) * S, C + s * S, S / m


def spring_zoh_scalar(
    mass: float, damping: float, stiffness: float, period: float
) -> tuple[float, float, float]:
    """:func:`spring_zoh_coefficients` for one axis with ``math`` (no array overhead).

    The fast twin of that reference, kept beside it: the tick's EE step (:func:`spring_step`)
    runs on Python floats, cheaper than arrays for ``m ≤ 6`` axes (the ``spring_step`` row of
    benchmarks/README.md). The property test
    ``tests/unit/admittance/test_admittance_discrete.py::test_spring_zoh_matches_matrix_exponential``
    holds both to the matrix exponential and to each other (1e-9). Inputs are trusted.
    """
    s = -0.5 * damping / mass
    d2 = s * s - stiffness / mass
    z = d2 * period * period
    if abs(z) < _SERIES_LIMIT:
        decay = math.exp(s * period)
        C = decay * (1.0 + z / 2.0 + z * z / 24.0)
        S = decay * period * (1.0 + z / 6.0 + z * z / 120.0)
    elif z > 0.0:  # overdamped: the two real poles, no ∞ · 0 for large T_s c/m
        d = math.sqrt(d2)
        e1 = math.exp((stiffness / mass) / (s - d) * period)  # λ₁ = s + d = −(k/m)/(d − s)
        e2 = math.exp((s - d) * period)
        C, S = 0.5 * (e1 + e2), 0.5 * (e1 - e2) / d
    else:
        w = math.sqrt(-d2)
        decay = math.exp(s * period)
        C, S = decay * math.cos(w * period), decay * math.sin(w * period) / w
    return -(stiffness / mass) * S, C + s * S, S / mass


def spring_step(
    mass: list[float],
    damping: list[float],
    stiffness: list[float],
    period: float,
    error: list[float],
    velocity: list[float],
    force: list[float],
    euler: bool = False,
) -> list[float]:
    """``v(k+1)`` of every axis from Python floats (``m ≤ 6`` axes: cheaper than arrays).

    Exact ZOH (:func:`spring_zoh_scalar`) or, with ``euler``, the forward-Euler step
    ``v + T_s/m (f − c v − k x)`` (Eq. 22 extended by the spring). Inputs are trusted.
    """
    out = []
    # Axes with the same (m, c, k) share their coefficients: with Eq. 16's equal stiffness
    # per group that is one exponential per group (linear, angular), not one per axis.
    seen: dict[tuple[float, float, float], tuple[float, float, float]] = {}
    for m, c, k, x, v, f in zip(mass, damping, stiffness, error, velocity, force, strict=True):
        if euler:
            out.append(v + period / m * (f - c * v - k * x))
            continue
        key = (m, c, k)
        coefficients = seen.get(key)
        if coefficients is None:
            coefficients = seen[key] = spring_zoh_scalar(m, c, k, period)
        a_x, a_v, b = coefficients
        out.append(a_x * x + a_v * v + b * f)
    return out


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
