"""Per-axis arrays built once from a :class:`ControllerConfig` and a robot's axes.

Done at construction so that a control tick only reads cached arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.admittance.autonomous import AxisGroup
from wbc.admittance.ee_admittance import EEAdmittanceParameters
from wbc.controller.config import ControllerConfig, PerAxis
from wbc.errors import ConfigError
from wbc.joint_rules import held_joints, mimic_followers
from wbc.robot import Robot


def angular_mask(robot: Robot) -> np.ndarray:
    """True on the operational axes that are rotations (twist indices 3–5)."""
    return robot.axes >= 3


def per_axis(name: str, value: PerAxis, size: int, scale: np.ndarray | None = None) -> np.ndarray:
    """A scalar broadcast to ``size`` axes (times ``scale``), or a tuple of exactly ``size``."""
    if isinstance(value, tuple):
        if len(value) != size:
            raise ConfigError(f"{name} has {len(value)} entries, expected {size} (one per axis)")
        return np.array(value, dtype=float)
    out = np.full(size, float(value))
    return out if scale is None else out * scale


@dataclass(frozen=True)
class AxisParameters:
    """The EE admittance's per-axis constants (operational space, ``m`` axes)."""

    mass: np.ndarray
    angular_scale: np.ndarray  # 1 on linear axes, inertia/mass on angular ones
    nominal_damping: np.ndarray
    min_damping: np.ndarray
    max_damping: np.ndarray
    intention_gain: np.ndarray
    stiffness_min: np.ndarray
    stiffness_max: np.ndarray
    stiffness_initial: np.ndarray
    groups: tuple[AxisGroup, ...]
    contact_axes: tuple[int, ...]
    contact_mass: np.ndarray
    contact_damping: np.ndarray

    @classmethod
    def build(cls, robot: Robot, config: ControllerConfig) -> AxisParameters:
        m = robot.m
        angular = angular_mask(robot)
        if isinstance(config.mass, tuple):
            mass = per_axis("mass", config.mass, m)
            scale = np.ones(m)
        else:
            mass = np.where(angular, float(_scalar(config.inertia, "inertia")), float(config.mass))
            scale = mass / float(config.mass)
        coop = config.cooperative
        lin, ang = np.flatnonzero(~angular), np.flatnonzero(angular)
        groups = [AxisGroup(lin, config.v_max, config.cap_distance)] if lin.size else []
        if ang.size:
            groups.append(AxisGroup(ang, config.omega_max, config.angular_cap_distance))
        linear = (0, 1) if robot.kind == "planar" else (0, 1, 2)
        contact_axes = tuple(sorted(config.contact_axes)) or linear
        if not set(contact_axes) <= set(linear):
            raise ConfigError(
                f"contact_axes {config.contact_axes} must be among the linear axes {linear} "
                f"of {robot.name}"
            )
        k = len(contact_axes)
        low, high = (
            per_axis("min_damping", coop.min_damping, m, scale),
            per_axis("max_damping", coop.max_damping, m, scale),
        )
        if np.any(low > high):
            raise ConfigError("min_damping must be ≤ max_damping on every axis")
        return cls(
            mass=mass,
            angular_scale=scale,
            nominal_damping=per_axis("nominal_damping", coop.nominal_damping, m, scale),
            min_damping=low,
            max_damping=high,
            intention_gain=per_axis("intention_gain", coop.intention_gain, m, scale),
            stiffness_min=coop.human_stiffness_min * scale,
            stiffness_max=coop.human_stiffness_max * scale,
            stiffness_initial=coop.human_stiffness_initial * scale,
            groups=tuple(groups),
            contact_axes=contact_axes,
            contact_mass=per_axis("contact_mass", config.contact_mass, k),
            contact_damping=per_axis("contact_damping", config.contact_damping, k),
        )

    def contact_selection(self) -> tuple[slice | list[int], np.ndarray]:
        """``V`` (Eq. 25) as a row index into ``J*`` and as a read-only int array. The first
        ``k`` axes (x, y[, z]) are a slice, so that ``S = Vᵀ J*`` is a view."""
        k = len(self.contact_axes)
        axes = np.array(self.contact_axes)
        axes.flags.writeable = False
        index = slice(0, k) if self.contact_axes == tuple(range(k)) else list(self.contact_axes)
        return index, axes


def ee_parameters(params: AxisParameters, config: ControllerConfig) -> EEAdmittanceParameters:
    """The EE admittance stage's constants from the per-axis arrays and the config."""
    coop = config.cooperative
    return EEAdmittanceParameters(
        period=config.period,
        mass=params.mass,
        nominal_damping=params.nominal_damping,
        intention_gain=params.intention_gain,
        min_damping=params.min_damping,
        max_damping=params.max_damping,
        stiffness_min=params.stiffness_min,
        stiffness_max=params.stiffness_max,
        stiffness_initial=params.stiffness_initial,
        human_damping=coop.human_damping * params.angular_scale,
        groups=params.groups,
        zeta=config.zeta,
        euler=config.discretization == "euler",
        force_rate_time_constant=coop.force_rate_time_constant,
        stiffness_forgetting=coop.stiffness_forgetting,
        stability=coop.stability,
        stability_margin=coop.stability_margin,
        per_axis_switch=coop.per_axis_switch,
        robot_lag=coop.robot_lag,
        delay_samples=coop.delay_samples,
        stiffness_max_rise=coop.stiffness_max_rise,
        stiffness_force_resolution=None
        if coop.stiffness_force_resolution is None
        else coop.stiffness_force_resolution * params.angular_scale,
        tank_capacity=coop.tank_capacity,
        tank_refill=coop.tank_refill,
        tank_release_time=coop.tank_release_time,
        resume_gap=config.resume_gap,
        stiffness_confidence=coop.stiffness_confidence,
        stiffness_noise=coop.stiffness_noise * params.angular_scale,
        stiffness_bound_max=None
        if coop.stiffness_bound_max is None
        else np.minimum(coop.stiffness_bound_max * params.angular_scale, params.stiffness_max),
        tank_stiffness=None
        if coop.tank_stiffness is None
        else np.minimum(coop.tank_stiffness * params.angular_scale, params.stiffness_max),
    )


def _scalar(value: PerAxis, name: str) -> float:
    if isinstance(value, tuple):
        raise ConfigError(f"{name} must be a scalar when mass is a scalar")
    return float(value)


def joint_bounds(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Velocity and position bounds from the URDF, by the rules of :mod:`wbc.joint_rules`.

    Infinite limits bound nothing; held joints (velocity limit 0, equal position limits, a
    mimic follower) get the velocity bound ``[0, 0]``.
    """
    speed = robot.velocity_limit
    speed = np.where(np.isfinite(speed), speed, np.inf)
    held, _ = held_joints(robot.model, mimic_followers(robot.urdf_path))
    speed[held] = 0.0
    lower, upper = robot.position_lower, robot.position_upper
    finite = np.isfinite(lower) & np.isfinite(upper)
    return -speed, speed, np.where(finite, lower, -np.inf), np.where(finite, upper, np.inf)


def check_euler(config: ControllerConfig, params: AxisParameters) -> None:
    """``ValueError`` if ``discretization='euler'`` makes the contact admittance diverge:
    Eq. 22's explicit step is stable only for ``T·C_c/M_c < 2`` on every contact axis."""
    if config.discretization != "euler":
        return
    ratio = config.period * params.contact_damping / params.contact_mass
    if np.any(ratio >= 2.0):
        raise ConfigError(
            "discretization='euler' makes the contact admittance diverge: "
            f"T·contact_damping/contact_mass = {ratio.max():.3g} ≥ 2 (Eq. 22); use "
            "'zoh', a larger contact_mass or a smaller contact_damping"
        )
