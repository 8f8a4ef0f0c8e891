"""Collision geometry of the simulated arm: every link is a capsule.

Link ``i`` (1-based, the body moved by joint ``i``) is the capsule of radius ``r_i`` around
the segment from the origin of joint ``i`` to the paper's equivalent point of that link
(Section 4.1.2): the origin of joint ``i + 1``, or the end-effector frame for the last link.
For the planar arm this is exactly the URDF's cylinder with rounded ends; for spatial arms
(the Panda) it is a coarse but honest stand-in for the meshes.

The closest-point routine between two segments is the one every capsule test reduces to
(Ericson, *Real-Time Collision Detection*, §5.1.9); it is exact, including the parallel
and degenerate (point) cases.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from wbc.errors import InvalidInputError
from wbc.robot import Robot

#: Default link radius (m): the planar arm's URDF cylinders are 4 cm in radius.
DEFAULT_LINK_RADIUS = 0.04


@dataclass(frozen=True)
class Capsule:
    """The set of points within ``radius`` of the segment ``[a, b]`` (world frame, m)."""

    a: np.ndarray
    b: np.ndarray
    radius: float

    def to_dict(self) -> dict[str, object]:
        """JSON-friendly description (for the run log's ``meta``)."""
        return {
            "a": [float(x) for x in self.a],
            "b": [float(x) for x in self.b],
            "radius": float(self.radius),
        }


def closest_points_segments(
    p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Closest points ``c1 ∈ [p1, q1]`` and ``c2 ∈ [p2, q2]`` and their parameters ``s, t``.

    Minimises ``‖p1 + s d1 − (p2 + t d2)‖`` over ``s, t ∈ [0, 1]`` with ``d1 = q1 − p1``,
    ``d2 = q2 − p2``; clamps ``s`` then re-solves ``t`` (Ericson §5.1.9).
    """
    d1 = q1 - p1
    d2 = q2 - p2
    r = p1 - p2
    a = float(d1 @ d1)
    e = float(d2 @ d2)
    f = float(d2 @ r)
    eps = 1e-15
    if a <= eps and e <= eps:
        return p1.copy(), p2.copy(), 0.0, 0.0
    if a <= eps:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = float(d1 @ r)
        if e <= eps:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = float(d1 @ d2)
            denom = a * e - b * b
            # Parallel segments: any s works, pick the start and let t follow.
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > eps else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    return p1 + s * d1, p2 + t * d2, s, t


def link_radii(robot: Robot, radius: float | tuple[float, ...] | None = None) -> np.ndarray:
    """Per-link capsule radii: the given value(s), else ``DEFAULT_LINK_RADIUS``."""
    if radius is None:
        return np.full(robot.nv, DEFAULT_LINK_RADIUS)
    radii = np.broadcast_to(np.asarray(radius, dtype=float), (robot.nv,)).copy()
    if np.any(~np.isfinite(radii)) or np.any(radii < 0.0):
        raise InvalidInputError(f"link radii must be finite and ≥ 0, got {radius!r}")
    return radii


class LinkGeometry:
    """The arm's capsules, resolved once per robot (which joint ends which link).

    Args:
        robot: the arm.
        radius: one radius for every link or one per link (m); default 4 cm.
        fitted: per link, a capsule ``(a, b, r)`` in its joint frame (e.g.
            :func:`wbc.simulation.capsule_fit.fit_link_capsules`) instead of the joint-to-joint
            segments; ``radius`` is then ignored.
    """

    def __init__(
        self,
        robot: Robot,
        radius: float | tuple[float, ...] | None = None,
        fitted: tuple[tuple[np.ndarray, np.ndarray, float], ...] | None = None,
    ) -> None:
        model = robot.model
        self.robot = robot
        self.fitted = fitted
        if fitted is not None:
            if len(fitted) != robot.nv:
                raise InvalidInputError(
                    f"need one fitted capsule per link ({robot.nv}), got {len(fitted)}"
                )
            self.radii = np.array([float(r) for _, _, r in fitted])
        else:
            self.radii = link_radii(robot, radius)
        self._ee_id = model.getFrameId(robot.ee_frame)
        ee_joint = model.frames[self._ee_id].parentJoint
        ee_support = set(model.supports[ee_joint])
        # end[i] > 0: the child joint ending link i+1; 0: the EE frame; -1: a point capsule.
        ends = []
        for i in range(1, model.njoints):
            kids = [j for j in range(1, model.njoints) if model.parents[j] == i]
            on_path = [j for j in kids if j in ee_support]
            if on_path or kids:
                ends.append((on_path or kids)[0])
            else:
                ends.append(0 if ee_joint == i else -1)
        self._ends = tuple(ends)

    def local_segments(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Segments ``(start, end)`` of links ``1 … n`` in their own joint frames (m).

        What :meth:`segments` places in the world, and what the MuJoCo model's capsules are.
        """
        if self.fitted is not None:
            return [(np.array(a, dtype=float), np.array(b, dtype=float)) for a, b, _ in self.fitted]
        model = self.robot.model
        out = []
        for end in self._ends:
            if end > 0:
                stop = model.jointPlacements[end].translation.copy()
            elif end == 0:
                stop = model.frames[self._ee_id].placement.translation.copy()
            else:
                stop = np.zeros(3)
            out.append((np.zeros(3), stop))
        return out

    def segments(self, data: pin.Data) -> list[tuple[np.ndarray, np.ndarray]]:
        """World segments ``(start, end)`` of links ``1 … n`` from already updated ``data``.

        ``data`` must hold joint and frame placements for the current configuration; the
        plant keeps its own ``Data`` so that the controller's is never touched.
        """
        if self.fitted is not None:
            return [
                (data.oMi[i].act(np.asarray(a, float)), data.oMi[i].act(np.asarray(b, float)))
                for i, (a, b, _) in enumerate(self.fitted, start=1)
            ]
        out = []
        for i, end in enumerate(self._ends, start=1):
            start = data.oMi[i].translation
            if end > 0:
                stop = data.oMi[end].translation
            elif end == 0:
                stop = data.oMf[self._ee_id].translation
            else:
                stop = start
            out.append((start.copy(), stop.copy()))
        return out

    def capsules(self, data: pin.Data) -> list[Capsule]:
        """Capsules of links ``1 … n`` at the configuration held in ``data``."""
        pairs = zip(self.segments(data), self.radii, strict=True)
        return [Capsule(a, b, float(r)) for (a, b), r in pairs]
