"""The stiffness an EE axis has shown in contact, held while nothing contradicts it.

The recursive least squares of :class:`~wbc.admittance.cooperative.HumanStiffnessEstimator`
averages every increment, and most increments say "soft": in free flight between two
bounces, and while a hand moves with the EE, the force does not change with the motion.
So the estimate reads a wall as soft on exactly the ticks where the wall's stiffness is
about to matter again: at the next impact. Per axis, with ``Δp`` and ``Δf`` the increments
of the EE position and force over one tick, a sample is **informative** when

    |Δf| ≥ f_res  and  Δf · Δp < 0        (the force pushes back against the motion),

and then it shows the stiffness ``r = −Δf/Δp`` (exact, ``= k``, on every tick in contact
with a linear spring). It is taken only if the sample before it was informative too: a
spring keeps pushing back tick after tick, while a single force step (a hand letting go of a
moving EE: ``Δf`` against the motion for one tick) looks like a huge stiffness once. The
first sample in contact is informative as soon as it finds ``f_res`` of force, so a wall
is seen from the second sample in contact. A sample **contradicts** the held value ``k_c``
when the motion was large enough for a spring that stiff to show (``k_c |Δp| ≥ 2 f_res``)
but the force rose less (``r < k_c``, e.g. nothing pushed back). :class:`ContactStiffness`
keeps, per axis::

    k_c ← max(r if taken else 0,  ρ k_c if contradicted else k_c),   ρ = exp(−T/τ)

clamped to ``[0, k_max]``. So the stiffness is held at rest (an arm resting on a wall, or
creeping into it by less than the resolution per tick) and through the short free flight of
a bounce (``ρ`` per tick: ≥ 80 % of it after 40 ms, which the 1.5 margin of ``C_s`` covers),
and released within about ``τ`` of free motion. The frontier assumes ``max(k̂_h, k_c)``:
the estimate, or the stiffness the axis has shown, whichever is stiffer
(docs/cooperative.md §3). Conservative: any force rising against the motion counts as a
spring (a hand pushing back while the arm still advances reads stiffer than the hand is);
that costs damping for about ``τ`` of motion, never stability. ``f_res`` is the force
resolution: increments below it are not trusted to say anything (sensor noise).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: Time constant (s) with which a held stiffness is released while the motion contradicts
#: it: guidance is free again within ~1 s of leaving a wall, and the free flight of a bounce
#: (~20–40 ms at 1e6 N/m) keeps ≥ 80 % of it.
RELEASE_TIME = 0.2


class ContactStiffness:
    """``k_c`` per axis: the stiffness the axis last showed in contact (module docstring)."""

    def __init__(self, size: int, resolution: np.ndarray, ceiling: np.ndarray, period: float):
        self._resolution = np.broadcast_to(np.asarray(resolution, dtype=float), (size,)).copy()
        self._ceiling = np.broadcast_to(np.asarray(ceiling, dtype=float), (size,)).copy()
        self._release = math.exp(-period / RELEASE_TIME)
        self.held = np.zeros(size)
        self._previous: tuple[np.ndarray, np.ndarray] | None = None
        self._informative = np.zeros(size, dtype=bool)

    def reset(self) -> None:
        self.held = np.zeros_like(self.held)
        self._previous = None
        self._informative = np.zeros_like(self._informative)

    def snapshot(self) -> tuple[Any, ...]:
        return self.held, self._previous, self._informative

    def restore(self, saved: tuple[Any, ...]) -> None:
        self.held, self._previous, self._informative = saved

    def update(self, position: np.ndarray, force: np.ndarray) -> np.ndarray:
        """One sample (the EE position integrated from the motion, the measured force)."""
        previous, self._previous = self._previous, (position.copy(), force.copy())
        if previous is None:
            return self.held
        dp = position - previous[0]
        df = force - previous[1]
        with np.errstate(divide="ignore", invalid="ignore"):
            shown = np.where(dp != 0.0, -df / dp, 0.0)
        held = self.held
        contradicted = (held * np.abs(dp) >= 2.0 * self._resolution) & (shown < held)
        if contradicted.any():
            held = np.where(contradicted, held * self._release, held)
        informative = (np.abs(df) >= self._resolution) & (df * dp < 0.0)
        taken = informative & self._informative  # two in a row: a spring, not a force step
        self._informative = informative
        if taken.any():
            held = np.maximum(held, np.where(taken, np.minimum(shown, self._ceiling), 0.0))
        self.held = held
        return held
