"""MuJoCo's soft contact for an obstacle surface: ``solref`` and ``solimp``.

MuJoCo does not take a force law: a contact is a soft constraint whose reference acceleration
is ``a_ref = −b v − k r`` (``r`` the penetration, negative inside), blended with the
unconstrained acceleration by the impedance ``d ∈ (0, 1)`` (``solimp``). With the standard
``solref = (timeconst, dampratio)``,

    k = 1 / (d_max² · timeconst² · dampratio²),    b = 2 / (d_max · timeconst),

and the force along the normal is ``f ≈ d · m_eff · (k δ − b δ̇) + …``: its stiffness in N/m
scales with the *effective mass* ``m_eff`` of the contact (arm and obstacle along the normal),
which is why the stiffness a choice gives is measured in the run (force over penetration at the
peak, :attr:`wbc.simulation.MujocoPlant.peak_contact`) and reported in N/mm.

``solimp = (d0, d_width, width, midpoint, power)``: ``d`` grows from ``d0`` at the surface to
``d_width`` at a penetration of ``width`` metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbc.errors import InvalidInputError


@dataclass(frozen=True)
class SoftContact:
    """``solref``/``solimp`` of an obstacle's surface (MuJoCo's defaults unless given).

    Attributes:
        solref: ``(timeconst s, dampratio)``; both > 0.
        solimp: ``(d0, d_width, width m, midpoint, power)``.
    """

    solref: tuple[float, float] = (0.02, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)

    def __post_init__(self) -> None:
        ref = np.asarray(self.solref, dtype=float)
        imp = np.asarray(self.solimp, dtype=float)
        if ref.shape != (2,) or not np.all(np.isfinite(ref)) or np.any(ref <= 0.0):
            raise InvalidInputError(f"solref must be two positive numbers, got {self.solref!r}")
        if imp.shape != (5,) or not np.all(np.isfinite(imp)):
            raise InvalidInputError(f"solimp must be five finite numbers, got {self.solimp!r}")
        if not (0.0 < imp[0] < 1.0 and 0.0 < imp[1] < 1.0 and imp[2] >= 0.0):
            raise InvalidInputError(
                f"solimp needs 0 < d0, d_width < 1 and width ≥ 0, got {self.solimp!r}"
            )

    def stiffness_per_mass(self) -> float:
        """``d_width · k`` (1/s²): the force per penetration per kg of effective mass, deep in."""
        timeconst, dampratio = self.solref
        d_width = self.solimp[1]
        return d_width / (d_width**2 * timeconst**2 * dampratio**2)

    def to_dict(self) -> dict[str, list[float]]:
        return {
            "solref": [float(x) for x in self.solref],
            "solimp": [float(x) for x in self.solimp],
        }
