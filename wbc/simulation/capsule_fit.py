"""Capsules fitted to a robot's collision meshes, one per link (for arms that are not rods).

For link ``i`` (the body moved by joint ``i``) every vertex of its collision geometry (meshes,
and the corners of boxes) is taken in joint ``i``'s frame, and the capsule is

* **axis**: the principal direction of the vertices (largest-variance eigenvector, through
  their centroid);
* **radius** ``r``: the largest distance of a vertex from that axis;
* **ends** ``a, b``: the shortest segment on the axis whose capsule of radius ``r`` still holds
  every vertex — a vertex at axial position ``t`` and distance ``d`` needs
  ``a ≤ t + √(r² − d²)`` and ``b ≥ t − √(r² − d²)``.

So each capsule *encloses* its link's collision mesh (a contact the meshes would have, the
capsules have too), at the price of some extra volume around non-cylindrical parts (the
Panda's elbow and wrist housings). :func:`describe_fits` prints what was fitted.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wbc.errors import InvalidInputError
from wbc.robot import Robot


def _vertices(geometry_object: pin.GeometryObject) -> np.ndarray | None:
    """The object's vertices in its parent joint's frame, or ``None`` (spheres, cylinders…)."""
    geom = geometry_object.geometry
    if hasattr(geom, "vertices"):
        local = np.asarray(geom.vertices(), dtype=float) * np.asarray(
            geometry_object.meshScale, dtype=float
        )
    elif hasattr(geom, "halfSide"):
        h = np.asarray(geom.halfSide, dtype=float)
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    else:
        return None
    M = geometry_object.placement
    return local @ M.rotation.T + M.translation


def fit_capsule(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """``(a, b, r)``: the capsule around ``points`` (k × 3) on their principal axis."""
    points = np.asarray(points, dtype=float)
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    axis = vt[0]
    t = (points - centre) @ axis
    d = np.linalg.norm((points - centre) - np.outer(t, axis), axis=1)
    r = float(d.max())
    reach = np.sqrt(np.maximum(r * r - d * d, 0.0))
    lo, hi = float(np.min(t + reach)), float(np.max(t - reach))
    if lo > hi:  # a ball holds everything
        lo = hi = 0.5 * (lo + hi)
    return centre + lo * axis, centre + hi * axis, r


def fit_link_capsules(robot: Robot) -> tuple[tuple[np.ndarray, np.ndarray, float], ...]:
    """One fitted capsule per link (local to its joint frame); ``ValueError`` if a link has no
    mesh or box collision geometry to fit."""
    if robot.collision_model is None:
        raise InvalidInputError(f"robot {robot.name!r} has no collision model to fit capsules to")
    per_link: dict[int, list[np.ndarray]] = {}
    for obj in robot.collision_model.geometryObjects:
        verts = _vertices(obj)
        if verts is not None and obj.parentJoint > 0:
            per_link.setdefault(int(obj.parentJoint), []).append(verts)
    fits = []
    for j in range(1, robot.model.njoints):
        if j not in per_link:
            raise InvalidInputError(
                f"robot {robot.name!r}: link {j} has no mesh or box collision "
                "geometry to fit a capsule to"
            )
        fits.append(fit_capsule(np.vstack(per_link[j])))
    return tuple(fits)


def describe_fits(robot: Robot) -> str:
    """The fitted capsules as a markdown table (link, ends in the joint frame, radius, length)."""
    lines = [
        "| link | a (m, joint frame) | b (m, joint frame) | radius (cm) | length (cm) |",
        "|---|---|---|---|---|",
    ]
    for j, (a, b, r) in enumerate(fit_link_capsules(robot), start=1):
        lines.append(
            f"| {j} | {np.round(a, 3).tolist()} | {np.round(b, 3).tolist()} | "
            f"{100 * r:.1f} | {100 * np.linalg.norm(b - a):.1f} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    from wbc.robot_loading import load_robot

    print(describe_fits(load_robot("panda")))
