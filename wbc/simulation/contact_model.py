"""Compliant contact between a link capsule and an obstacle capsule (Hunt–Crossley).

The normal force for a penetration depth ``δ ≥ 0`` and its rate ``δ̇`` is

    F = max(k δⁿ + λ δⁿ δ̇, 0)

(Hunt & Crossley 1975; Marhefka & Orin 1999). ``n = 3/2`` is the Hertz exponent of two
curved bodies; ``λ = (3/2) α k`` ties the damping to the stiffness through ``α`` (s/m), which
sets the coefficient of restitution at impact speed ``v``: ``e ≈ 1 − α v``. The ``max`` keeps
the force compressive (no sticking) while the bodies separate fast.

Forearm values (used by the collision scenario):

* radius 4 cm (an adult forearm is 7–9 cm across);
* ``n = 1.5``, ``α = 0.4 s/m`` (``e ≈ 0.64`` at the paper's 0.89 m/s — soft tissue is lossy);
* ``k`` is the one free parameter of the forearm *fitted to the paper's 67.78 N*
  (:data:`wbc.scenarios.collision.FOREARM_STIFFNESS`, ``--forearm paper-fit``). The default
  forearm is predicted instead: ISO/TS 15066's 40 N/mm linear spring (``n = 1``, ``α = 0``)
  behind a 2 kg effective mass (:mod:`wbc.scenarios.forearm`, docs/collision.md).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from wbc.errors import InvalidInputError
from wbc.simulation.geometry import Capsule, closest_points_segments


@dataclass(frozen=True)
class HuntCrossley:
    """Hunt–Crossley normal contact law ``F = max(k δⁿ + λ δⁿ δ̇, 0)``.

    Args:
        stiffness: ``k`` (N/mⁿ), > 0.
        exponent: ``n`` (1 linear, 1.5 Hertz), > 0.
        alpha: ``α`` (s/m) ≥ 0; the damping is ``λ = 1.5 α k`` (N·s/mⁿ⁺¹).
    """

    stiffness: float
    exponent: float = 1.5
    alpha: float = 0.4

    def __post_init__(self) -> None:
        for name in ("stiffness", "exponent"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise InvalidInputError(f"Hunt–Crossley {name} must be finite and > 0, got {value}")
        if not np.isfinite(self.alpha) or self.alpha < 0.0:
            raise InvalidInputError(f"Hunt–Crossley alpha must be finite and ≥ 0, got {self.alpha}")

    @property
    def damping(self) -> float:
        """``λ = (3/2) α k`` (Marhefka & Orin)."""
        return 1.5 * self.alpha * self.stiffness

    def force(self, depth: float, depth_rate: float) -> float:
        """Normal force magnitude (N) for penetration ``depth`` (m) and rate (m/s)."""
        if depth <= 0.0:
            return 0.0
        power = depth**self.exponent
        return max(self.stiffness * power + self.damping * power * depth_rate, 0.0)


@dataclass(frozen=True)
class CapsuleContact:
    """Geometry of one link–obstacle overlap.

    Attributes:
        depth: penetration ``δ = r_link + r_obstacle − distance`` (m), > 0.
        normal: unit vector from the obstacle toward the link (the force on the link is
            ``+F · normal``).
        point: contact point on the link's surface (world, m).
    """

    depth: float
    normal: np.ndarray
    point: np.ndarray


def capsule_contact(link: Capsule, obstacle: Capsule) -> CapsuleContact | None:
    """The overlap of two capsules, or ``None`` when they do not touch."""
    c_link, c_obs, _, _ = closest_points_segments(link.a, link.b, obstacle.a, obstacle.b)
    gap = c_link - c_obs
    distance = float(np.linalg.norm(gap))
    depth = link.radius + obstacle.radius - distance
    if depth <= 0.0:
        return None
    if distance > 1e-12:
        normal = gap / distance
    else:  # axes intersect: push along the link's perpendicular in the world xy plane
        axis = link.b - link.a
        normal = np.array([-axis[1], axis[0], 0.0])
        norm = float(np.linalg.norm(normal))
        normal = normal / norm if norm > 1e-12 else np.array([1.0, 0.0, 0.0])
    return CapsuleContact(depth=depth, normal=normal, point=c_link - link.radius * normal)


def overlap_groups(
    hits: Mapping[int, CapsuleContact], parents: Sequence[int], radii: Sequence[float] | np.ndarray
) -> list[list[int]]:
    """The links of ``hits`` (1-based link → its overlap with one obstacle) grouped by touch.

    Consecutive capsules share the sphere at their joint, so one body pressed there overlaps
    both: a link and its parent (``parents[link]``) whose contact points lie within the sum
    of their radii (``radii[link − 1]``) are one touch. Each group is sorted, proximal first.
    """
    root = {link: link for link in hits}

    def find(link: int) -> int:
        while root[link] != link:
            link = root[link]
        return link

    for link, hit in hits.items():
        parent = parents[link]
        if parent in hits:
            reach = radii[link - 1] + radii[parent - 1]
            if np.linalg.norm(hit.point - hits[parent].point) <= reach:
                root[find(link)] = find(parent)
    groups: dict[int, list[int]] = {}
    for link in sorted(hits):
        groups.setdefault(find(link), []).append(link)
    return list(groups.values())
