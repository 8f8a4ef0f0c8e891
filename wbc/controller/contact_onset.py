"""Contact onset: a new contact's admittance and where it starts, and the links that join later.

A touch above ``force_threshold`` that matches no active contact starts a contact admittance
(Eq. 19) at the point's velocity from the *last command*, ``Vᵀ J_c q̇_cmd``, whose normal
component is replaced by the measured one only where that lies between the command's and
zero: a glitched ``q̇`` sample can only make the start less inward, never more
(docs/safety_model.md, "Onset"). ``clip_onset`` starts it without its inward part.

A link that joins the touch after its onset gets its own onset transient (:func:`joined_onsets`):
its rows' bound starts at the last command's inward normal speed there and decays like the
admittance (Eq. 21 along ``n``), instead of stopping it at once.
"""

from __future__ import annotations

import math

import numpy as np

from wbc.admittance.contact import ContactAdmittance
from wbc.controller.config import ControllerConfig
from wbc.controller.contact_geometry import ActiveContact
from wbc.controller.contact_merge import Touch


def new_contact(
    touch: Touch,
    config: ControllerConfig,
    contact_mass: np.ndarray,
    contact_damping: np.ndarray,
    contact_index: slice | list[int],
    k: int,
) -> ActiveContact:
    """A contact starting at ``touch``: a fresh admittance (``M_c``, ``C_c``, the release
    rule) and the normal of the touch's force."""
    rule = config.contact_release
    admittance = ContactAdmittance(
        contact_mass,
        contact_damping,
        config.period,
        k,
        config.discretization,
        rule.force_threshold,
        rule.hold_time,
        rule.release_speed,
    )
    f_c = touch.force[contact_index]
    return ActiveContact(admittance, touch, f_c / math.sqrt(float(f_c @ f_c)))


def onset_velocity(
    normal: np.ndarray,
    S: np.ndarray,
    qdot: np.ndarray,
    last: np.ndarray | None,
    k: int,
    clip_onset: bool,
) -> np.ndarray:
    """Onset state: the command's point velocity, normal part checked by the measurement.

    ``v = S q̇_cmd``; its normal part ``nᵀ v`` is replaced by the measured ``nᵀ S q̇``
    clipped into ``[min(nᵀ v, 0), max(nᵀ v, 0)]`` (no command yet: ``q̇_cmd = 0``).
    """
    v = np.zeros(k) if last is None else S @ last
    commanded = float(normal @ v)
    measured = float(normal @ (S @ qdot))
    along = min(max(measured, min(commanded, 0.0)), max(commanded, 0.0))
    if clip_onset:
        along = max(along, 0.0)
    return v + (along - commanded) * normal


def joined_onsets(
    active: ActiveContact,
    rows: list[tuple[int, np.ndarray]],
    before: tuple[int, ...],
    f_c: np.ndarray | None,
    last: np.ndarray | None,
) -> None:
    """A link that joins the touch after its onset gets its own onset transient.

    Its points' normal speed starts at the last command's (never a raw sample), the
    slowest of them, and is decelerated like the contact admittance (Eq. 21 along
    ``n``, under the touch's normal force) until it no longer points inward. Without
    it, the rows would stop the joining link at once: on the MuJoCo collision, link 3
    joining link 2's touch asked joint 3 for a 4 rad/s reversal in one tick, the drives
    saturated, and link 2's reaction was lost (65.8 N against 25.5 N).

    ``rows`` are the contact's non-penetration rows by member link, ``before`` its members
    on the last tick; ``active.joined`` is replaced by the transients still inward.
    """
    n, admittance = active.normal, active.admittance
    push = 0.0 if f_c is None else max(0.0, float(n @ f_c))
    speeds = {link: s for link, s in active.joined.items() if link in active.links}
    if last is not None:
        for link in sorted(set(active.links) - set(before)):
            start = [float(row @ last) for member, row in rows if member == link]
            speeds[link] = min([0.0, *start])
    joined = {}
    for link, speed in speeds.items():
        decelerated = admittance.step_along(n, speed, push)
        if decelerated < 0.0:
            joined[link] = decelerated
    active.joined = joined
