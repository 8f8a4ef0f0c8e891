"""The one steady contact of the one-call tick: which contact ticks it runs, and its state.

The compiled tick (:mod:`wbc.controller.compiled_tick`) runs a contact tick when the contact
set's whole update reduces to one contact's Eq. 21 step and its rows
(:meth:`wbc.controller.contact_set.ContactSet.update` with these inputs):

* one report, with a point, on the link of the one active contact, which has a point, no
  other member and no joined transient, and an empty contact memory. The touch then
  continues that contact (:func:`~wbc.controller.contact_matching.match_touches`: same
  link), without merging, onset or joining;
* the config holds the rows (``enforce_rows``), does not clip onsets, reacts to contacts, and
  has safety priority.

:func:`steady_contact` checks that before the tick; the core declines the rest of a contact
tick itself, before it acts (a sensor fault, a quiet or released contact, the null-space path,
or a closed form that misses the bounds or the row: the priority levels). :func:`contact_vector`
and :func:`restore_contact` move the contact's state (``ActiveContact`` and its
``ContactAdmittance``) into the core's state vector and back; :func:`contact_state` is the
``ContactState`` of the ``Command``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wbc.controller.command import ContactState
from wbc.controller.contact import Contact

#: The contact block of ``_wbc_core.Tick``'s state vector has ``10 + 4k`` entries.
CONTACT_FIXED = 10


def contacts_supported(config: Any) -> bool:
    """The config's contact options are those the core runs (module docstring)."""
    safety = config.contact_safety
    return (
        not safety.clip_onset
        and safety.enforce_rows
        and config.react_to_contacts
        and config.priority == "safety"
    )


def steady_contact(controller: Any, contacts: object) -> Any:
    """``(contact, active)`` where the one-call tick can run this contact tick, else the
    reason it cannot (a string)."""
    if type(contacts) not in (list, tuple) or len(contacts) != 1:  # type: ignore[arg-type]
        return "contacts"
    contact = contacts[0]  # type: ignore[index]
    if type(contact) is not Contact or contact.point is None:
        return "contacts"
    if not controller._tick_contacts:
        return "contacts"
    link = controller._link_index.get(contact.link)
    contact_set = controller._contact_set
    active = contact_set._active
    if link is None or len(active) != 1 or len(contact_set._memory):
        return "contacts"
    a = active[0]
    if a.link != link or a.links != (link,) or a.local_point is None or a.reported or a.joined:
        return "contacts"
    return contact, a


def contact_vector(controller: Any, k: int) -> np.ndarray:
    """The contact block of the core's state: the steady active contact, or none."""
    active = controller._contact_set._active
    out = np.zeros(CONTACT_FIXED + 4 * k)
    if len(active) != 1 or active[0].local_point is None or active[0].reported:
        return out
    a = active[0]
    if a.links != (a.link,) or a.joined:
        return out
    adm = a.admittance
    out[:5] = (1.0, a.link, *a.local_point)
    out[5 : 5 + 4 * k] = np.concatenate([a.normal, adm.velocity, adm._A, adm._b])
    out[5 + 4 * k :] = (
        adm.quiet_time,
        adm.ticks,
        adm.force_threshold,
        adm.hold_time,
        adm.release_speed,
    )
    return out


def restore_contact(controller: Any, block: np.ndarray, k: int) -> None:
    """Write the core's contact block back into the active contact (if it holds one)."""
    if not block[0]:
        return
    a = controller._contact_set._active[0]
    a.link = int(block[1])
    a.links = (a.link,)
    a.local_point = block[2:5].copy()
    a.reported = ()
    a.joined = {}
    a.normal = block[5 : 5 + k].copy()
    a.admittance.velocity[:] = block[5 + k : 5 + 2 * k]
    a.admittance.quiet_time = float(block[5 + 4 * k])
    a.admittance.ticks = int(block[6 + 4 * k])


def contact_state(
    tail: np.ndarray, k: int, link: int, axes: tuple[int, ...]
) -> tuple[ContactState, float, float]:
    """The ``ContactState`` from the output's contact tail, the contact residual and the
    normal violation."""
    ticks, residual, violation = tail[:3].tolist()
    point, f_c = tail[3:6], tail[6 : 6 + k]
    velocity, normal = tail[6 + k : 6 + 2 * k], tail[6 + 2 * k : 6 + 3 * k]
    state: Any = object.__new__(ContactState)  # frozen: filled without __init__ (~2 µs)
    state.__dict__.update(
        link=link,
        point=point,
        axes=axes,
        force=f_c,
        velocity=velocity,
        onset=False,
        age=int(ticks),
        links=(link,),
        normal=normal,
        joined=(),
    )
    return state, residual, violation
