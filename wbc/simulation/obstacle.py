"""Obstacles the simulated arm can hit: a capsule, fixed or held by a spring-damper.

A *fixed* obstacle (``mass=None``) is a wall. A *held* one is a rigid capsule of ``mass``
(kg) translating under the contact forces and a hold spring-damper to its rest pose,

    m ü = −F n − k_hold u − b_hold u̇,

which is how the collision scenario models the subject's forearm: ISO/TS 15066's 2 kg
effective forearm mass behind the subject's own resistance to being pushed (the "remaining
force" after an unreacted impact, i.e. clamping). ``active_from``/``active_until`` switch an
obstacle in and out (a wall that is removed to release the arm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wbc.errors import InvalidInputError
from wbc.simulation.contact_model import HuntCrossley
from wbc.simulation.geometry import Capsule
from wbc.simulation.skin import SpringSkin
from wbc.simulation.soft_contact import SoftContact


@dataclass(frozen=True)
class Obstacle:
    """A capsule obstacle with a Hunt–Crossley surface.

    Args:
        name: label for logs and plots.
        capsule: rest pose (world, m).
        contact: the surface's contact law.
        mass: translating mass (kg), or ``None`` for a fixed obstacle.
        hold_stiffness: spring to the rest pose (N/m), held obstacles only.
        hold_damping: damper to the world (N·s/m), held obstacles only.
        active_from, active_until: time window (s) in which the obstacle exists.
        soft: the surface in the MuJoCo plant, which does not take a force law: MuJoCo's
            soft contact (``solref``/``solimp``), or a spring tissue
            (:class:`~wbc.simulation.skin.SpringSkin`); ``None``: MuJoCo's defaults.
    """

    name: str
    capsule: Capsule
    contact: HuntCrossley
    mass: float | None = None
    hold_stiffness: float = 0.0
    hold_damping: float = 0.0
    active_from: float = 0.0
    active_until: float = math.inf
    soft: SoftContact | SpringSkin | None = None

    def __post_init__(self) -> None:
        if self.mass is not None and (not np.isfinite(self.mass) or self.mass <= 0.0):
            raise InvalidInputError(f"obstacle {self.name!r}: mass must be > 0 or None")
        if self.hold_stiffness < 0.0 or self.hold_damping < 0.0:
            raise InvalidInputError(f"obstacle {self.name!r}: hold stiffness/damping must be ≥ 0")

    def active(self, t: float) -> bool:
        return self.active_from <= t < self.active_until

    def to_dict(self) -> dict[str, object]:
        """JSON-friendly description (the run log's ``meta`` — viewers draw this).

        ``p0``, ``p1``, ``radius``: the rest capsule, the keys ``wbc view`` reads.
        """
        return {
            "name": self.name,
            "p0": [float(x) for x in self.capsule.a],
            "p1": [float(x) for x in self.capsule.b],
            "radius": float(self.capsule.radius),
            "capsule": self.capsule.to_dict(),
            "stiffness": self.contact.stiffness,
            "exponent": self.contact.exponent,
            "alpha": self.contact.alpha,
            "mass": self.mass,
            "hold_stiffness": self.hold_stiffness,
            "hold_damping": self.hold_damping,
            "active_from": self.active_from,
            "active_until": None if math.isinf(self.active_until) else self.active_until,
            "mujoco": None if self.soft is None else self.soft.to_dict(),
        }


@dataclass
class ObstacleState:
    """Displacement ``u`` and velocity ``u̇`` of an obstacle from its rest pose (world)."""

    obstacle: Obstacle
    displacement: np.ndarray = field(default_factory=lambda: np.zeros(3))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def capsule(self, displacement: np.ndarray | None = None) -> Capsule:
        """The capsule displaced by ``displacement`` (default: the current one)."""
        d = self.displacement if displacement is None else displacement
        rest = self.obstacle.capsule
        return Capsule(rest.a + d, rest.b + d, rest.radius)

    def acceleration(
        self, displacement: np.ndarray, velocity: np.ndarray, force_on_obstacle: np.ndarray
    ) -> np.ndarray:
        """``ü`` at a (possibly intermediate) state under a contact force; 0 if fixed."""
        ob = self.obstacle
        if ob.mass is None:
            return np.zeros(3)
        hold = -ob.hold_stiffness * displacement - ob.hold_damping * velocity
        return (force_on_obstacle + hold) / ob.mass
