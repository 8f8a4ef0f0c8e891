"""Matching this tick's touches to the active contacts (merging across ticks).

A touch sharing a link with an active contact continues it. A new touch on a link
neighbouring an active contact's, within ``merge_distance`` of it and not opposed to its
normal, continues that contact too (:func:`continued`). Within half the merge distance of the
contact's point (:func:`near`) the contact keeps its anchor (the link whose equality, Eq. 40,
it holds) and the new link joins as a member (:func:`joined`); farther along, the touch has
moved and the contact is re-anchored there. A touch matching no contact is an onset if its
force exceeds ``force_threshold``, and is ignored otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from wbc.controller.contact_geometry import ActiveContact, ContactGeometry
from wbc.controller.contact_merge import Touch, segment_distance

#: One contact of this tick: the contact, its touch (``None``: not reported), whether it
#: starts now.
Matched = tuple[ActiveContact, Touch | None, bool]


def match_touches(
    touches: list[Touch],
    active: list[ActiveContact],
    geometry: ContactGeometry,
    merge_distance: float,
    force_threshold: float,
    start: Callable[[Touch], ActiveContact],
) -> list[Matched]:
    """Every contact of this tick, sorted by anchor link: the active ones with their touch
    (or none), and the onsets ``start`` makes from the unmatched touches above threshold."""
    index = geometry.index
    matched: list[Matched] = []
    free = list(active)
    for found in touches:
        contact = next((a for a in free if set(a.links) & set(found.links)), None)
        if contact is None:
            contact = continued(found, free, geometry, merge_distance)
        if (
            contact is not None
            and found.link != contact.link
            and near(contact, found, geometry, merge_distance)
        ):
            found = joined(contact, found, geometry)  # the same touch, on another member
        if contact is not None:
            free.remove(contact)
            matched.append((contact, found, False))
            continue
        onset_force = found.force[index]
        if math.sqrt(float(onset_force @ onset_force)) <= force_threshold:
            continue
        matched.append((start(found), found, True))
    matched += [(a, None, False) for a in free]
    matched.sort(key=lambda item: item[0].link)
    return matched


def continued(
    touch: Touch,
    free: list[ActiveContact],
    geometry: ContactGeometry,
    merge_distance: float,
) -> ActiveContact | None:
    """The active contact a new touch on a neighbouring link continues, if any.

    The merging rule across ticks: a touch whose links neighbour an active contact's,
    whose locus lies within ``merge_distance`` of that contact's and whose force is not
    opposed to its normal is the same touch. A torque-based estimate that flips between
    two links meeting at a joint (the collision scenario's observer: link 2, then 3,
    1 cm apart) then stays one contact instead of stacking a new one per flip.
    """
    parents = geometry.parents
    force = touch.force[geometry.index]
    mine = geometry.loci(touch.links, touch.point)
    for active in free:
        if float(force @ active.normal) <= 0.0:
            continue
        if not any(parents[i] == j or parents[j] == i for i in active.links for j in touch.links):
            continue
        point = None if active.local_point is None else geometry.point(active)
        theirs = geometry.loci(active.links, point)
        if min(segment_distance(*a, *b) for a in mine for b in theirs) <= merge_distance:
            return active
    return None


def joined(active: ActiveContact, touch: Touch, geometry: ContactGeometry) -> Touch:
    """The touch as a continuation of ``active`` whose anchor it does not hold: the
    anchor (and the equality's point) kept, the touch's links added as members, whose
    reported points are protected.

    Re-anchoring instead moved the equality to the other link every time the estimate
    flipped: the same place, but a Jacobian with one more joint, and the command jumped
    by 6 rad/s (53 N spikes on MuJoCo). A point-less side makes the touch point-less
    (every member's segment protected, the equality at the anchor's equivalent point).
    """
    links = tuple(sorted(set(active.links) | set(touch.links)))
    if touch.point is None or active.local_point is None:
        return Touch(active.link, links, touch.force, None)
    reported = touch.reported or ((touch.link, touch.point),)
    return Touch(active.link, links, touch.force, geometry.point(active), reported)


def near(
    active: ActiveContact, touch: Touch, geometry: ContactGeometry, merge_distance: float
) -> bool:
    """The touch's point lies within half the merge distance of the contact's point
    (or either has none): still the same place, so the contact keeps its anchor."""
    if touch.point is None or active.local_point is None:
        return True
    gap: np.ndarray = touch.point - geometry.point(active)
    return float(gap @ gap) <= (0.5 * merge_distance) ** 2
