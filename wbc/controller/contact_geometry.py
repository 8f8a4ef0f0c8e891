"""Where a contact sits on the arm's body: its state record and the geometry the rows read.

An :class:`ActiveContact` is one contact of the contact set
(:mod:`wbc.controller.contact_set`): its admittance (Eq. 19), the anchor link whose equality
(Eq. 40) it holds, the member links of the same touch, its point in the anchor's joint frame
(or none: the anchor's equivalent point), the members' reported points, and the normal
``n = f_c/‖f_c‖`` (the force on the robot, out of the obstacle).

:class:`ContactGeometry` turns these into world quantities at the current ``q``: a link's
segment (its joint origin to its equivalent point), the contact's world point, the points
the non-penetration rows hold, ``J*`` of a point with the held joints' columns zeroed, the
joints upstream of a link (cached: they depend on the model only), and the world direction a
contact pushed the person.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wbc.admittance.contact import ContactAdmittance
from wbc.controller.contact_merge import Touch
from wbc.robot import Robot
from wbc.solvers.contact_rows import checked_upstream


class ActiveContact:
    """One contact: its admittance, anchor link, members, local point and normal."""

    def __init__(self, admittance: ContactAdmittance, touch: Touch, normal: np.ndarray) -> None:
        self.admittance = admittance
        self.link, self.links = touch.link, touch.links
        self.local_point: np.ndarray | None = None
        self.reported: tuple[tuple[int, np.ndarray], ...] = ()  # members' local points
        self.normal = normal
        # Members that joined after onset: the inward normal speed their own onset
        # transient still allows (m/s, < 0), by link.
        self.joined: dict[int, float] = {}

    def take(self, touch: Touch, f_c: np.ndarray, force_threshold: float, robot: Robot) -> None:
        """Take the touch's anchor, members, point and (if there is force) normal.

        A point-less touch felt on fewer of the contact's links than before (one report
        dropped under the sensing floor) keeps the contact where it was: re-anchoring it on
        the remaining link would move its point to that link's far end.
        """
        magnitude = math.sqrt(float(f_c @ f_c))
        if magnitude > force_threshold:
            self.normal = f_c / magnitude
        if touch.point is None and self.local_point is None and set(touch.links) <= set(self.links):
            return
        self.link, self.links = touch.link, touch.links
        placement = robot.joint_placement
        self.local_point = (
            None if touch.point is None else placement(touch.link).actInv(touch.point)
        )
        self.reported = tuple((link, placement(link).actInv(p)) for link, p in touch.reported)

    def snapshot(self) -> tuple[Any, ...]:
        """Everything a tick changes on this contact (to undo a rejected tick)."""
        a = self.admittance
        return (
            a.velocity.copy(),
            a.quiet_time,
            a.ticks,
            self.link,
            self.links,
            self.local_point,
            self.reported,
            self.normal,
            dict(self.joined),
        )

    def restore(self, saved: tuple[Any, ...]) -> None:
        """Back to a :meth:`snapshot`."""
        velocity, quiet, ticks, link, links, local, reported, normal, joined = saved
        self.admittance.velocity[:] = velocity
        self.admittance.quiet_time, self.admittance.ticks = quiet, ticks
        self.joined = joined
        self.link, self.links, self.local_point, self.reported, self.normal = (
            link,
            links,
            local,
            reported,
            normal,
        )


class ContactGeometry:
    """World points, segments and Jacobians of the contacts on the arm's body.

    Args:
        robot: the arm; every query expects ``robot.update(q)`` done for this tick.
        contact_index: the contact-space axes as a row index into ``J*`` (``V``).
        axes: the same as an int array.
        held: joints no method may move (``wbc.joint_rules``): zero columns in every row.
    """

    def __init__(
        self,
        robot: Robot,
        contact_index: slice | list[int],
        axes: np.ndarray,
        held: list[int],
    ) -> None:
        self.robot = robot
        self.index = contact_index
        self.held = held
        self.parents = tuple(robot.model.parents)
        self.all_links = tuple(range(1, robot.model.njoints))
        self._world_axes = robot.axes[np.asarray(axes, dtype=int)]
        self._upstream: dict[int, np.ndarray] = {}

    def continue_from(self, old: ContactGeometry) -> None:
        """Take over ``old``'s robot view (the one the tick updates) and upstream-joint cache:
        a live config change keeps the model."""
        self.robot, self._upstream = old.robot, old._upstream

    def jacobian(self, link: int, point: np.ndarray) -> np.ndarray:
        """``J*`` of a world point on ``link``; held joints get zero columns."""
        J = self.robot.point_jacobian(link, point)
        if self.held:
            J[:, self.held] = 0.0  # held joints never realise a contact velocity
        return J

    def segment(self, link: int) -> tuple[np.ndarray, np.ndarray]:
        """World segment of ``link``: its joint origin to its equivalent point."""
        start = self.robot.joint_placement(link).translation.copy()
        return start, self.robot.equivalent_point(link)

    def loci(
        self, links: tuple[int, ...], point: np.ndarray | None
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """A touch's locus: its point, or its links' segments."""
        if point is not None:
            return [(point, point)]
        return [self.segment(link) for link in links]

    def point(self, active: ActiveContact) -> np.ndarray:
        """The contact's world point (the anchor's equivalent point if it has none)."""
        if active.local_point is None:
            return self.robot.equivalent_point(active.link)
        return self.robot.joint_placement(active.link).act(active.local_point)

    def protected(
        self, active: ActiveContact, point: np.ndarray, sensed: bool = True
    ) -> list[tuple[int, np.ndarray]]:
        """Points held by the non-penetration rows: the point, or every member's segment.

        A contact not reported this tick (force under the sensing floor) may be sliding
        along its link unseen: its whole segments are held, as for a contact without point.
        """
        if active.local_point is not None and sensed:
            placement = self.robot.joint_placement
            return [(active.link, point)] + [
                (link, placement(link).act(local)) for link, local in active.reported
            ]
        return [(link, end) for link in active.links for end in self.segment(link)]

    def push(self, normal: np.ndarray) -> np.ndarray:
        """The world direction a contact pushed the person: ``−n`` (``n`` on the robot)."""
        push = np.zeros(3)
        push[self._world_axes] = -normal
        return push

    def upstream_of(self, link: int) -> np.ndarray:
        """The joints upstream of ``link`` (read-only, cached): checked once, at the first
        contact onset on ``link`` (:func:`wbc.solvers.contact_rows.checked_upstream`), so that
        the rows built from them need no checks per tick."""
        upstream = self._upstream.get(link)
        if upstream is None:
            found = self.robot.upstream_joints(link)
            upstream = checked_upstream(f"contact on link {link}", self.robot.nv, found)
            upstream.flags.writeable = False
            self._upstream[link] = upstream
        return upstream
