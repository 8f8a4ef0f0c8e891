"""The person's forearm in the collision experiments: predicted by default, fitted on request.

Two named forearms (``wbc reproduce collision --forearm NAME``):

* ``"iso"`` (default, **predicted**: nothing is fitted to the paper's results): ISO/TS 15066
  Annex A's lower arm (Table A.3: effective mass 2 kg, effective spring constant 40 N/mm,
  :data:`wbc.safety.body_model.BODY_MODEL` ``"forearm_wrist"``), a linear undamped spring
  surface, ``F = k δ``, held by the person with no spring (:data:`HOLD_STIFFNESS` = 0) and
  a damper (:data:`HOLD_DAMPING`), as in :mod:`wbc.scenarios.iso15066`: ISO's transient
  model is two free masses, and the hold acts on a much longer time scale than the impact
  (docs/collision.md; the sensitivity plot sweeps the hold stiffness).
* ``"paper-fit"``: the forearm **fitted to the paper's 67.78 N** no-reaction peak: a
  Hunt–Crossley surface (``n = 1.5``, ``α = 0.4 s/m``) whose stiffness was found by
  bisection so that the no-reaction run peaks at 67.78 N, held almost free (20 N/m). At
  the peak it is about 30 times softer than ISO's 40 N/mm. Its numbers are labelled
  "fitted to the paper's 67.78 N" wherever they are printed.

In the MuJoCo plant, which takes no force law, the ISO spring is a MuJoCo joint spring:
the capsule rides on a light skin (:data:`SKIN_MASS`) on 40 N/mm slide springs behind a
contact as hard as MuJoCo allows (:class:`wbc.simulation.skin.SpringSkin`), so its force is
``K δ`` plus the skin's small damper and inertia whatever pushes it, at any effective mass
(as in :mod:`wbc.scenarios.iso15066`; docs/collision.md, "The MuJoCo tissue"). The fitted
one keeps its hand-fitted ``solref``/``solimp`` (docs/mujoco.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from wbc.errors import InvalidInputError
from wbc.safety.body_model import BODY_MODEL
from wbc.simulation import Capsule, HuntCrossley, Obstacle
from wbc.simulation.skin import SpringSkin
from wbc.simulation.soft_contact import SoftContact

#: ISO/TS 15066 Annex A region of the lower arm.
ISO_REGION = BODY_MODEL["forearm_wrist"]
#: The person's hold on the predicted forearm: no spring back into the arm's path (N/m), a
#: damper that stops the knocked forearm within about 0.25 s (N·s/m); docs/collision.md.
HOLD_STIFFNESS = 0.0
HOLD_DAMPING = 8.0
RADIUS = 0.04
#: The MuJoCo tissue's skin: its mass (kg) and damper (N·s/m; ISO's spring is undamped, the
#: damper only settles the light skin's own ringing once the arm has left), as in iso15066.
SKIN_MASS = 2e-3
SKIN_DAMPING = 2.0

#: The fitted forearm's surface: calibrated with
#: :func:`wbc.scenarios.collision.calibrate_stiffness` (no-reaction peak 67.78 N), N/m^1.5.
PAPER_FIT_STIFFNESS = 6.13e3
PAPER_FIT_EXPONENT = 1.5
PAPER_FIT_ALPHA = 0.4
PAPER_FIT_HOLD_STIFFNESS = 20.0
PAPER_FIT_HOLD_DAMPING = 8.0
#: Fitted by hand on the no-reaction run for the same 67.78 N (docs/mujoco.md).
PAPER_FIT_SOFT = SoftContact(solref=(0.0156, 1.0), solimp=(0.001, 0.95, 0.05, 0.5, 1.0))


@dataclass(frozen=True)
class Forearm:
    """A forearm: mass, surface law, the person's hold, and how it was obtained.

    Attributes:
        name: the CLI name (``iso``, ``paper-fit``).
        label: how printed rows name it.
        mass: translating effective mass (kg).
        surface: the Pinocchio plant's contact law.
        hold_stiffness, hold_damping: the person's hold to the rest pose (N/m, N·s/m).
        soft: MuJoCo's surface, or ``None`` to set a linear spring from the reduced mass at
            the impact (:meth:`mujoco_surface`).
        fitted: its surface was fitted to the paper's result (not predicted).
    """

    name: str
    label: str
    mass: float
    surface: HuntCrossley
    hold_stiffness: float
    hold_damping: float
    soft: SoftContact | None = None
    fitted: bool = False
    radius: float = RADIUS

    def varied(
        self, stiffness: float | None = None, hold_stiffness: float | None = None
    ) -> Forearm:
        """The same forearm with another surface stiffness and/or hold stiffness."""
        out = self
        if stiffness is not None:
            out = replace(out, surface=replace(out.surface, stiffness=stiffness))
        if hold_stiffness is not None:
            out = replace(out, hold_stiffness=hold_stiffness)
        return out

    def mujoco_surface(self, robot_mass: float = math.nan) -> SoftContact | SpringSkin:
        """MuJoCo's surface: the fixed one, or the linear spring as a sprung skin.

        The skin's springs are the surface's stiffness (N/m): nothing depends on the arm's
        effective mass, so ``robot_mass`` (kept for callers) is not used.
        """
        if self.soft is not None:
            return self.soft
        return SpringSkin(self.surface.stiffness, SKIN_DAMPING, SKIN_MASS)

    def obstacle(self, capsule: Capsule, robot_mass: float = math.nan) -> Obstacle:
        """The forearm at ``capsule``; ``robot_mass``: the arm's effective mass at impact."""
        return Obstacle(
            "forearm",
            capsule,
            self.surface,
            mass=self.mass,
            hold_stiffness=self.hold_stiffness,
            hold_damping=self.hold_damping,
            soft=self.mujoco_surface(robot_mass),
        )

    def describe(self) -> dict[str, object]:
        """JSON-ready description (summaries, logs)."""
        return {
            "name": self.name,
            "label": self.label,
            "mass": self.mass,
            "stiffness": self.surface.stiffness,
            "exponent": self.surface.exponent,
            "alpha": self.surface.alpha,
            "hold_stiffness": self.hold_stiffness,
            "hold_damping": self.hold_damping,
            "fitted": self.fitted,
        }


ISO = Forearm(
    "iso",
    "predicted (ISO/TS 15066: 2 kg, 40 N/mm)",
    ISO_REGION.human_mass,
    HuntCrossley(ISO_REGION.stiffness, exponent=1.0, alpha=0.0),
    HOLD_STIFFNESS,
    HOLD_DAMPING,
)
PAPER_FIT = Forearm(
    "paper-fit",
    "fitted to the paper's 67.78 N",
    ISO_REGION.human_mass,
    HuntCrossley(PAPER_FIT_STIFFNESS, PAPER_FIT_EXPONENT, PAPER_FIT_ALPHA),
    PAPER_FIT_HOLD_STIFFNESS,
    PAPER_FIT_HOLD_DAMPING,
    soft=PAPER_FIT_SOFT,
    fitted=True,
)
FOREARMS = {f.name: f for f in (ISO, PAPER_FIT)}
DEFAULT_FOREARM = ISO.name


def forearm_named(name: str | Forearm) -> Forearm:
    """The forearm called ``name`` (``ValueError`` listing the names otherwise)."""
    if isinstance(name, Forearm):
        return name
    if name not in FOREARMS:
        raise InvalidInputError(f"unknown forearm {name!r}: use one of {sorted(FOREARMS)}")
    return FOREARMS[name]
