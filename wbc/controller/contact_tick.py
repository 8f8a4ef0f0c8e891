"""What the contact set gives one solve, and the stacking of its rows.

:class:`ContactTick` is the contact set's answer for one tick (:mod:`wbc.controller.contact_set`):
the equality rows of Eq. 40 (one :class:`~wbc.solvers.problem.ContactRows` per contact, and
stacked as ``S`` and ``ṗ_c``), the non-penetration and memory rows ``R q̇ ≥ l``, and the zone
rows the task governor reads. :class:`TickRows` gathers them contact by contact and stacks
them once (:meth:`TickRows.stack`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wbc.controller.command import ContactState
from wbc.controller.contact_zone import Zone
from wbc.solvers.problem import ContactRows


@dataclass(frozen=True)
class ContactTick:
    """What the contact set gives one solve.

    Attributes:
        states: the active contacts after this tick (for the ``Command``).
        contacts: their equality rows (one :class:`ContactRows` each).
        rows, rhs: the stacked ``S`` and ``ṗ_c`` (``(0, n)``/``(0,)`` without contact).
        normal_rows, normal_lower: non-penetration and memory rows ``R q̇ ≥ l`` (r × n, r).
        faults: sensor faults seen this tick (``"contact force on link 3"``).
        remembered: number of points in the contact memory.
        memory_rows, memory_lower: the memory's own rows, the last ones of ``normal_rows``
            (every method holds them, :func:`wbc.controller.contact_memory.govern_task`).
        zone_rows: the contact zones' rows, whose task part the governor keeps within
            ``memory_speed/√k`` (:mod:`wbc.controller.contact_zone`; not in the solve).
    """

    states: tuple[ContactState, ...]
    contacts: tuple[ContactRows, ...]
    rows: np.ndarray
    rhs: np.ndarray
    normal_rows: np.ndarray
    normal_lower: np.ndarray
    faults: tuple[str, ...]
    remembered: int
    memory_rows: np.ndarray
    memory_lower: np.ndarray
    zone_rows: np.ndarray

    @classmethod
    def empty(cls, n: int) -> ContactTick:
        """No contact, nothing remembered: the tick when the contact set is idle (``n``
        joints)."""
        none = np.zeros((0, n))
        return cls((), (), none, np.zeros(0), none, np.zeros(0), (), 0, none, np.zeros(0), none)


@dataclass
class TickRows:
    """The rows of this tick's contacts, gathered contact by contact."""

    states: list[ContactState] = field(default_factory=list)
    contacts: list[ContactRows] = field(default_factory=list)
    eq_rows: list[np.ndarray] = field(default_factory=list)
    normals: list[np.ndarray] = field(default_factory=list)
    lower: list[float] = field(default_factory=list)
    zones: list[Zone] = field(default_factory=list)

    def stack(
        self,
        no_rows: np.ndarray,
        no_rhs: np.ndarray,
        memory_rows: list[np.ndarray],
        memory_lower: list[float],
        z_rows: list[np.ndarray],
        faults: list[str],
        remembered: int,
    ) -> ContactTick:
        """The tick: contacts' rows, then the memory's (the last non-penetration rows).

        ``no_rows``/``no_rhs`` are the ``(0, n)``/``(0,)`` arrays used where there is no row.
        """
        contacts, eq_rows = self.contacts, self.eq_rows
        if contacts:
            rows = eq_rows[0] if len(eq_rows) == 1 else np.vstack(eq_rows)
            rhs = np.concatenate([c.v_contact for c in contacts])
        else:
            rows, rhs = no_rows, no_rhs
        normals = self.normals + memory_rows
        lower = self.lower + memory_lower
        normal_rows = np.array(normals) if normals else no_rows
        return ContactTick(
            tuple(self.states),
            tuple(contacts),
            rows,
            rhs,
            normal_rows,
            np.array(lower, dtype=float),
            tuple(faults),
            remembered,
            np.array(memory_rows) if memory_rows else no_rows,
            np.array(memory_lower, dtype=float),
            np.array(z_rows) if z_rows else no_rows,
        )
