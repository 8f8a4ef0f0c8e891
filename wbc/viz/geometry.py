"""Plain geometry for the viewer: arrow placements and colours.

Closest points between segments are :func:`wbc.simulation.geometry.closest_points_segments`
(the plant's own).

Three.js builds cylinders and cones along their local ``y`` axis, so every placement here
maps local ``y`` onto the direction being drawn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Pain threshold (N) the arrow colour is judged against: ~50 N is the usual reading of
#: Yamada et al., the value the paper's Fig. 6 compares its peaks with.
PAIN_THRESHOLD = 50.0

_GREEN = np.array([0.1, 0.75, 0.2])
_YELLOW = np.array([0.95, 0.8, 0.1])
_RED = np.array([0.9, 0.1, 0.1])


@dataclass(frozen=True)
class ArrowStyle:
    """How a force becomes an arrow: length ``metres_per_newton · ‖F‖`` plus a fixed head."""

    metres_per_newton: float = 0.008
    shaft_radius: float = 0.012
    head_length: float = 0.06
    head_radius: float = 0.03
    #: Forces below this (N) draw no arrow.
    min_force: float = 0.5
    #: Magnitude (N) at which the colour reaches full red.
    threshold: float = PAIN_THRESHOLD


#: A scale small enough to hide a mesh without a singular matrix in Three.js.
HIDDEN_SCALE = 1e-6


def force_color(magnitude: float, threshold: float = PAIN_THRESHOLD) -> np.ndarray:
    """RGB in ``[0, 1]``: green at 0 N, yellow at half the threshold, red at and above it."""
    s = float(np.clip(magnitude / threshold, 0.0, 1.0))
    if s <= 0.5:
        return _GREEN + (_YELLOW - _GREEN) * (2.0 * s)
    return _YELLOW + (_RED - _YELLOW) * (2.0 * s - 1.0)


def rotation_y_to(direction: np.ndarray) -> np.ndarray:
    """A rotation matrix whose second column is the unit vector along ``direction``."""
    d = np.asarray(direction, dtype=float)
    y = d / np.linalg.norm(d)
    # Any vector not parallel to y completes the frame; pick the world axis least aligned.
    helper = np.eye(3)[int(np.argmin(np.abs(y)))]
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    return np.column_stack([x, y, z])


def arrow_transforms(
    point: np.ndarray, force: np.ndarray, style: ArrowStyle
) -> tuple[np.ndarray, np.ndarray, float]:
    """Placements of the shaft (a unit cylinder) and the head (a cone) of a force arrow.

    The tail sits at ``point``; the arrow points along ``force``. The shaft is a unit-height
    cylinder scaled along its axis to ``ℓ = metres_per_newton · ‖F‖``; the head of fixed size
    sits on its end. Below ``min_force`` both are collapsed to :data:`HIDDEN_SCALE`.

    Returns:
        ``(shaft 4×4, head 4×4, ℓ)`` homogeneous transforms (the shaft's includes its scale).
    """
    magnitude = float(np.linalg.norm(force))
    shaft = np.eye(4)
    head = np.eye(4)
    if magnitude < style.min_force:
        shaft[:3, :3] *= HIDDEN_SCALE
        head[:3, :3] *= HIDDEN_SCALE
        shaft[:3, 3] = head[:3, 3] = point
        return shaft, head, 0.0
    R = rotation_y_to(force)
    length = style.metres_per_newton * magnitude
    axis = R[:, 1]
    shaft[:3, :3] = R @ np.diag([1.0, length, 1.0])
    shaft[:3, 3] = point + axis * (0.5 * length)
    head[:3, :3] = R
    head[:3, 3] = point + axis * (length + 0.5 * style.head_length)
    return shaft, head, length


def segment_transform(p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Placement of a unit-height cylinder stretched from ``p0`` to ``p1`` (scale on ``y``)."""
    T = np.eye(4)
    axis = np.asarray(p1, dtype=float) - np.asarray(p0, dtype=float)
    length = float(np.linalg.norm(axis))
    R = rotation_y_to(axis) if length > 0 else np.eye(3)
    T[:3, :3] = R @ np.diag([1.0, max(length, HIDDEN_SCALE), 1.0])
    T[:3, 3] = 0.5 * (np.asarray(p0) + np.asarray(p1))
    return T
