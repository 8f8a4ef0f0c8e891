"""Per-axis arrays built once from a :class:`ControllerConfig` and a robot's axes.

Done at construction so that a control tick only reads cached arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.admittance.autonomous import AxisGroup
from wbc.controller.config import ControllerConfig, PerAxis
from wbc.robot import Robot


def angular_mask(robot: Robot) -> np.ndarray:
    """True on the operational axes that are rotations (twist indices 3–5)."""
    return robot.axes >= 3


def per_axis(name: str, value: PerAxis, size: int, scale: np.ndarray | None = None) -> np.ndarray:
    """A scalar broadcast to ``size`` axes (times ``scale``), or a tuple of exactly ``size``."""
    if isinstance(value, tuple):
        if len(value) != size:
            raise ValueError(f"{name} has {len(value)} entries, expected {size} (one per axis)")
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
        contact_axes = (0, 1) if robot.kind == "planar" else (0, 1, 2)
        k = len(contact_axes)
        low, high = per_axis("min_damping", coop.min_damping, m, scale), per_axis(
            "max_damping", coop.max_damping, m, scale
        )
        if np.any(low > high):
            raise ValueError("min_damping must be ≤ max_damping on every axis")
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


def _scalar(value: PerAxis, name: str) -> float:
    if isinstance(value, tuple):
        raise ValueError(f"{name} must be a scalar when mass is a scalar")
    return float(value)


def joint_bounds(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """URDF velocity limits (non-positive = none) and position limits (non-finite = none)."""
    speed = robot.velocity_limit
    speed = np.where(speed > 0.0, speed, np.inf)
    lower, upper = robot.position_lower, robot.position_upper
    finite = np.isfinite(lower) & np.isfinite(upper) & (lower < upper)
    return -speed, speed, np.where(finite, lower, -np.inf), np.where(finite, upper, np.inf)
