"""A spring tissue for the MuJoCo plant: a light skin on joint springs, touched by a hard contact.

MuJoCo's contact is a soft *constraint*, not a force law: for one frictionless contact its
force is ``f = d μ (a_ref − a_unc)`` (``μ`` the effective mass along the normal, ``d`` the
impedance, ``a_ref = −b v − k r`` the reference acceleration, ``a_unc`` the contact point's
unconstrained acceleration). A 40 N/mm tissue made of that constraint has two defects a
physical spring does not: its stiffness in N/m is ``d μ k``, so it depends on the mass behind
the contact (``solref`` was set from a planned ``μ``), and its force carries ``d μ a_unc``,
so it answers whatever pushes the contact point — the arm's servo — within the sub-step
(docs/collision.md, "The MuJoCo tissue"). ``solref``'s direct mode
(negative values) sets ``k`` and ``b`` as accelerations too, so it keeps both.

:class:`SpringSkin` builds the tissue out of MuJoCo *joint* springs instead: the obstacle's
capsule sits on a light skin body (:attr:`SpringSkin.mass`) on three slide joints whose
``stiffness``/``damping`` are the tissue's (N/m, N·s/m, the same along every direction, so
the spring acts along whatever the contact normal is), and the arm touches the skin through
a hard contact (:data:`HARD_CONTACT`: a 0.2 ms time constant, impedance 0.99). The force on
the arm is then

    F = K δ + c δ̇ + m_s a_s,

``δ`` the skin's compression (its displacement from the forearm's body), ``a_s`` its
acceleration: a spring whatever pushes it, plus the skin's own inertia. The hard contact's
remaining compliance is a share ``(1 − d)/d · K/(m_s k_ref)`` of ``δ`` (0.8 % here): MuJoCo
still sees the constraint, but the tissue is the spring. A push that changes the
arm's unconstrained acceleration by ``Δa`` changes the force by ``m_s μ/(m_s + μ) Δa``
instead of ``d μ Δa``: the skin mass, not the arm's, is what the servo's push meets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from wbc.errors import InvalidInputError
from wbc.simulation.soft_contact import SoftContact

#: The arm–skin contact: critically damped with a 0.2 ms time constant (two of the plant's
#: default 0.1 ms steps, the shortest MuJoCo's ``refsafe`` keeps) and impedance 0.99. Its
#: stiffness in series with the skin's spring is ``d/(1 − d) · m_s / (d τ)²`` ≈ 5e6 N/m
#: (the skin's mass is what it sees), 0.8 % of a 40 N/mm tissue's compliance. Harder
#: (impedance 0.9999, MuJoCo's ceiling) it lets the penetration reach zero, the contact drops
#: out for a sub-step, the skin springs 0.4-0.7 mm into the arm and the force spikes to 1.8×
#: (docs/collision.md, "The MuJoCo tissue").
HARD_CONTACT = SoftContact(solref=(2e-4, 1.0), solimp=(0.99, 0.99, 0.001, 0.5, 2.0))
#: The skin's mass (kg): light against the 2 kg forearm and the arm, so its inertia is a small
#: share of the force (docs/collision.md, "The MuJoCo tissue").
SKIN_MASS = 2e-3


@dataclass(frozen=True)
class SpringSkin:
    """A linear spring tissue (N/m) with a damper (N·s/m) on a skin of ``mass`` kg.

    Attributes:
        stiffness: the tissue's spring ``K`` (N/m), the same in every direction.
        damping: its damper ``c`` (N·s/m); ``δ̇`` is the skin's velocity on the forearm.
        mass: the skin body's mass (kg), taken out of the obstacle's own mass.
        contact: the arm–skin contact (:data:`HARD_CONTACT`).
    """

    stiffness: float
    damping: float = 0.0
    mass: float = SKIN_MASS
    contact: SoftContact = HARD_CONTACT

    def __post_init__(self) -> None:
        for name in ("stiffness", "mass"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise InvalidInputError(f"skin {name} must be > 0, got {value}")
        if not (math.isfinite(self.damping) and self.damping >= 0.0):
            raise InvalidInputError(f"skin damping must be ≥ 0, got {self.damping}")

    @property
    def solref(self) -> tuple[float, float]:
        """The arm–skin contact's ``solref`` (what summaries print)."""
        return self.contact.solref

    @property
    def solimp(self) -> tuple[float, float, float, float, float]:
        """The arm–skin contact's ``solimp``."""
        return self.contact.solimp

    def to_dict(self) -> dict[str, object]:
        return {
            "skin_stiffness": self.stiffness,
            "skin_damping": self.damping,
            "skin_mass": self.mass,
            **self.contact.to_dict(),
        }
