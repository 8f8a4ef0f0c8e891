"""The energy tank of the EE port: the passivity monitor behind the EE admittance.

Its rationale (why one tank for the port, what drains and fills it) is in the class docstring;
:class:`~wbc.admittance.ee_admittance.EEAdmittance` applies the stability damping while it is
empty.
"""

from __future__ import annotations

import numpy as np


class EnergyTank:
    """The energy tank of the EE port (the passivity monitor), one for all axes.

    With ``ṗ`` the admittance velocity, ``v = J q̇`` the measured EE velocity, ``f`` the
    measured force and ``c`` the applied damping, the admittance obeys
    ``Δ(½ M ṗ²) = T f·ṗ − T ṗᵀ C ṗ`` while the environment receives ``−T f·v``; their sum
    ``G = T f·(ṗ − v)`` is energy created by the tracking (the delay and lag between command
    and motion). A passive arm creates none on balance: over a sustained bounce against a
    lossless surface ``Σ G = Σ T ṗᵀ C ṗ`` exactly. The tank,

        E ← min(E_max, E + β T ṗᵀ C ṗ − G),   0 < β < 1,

    therefore drains on such a limit cycle (by ``(1 − β)`` of the dissipation each cycle)
    while ordinary guidance (``G`` small against the dissipation) keeps it full. One tank for
    the port, not one per axis: passivity is about the port's total power, and a compliant
    servo moves energy between axes (a hand pulling along x drives y through the arm's
    coupled dynamics: per axis, y's tank emptied in gentle guidance while x's stayed full).
    """

    def __init__(self, size: int, capacity: float, refill: float, period: float) -> None:
        self.capacity, self.refill, self.period = capacity, refill, period
        self._size = size
        self.energy = self.capacity
        self.empty = False

    def reset(self) -> None:
        self.energy = self.capacity
        self.empty = False

    def snapshot(self) -> tuple[float, bool]:
        return self.energy, self.empty

    def restore(self, saved: tuple[float, bool]) -> None:
        self.energy, self.empty = saved

    def update(
        self, force: np.ndarray, command: np.ndarray, measured: np.ndarray, damping: np.ndarray
    ) -> bool:
        """One tick of the balance; returns whether the tank is (still) empty."""
        T = self.period
        created = T * float(force @ (command - measured))
        dissipated = T * float(command @ (damping * command))
        self.energy = min(self.capacity, self.energy + self.refill * dissipated - created)
        # Empty below 0; full again (released) at half the capacity: no chattering switch.
        if self.energy < 0.0:
            self.empty = True
        elif self.energy >= 0.5 * self.capacity:
            self.empty = False
        return self.empty

    def per_axis(self) -> np.ndarray:
        """The tank's energy, repeated per axis (``Command.tank_energy``)."""
        return np.full(self._size, self.energy)
