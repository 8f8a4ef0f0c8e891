"""What the EE admittance stage takes and gives: its per-axis constants, one tick's terms.

:class:`EEAdmittanceParameters` holds the constants of
:class:`~wbc.admittance.ee_admittance.EEAdmittance` (built from the controller's
configuration by :func:`wbc.controller.parameters.ee_parameters`, the one source of every
default); :class:`EEAdmittanceOutput` is one tick: the task velocity and every term of
Eq. 45.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.admittance.autonomous import AxisGroup


@dataclass(frozen=True)
class EEAdmittanceParameters:
    """Per-axis constants of the EE admittance (``m`` axes, arrays of shape ``(m,)``).

    No field has a default: the one source of every default is
    :class:`wbc.controller.config.ControllerConfig` (and its ``cooperative`` part), from which
    :func:`wbc.controller.parameters.ee_parameters` builds this.
    """

    period: float
    mass: np.ndarray
    nominal_damping: np.ndarray
    intention_gain: np.ndarray
    min_damping: np.ndarray
    max_damping: np.ndarray
    stiffness_min: np.ndarray  # k_h clamp
    stiffness_max: np.ndarray
    stiffness_initial: np.ndarray
    human_damping: np.ndarray  # b_h assumed at the frontier
    groups: tuple[AxisGroup, ...]
    zeta: float
    euler: bool
    force_rate_time_constant: float
    stiffness_forgetting: float
    stability: bool
    stability_margin: float
    per_axis_switch: bool
    robot_lag: float
    delay_samples: int
    stiffness_max_rise: float | None  # k_h may grow by this factor per tick at most
    stiffness_force_resolution: np.ndarray | None  # N; None: no held contact stiffness
    tank_capacity: float | None  # J, the port's tank; None switches the tank off
    tank_refill: float
    tank_stiffness: np.ndarray | None  # the tank may raise k_h up to this (None: the clamp top)
    tank_release_time: float  # s, a raised k_h relaxes with this once the tank is full
    stiffness_confidence: float | None  # β of the k_h upper confidence bound (None: k̂)
    stiffness_noise: np.ndarray  # N, σ_f of a force increment, for that bound
    stiffness_bound_max: np.ndarray | None  # that bound's ceiling (None: stiffness_max)
    resume_gap: float | None  # autonomous: ṗ may lead J q̇ by this much at most (None: off)


@dataclass(frozen=True)
class EEAdmittanceOutput:
    """One tick of the stage: the task velocity ``ṗ_o`` and every term of Eq. 45."""

    velocity: np.ndarray
    delta: int | np.ndarray
    damping: np.ndarray
    intention_damping: np.ndarray
    reference_damping: np.ndarray
    critical_damping: np.ndarray
    stability_damping: np.ndarray
    stiffness: np.ndarray
    human_stiffness: np.ndarray
    tank_energy: np.ndarray | None = None  # the port's tank (J), repeated per axis; None: no tank
    frontier_stiffness: np.ndarray | None = None  # k_h behind C_c: the estimate, or the tank's
