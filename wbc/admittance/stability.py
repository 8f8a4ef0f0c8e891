"""Stability damping ``C_c`` at the frontier of the sampled cooperative loop (Section 2).

The exact formula of the authors' earlier paper (the paper's ref. [9]) is not available; this
is a documented reconstruction (docs/cooperative.md §4). The loop, per axis, is

* admittance at ``T_s`` (exact ZOH, :func:`~wbc.admittance.discrete.zoh_coefficients`):
  ``v_a(k+1) = A v_a(k) + b f(k)``;
* a velocity-controlled robot that applies the command ``delay`` samples late and follows it
  through a first-order lag ``τ`` (exactly discretised; ``τ = 0`` is a kinematic plant
  ``x(k+1) = x(k) + T_s u(k)``);
* the human arm as a spring–damper on the EE: ``f(k) = −k_h x(k) − b_h v_r(k)``.

Its state ``(x, v_r, v_a, u_1 … u_delay)`` evolves linearly, ``z(k+1) = Φ(c) z(k)``. The
stability damping is the damping at the frontier, ``C_c = inf {c : ρ(Φ(c')) < 1 ∀ c' ≥ c}``,
found by bisection (``ρ`` decreases through 1 once as ``c`` grows: more damping, less loop
gain). ``Φ`` depends on ``m, c, k_h, b_h`` only through ``c/m, k_h/m, b_h/m``, hence
``C_c(λm, λk_h, λb_h) = λ C_c(m, k_h, b_h)``.

With ``delay = 0`` and ``τ = 0`` the loop is symplectic-Euler-like and stable for every
``c ≥ 0`` as long as ``T_s² k_h/m < 4``; delay and lag are what make a stiff hand dangerous
(``C_c ≈ k_h (τ + delay · T_s)`` for small ``T_s``). :class:`StabilityDampingTable` caches the
frontier on a log grid of ``k_h`` so that one control tick only interpolates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wbc.errors import InvalidInputError


def loop_matrix(
    mass: float,
    damping: float,
    human_stiffness: float,
    period: float,
    robot_lag: float = 0.0,
    delay: int = 1,
    human_damping: float = 0.0,
) -> np.ndarray:
    """Closed-loop transition matrix ``Φ`` of one axis (state ``x, v_r, v_a, u_1…u_delay``)."""
    x = period * damping / mass
    A = math.exp(-x)
    b = period / mass * (-math.expm1(-x) / x if x > 0.0 else 1.0)
    if robot_lag > 0.0:
        a_lag = math.exp(-period / robot_lag)
        g_v = robot_lag * (1.0 - a_lag)  # position gained from the current robot velocity
        g_u = period - g_v  # ... and from the command applied during the period
    else:
        a_lag, g_v, g_u = 0.0, 0.0, period
    n = 3 + delay
    Phi = np.zeros((n, n))
    # Columns: response to unit x, v_r, v_a, then the queued commands (oldest first).
    f_row = np.zeros(n)
    f_row[0] = -human_stiffness
    f_row[1] = -human_damping
    va_next = b * f_row
    va_next[2] += A
    if delay == 0:
        u = va_next
    else:
        u = np.zeros(n)
        u[3] = 1.0
        Phi[3 : n - 1, 4:n] = np.eye(delay - 1)
        Phi[n - 1] = va_next
    Phi[0] = g_u * u
    Phi[0, 0] += 1.0
    Phi[0, 1] += g_v
    Phi[1] = (1.0 - a_lag) * u
    Phi[1, 1] += a_lag
    Phi[2] = va_next
    return Phi


def spectral_radius(matrix: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))


def critical_damping(
    mass: float,
    human_stiffness: float,
    period: float,
    robot_lag: float = 0.0,
    delay: int = 1,
    human_damping: float = 0.0,
    rtol: float = 1e-6,
) -> float:
    """``C_c`` (N·s/m): smallest damping that keeps the sampled loop strictly stable.

    Returns 0 when the loop is (marginally) stable even without damping. Raises
    ``ValueError`` when no damping up to ``1e9 · m/T_s`` stabilises it (a spring too stiff
    for the period).
    """
    if mass <= 0.0 or period <= 0.0 or human_stiffness < 0.0 or delay < 0:
        raise InvalidInputError("critical_damping needs mass > 0, period > 0, k_h ≥ 0, delay ≥ 0")

    def stable(c: float) -> bool:
        Phi = loop_matrix(mass, c, human_stiffness, period, robot_lag, delay, human_damping)
        return spectral_radius(Phi) < 1.0 - 1e-12

    undamped = loop_matrix(mass, 0.0, human_stiffness, period, robot_lag, delay, human_damping)
    if spectral_radius(undamped) <= 1.0 + 1e-9:  # (marginally) stable without damping
        return 0.0
    hi = max(human_stiffness * (robot_lag + (delay + 1) * period), mass / period * 1e-6)
    limit = 1e9 * mass / period
    while not stable(hi):
        hi *= 2.0
        if hi > limit:
            raise InvalidInputError(
                f"no damping stabilises the loop (m={mass}, k_h={human_stiffness}, T_s={period})"
            )
    lo = 0.0
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if stable(mid):
            hi = mid
        else:
            lo = mid
    return hi


@dataclass(frozen=True)
class StabilityDampingTable:
    """``C_c(k_h)`` for a unit mass on a log grid, interpolated (log–log) per tick.

    ``C_c(m, k_h) = m · C_c(1, k_h/m)`` (the scaling above), so one table serves every axis.
    Built once by :meth:`build`; :meth:`__call__` is a pair of ``np.interp`` calls.
    """

    log_stiffness: np.ndarray  # log(k_h/m) grid
    log_damping: np.ndarray  # log(C_c/m) on the grid (floored at a tiny positive value)

    @classmethod
    def build(
        cls,
        stiffness_per_mass_range: tuple[float, float],
        period: float,
        robot_lag: float = 0.0,
        delay: int = 1,
        human_damping_per_mass: float = 0.0,
        points: int = 64,
    ) -> StabilityDampingTable:
        lo, hi = stiffness_per_mass_range
        if not 0.0 < lo < hi:
            raise InvalidInputError(f"stiffness range must satisfy 0 < low < high, got {lo}, {hi}")
        grid = np.geomspace(lo, hi, points)
        values = np.array(
            [
                critical_damping(1.0, k, period, robot_lag, delay, human_damping_per_mass)
                for k in grid
            ]
        )
        return cls(np.log(grid), np.log(np.maximum(values, 1e-300)))

    def __call__(self, mass: np.ndarray, human_stiffness: np.ndarray) -> np.ndarray:
        """``C_c`` per axis for masses ``m`` and estimates ``k_h`` (``k_h/m`` clamped to the grid;
        the controller builds the grid over its whole ``k_h`` clamp range)."""
        ratio = np.log(human_stiffness / mass)
        return mass * np.exp(np.interp(ratio, self.log_stiffness, self.log_damping))
