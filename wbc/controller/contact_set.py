"""The contact set: every contact's life cycle and the rows it adds to the solve.

Each tick :meth:`ContactSet.update` takes the reports (:class:`wbc.Contact`) and returns the
rows of the safety-priority solve (Eq. 40 and the non-penetration constraint):

1. **sensor faults** — a report whose force exceeds ``force_limit`` is not used; its link's
   segment goes into the contact memory (slow near it) and the fault is reported;
2. **merging** — reports of one touch on neighbouring links become one contact
   (:mod:`wbc.controller.contact_merge`); across ticks too: a new touch on a link
   neighbouring an active contact's, within ``merge_distance`` of it and not opposed to its
   normal, continues that contact. Within half the merge distance of the contact's point
   the contact keeps its anchor (the link whose equality it holds) and the new link joins as
   a member; farther along, the touch has moved and the contact is re-anchored there;
3. **onset** — a touch above ``force_threshold`` not matching an active contact starts a
   contact admittance (Eq. 19) at the point's velocity from the *last command*, ``Vᵀ J_c
   q̇_cmd``, whose normal component is replaced by the measured one only where that lies
   between the command's and zero: a glitched ``q̇`` sample can only make the start less
   inward, never more (docs/safety_model.md, "Onset");
4. **update** — ``ṗ_c(k+1) = A ṗ_c(k) + b f_c(k)`` (Eq. 21); the normal ``n = f_c/‖f_c‖``
   (the force on the robot, out of the obstacle) is kept from the last tick with force;
5. **release** — the admittance's rule (quiet for ``hold_time``, decayed); the released
   contact goes into the contact memory (:mod:`wbc.controller.contact_memory`).

Rows per active contact: the equality ``Vᵀ J* q̇ = ṗ_c`` (Eq. 40) at its point, and the
non-penetration rows ``nᵀ Vᵀ J_p q̇ ≥ min(0, nᵀ ṗ_c)`` — at its point (and each merged
member's reported point), or, for a contact without a point or one not reported this tick,
at both ends of every member link's segment: a rigid link's point velocity is affine along
the segment, so both ends meeting the bound means every point of it does. A link that joins
the touch after its onset gets its own onset transient: its rows' bound starts at the last
command's inward normal speed there and decays like the admittance (Eq. 21 along ``n``),
instead of stopping it at once. ``clip_onset`` sets those bounds to 0 and starts the
admittance without its inward part (an immediate stop of the inward motion).

The stages live apart: :mod:`.contact_geometry` (a contact's record and its world points),
:mod:`.contact_matching` (touches to contacts), :mod:`.contact_onset` (onset, joining links),
:mod:`.contact_memory` and :mod:`.contact_zone` (after a release and while quiet).
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np

from wbc.controller.command import ContactState
from wbc.controller.config import ControllerConfig
from wbc.controller.contact import Contact
from wbc.controller.contact_geometry import ActiveContact, ContactGeometry
from wbc.controller.contact_matching import match_touches
from wbc.controller.contact_memory import ContactMemory
from wbc.controller.contact_merge import Report, Touch, merge_reports
from wbc.controller.contact_onset import joined_onsets, new_contact, onset_velocity
from wbc.controller.contact_tick import ContactTick, TickRows
from wbc.controller.contact_zone import Zone, zone_rows
from wbc.robot import Robot
from wbc.solvers.contact_rows import ContactRows, checked_axes

__all__ = ["ContactSet", "ContactTick"]


class ContactSet:
    """Onset, update, release, merging and memory of the contacts on the arm's body.

    Args:
        robot: the arm; :meth:`update` expects ``robot.update(q)`` done for this tick.
        config: the controller's configuration.
        contact_mass, contact_damping: ``M_c``, ``C_c`` per contact axis.
        contact_index: the contact-space axes as a row index into ``J*`` (``V``).
        axes: the same as an int array (``ContactRows.axes``).
        held: joints no method may move (``wbc.joint_rules``): zero columns in every row.
    """

    def __init__(
        self,
        robot: Robot,
        config: ControllerConfig,
        contact_mass: np.ndarray,
        contact_damping: np.ndarray,
        contact_index: slice | list[int],
        axes: np.ndarray,
        held: list[int] | None = None,
    ) -> None:
        self._robot, self._cfg = robot, config
        self._mass, self._damping = contact_mass, contact_damping
        # Checked once here (the upstream joints once per link, at its first onset): the
        # tick's ContactRows then hold their invariant by construction.
        self._index = contact_index
        self._axes = checked_axes("contact", len(robot.axes), axes)
        self._axes.flags.writeable = False
        self._axis_tuple = tuple(int(a) for a in axes)
        self._k = k = axes.size
        safety = config.contact_safety
        self._held = list(held or [])
        self._geometry = ContactGeometry(robot, contact_index, axes, self._held)
        self._memory = ContactMemory(
            robot,
            contact_index,
            k,
            safety.memory_speed,
            safety.memory_time,
            safety.memory_distance,
            config.period,
            self._held,
        )
        self._no_rows, self._no_rhs = np.zeros((0, robot.nv)), np.zeros(0)
        self._active: list[ActiveContact] = []
        self._zone_radius = safety.memory_distance

    def reset(self) -> None:
        """Forget every contact and the memory."""
        self._active = []
        self._memory.clear()

    def continue_from(self, old: ContactSet) -> None:
        """Take over ``old``'s contacts, memory and upstream-joint cache (a live config change);
        each contact's admittance keeps its state, retuned to this set's ``M_c``, ``C_c`` and
        release rule."""
        self._active, self._memory = old._active, old._memory
        self._geometry.continue_from(old._geometry)
        rule = self._cfg.contact_release
        for active in self._active:
            active.admittance.retune(
                self._mass,
                self._damping,
                rule.force_threshold,
                rule.hold_time,
                rule.release_speed,
            )

    def snapshot(self) -> object:
        """Everything :meth:`update` changes, to undo a rejected tick (:meth:`restore`)."""
        return [(a, a.snapshot()) for a in self._active], self._memory.snapshot()

    def restore(self, saved: object) -> None:
        contacts, memory = cast(tuple[list[Any], list[Any]], saved)
        self._active = []
        for a, state in contacts:
            a.restore(state)
            self._active.append(a)
        self._memory.restore(memory)

    @property
    def links(self) -> tuple[int, ...]:
        """Anchor links of the active contacts."""
        return tuple(a.link for a in self._active)

    @property
    def idle(self) -> bool:
        """No active contact and nothing remembered: the tick can skip the contact set."""
        return not self._active and not len(self._memory)

    # ------------------------------------------------------------------ tick
    def update(
        self, reports: dict[int, Contact], qdot: np.ndarray, last_command: np.ndarray | None
    ) -> ContactTick:
        """One tick (rules in the module docstring); ``reports`` keyed by 1-based link."""
        clean, faults, faulted = self._screen(reports)
        touches = self._touches(clean)
        members_before = {id(a): a.links for a in self._active}
        matched = match_touches(
            touches,
            self._active,
            self._geometry,
            self._cfg.contact_safety.merge_distance,
            self._cfg.contact_release.force_threshold,
            self._start,
        )
        stack = TickRows()
        self._active = []
        for active, touch, onset in matched:
            before = members_before.get(id(active), active.links)
            self._advance(active, touch, onset, before, faulted, qdot, last_command, stack)
        return self._tick(stack, faults)

    # ------------------------------------------------------------------ stages
    def _screen(self, reports: dict[int, Contact]) -> tuple[list[Report], list[str], set[int]]:
        """Sensor faults out: a force over ``force_limit`` is not used; its link's segment
        goes into the memory. Returns the clean reports, the faults and the faulted links."""
        faults, clean, faulted = [], [], set()
        for link, c in reports.items():
            if not float(np.linalg.norm(c.force)) <= self._cfg.contact_safety.force_limit:
                faults.append(f"contact force on link {link}")
                faulted.add(link)
                for end in self._geometry.segment(link):
                    self._memory.remember(link, end)
                continue
            clean.append(Report(link, c.force, c.point))
        return clean, faults, faulted

    def _touches(self, clean: list[Report]) -> list[Touch]:
        """Reports of one touch on neighbouring links merged (:mod:`.contact_merge`)."""
        segment = self._geometry.segment
        segments = {r.link: segment(r.link) for r in clean if r.point is None}
        for r in clean:
            if r.link not in segments:
                segments[r.link] = segment(r.link)
        return merge_reports(
            clean, segments, self._geometry.parents, self._cfg.contact_safety.merge_distance
        )

    def _advance(
        self,
        active: ActiveContact,
        touch: Touch | None,
        onset: bool,
        before: tuple[int, ...],
        faulted: set[int],
        qdot: np.ndarray,
        last_command: np.ndarray | None,
        stack: TickRows,
    ) -> None:
        """One contact's tick: its admittance stepped (Eq. 21), released into the memory, or
        kept with its equality row, non-penetration rows, zone and state on ``stack``."""
        safety, geometry = self._cfg.contact_safety, self._geometry
        f_c = None
        if touch is not None:
            f_c = touch.force[self._index].copy()
            active.take(touch, f_c, self._cfg.contact_release.force_threshold, self._robot)
        point = geometry.point(active)
        J_star = geometry.jacobian(active.link, point)
        S = J_star[self._index]
        if onset:
            start = onset_velocity(active.normal, S, qdot, last_command, self._k, safety.clip_onset)
            active.admittance.start(start)
        velocity = active.admittance.step(f_c).copy()
        if active.admittance.released:
            self._forget(active, point)
            return
        self._active.append(active)
        quiet = f_c is None or float(f_c @ f_c) <= self._cfg.contact_release.force_threshold**2
        if quiet and not faulted & set(active.links):
            # Quiet (not merely a dropped faulty sample): its zone holds the arm near it.
            push = geometry.push(active.normal)
            # Its anchor only: a member that joined later (contact_set's merging across
            # ticks) held by the zone stopped the task at once and saturated the drives.
            stack.zones.append(Zone(point, push, (active.link,)))
        n = active.normal
        bound = 0.0 if safety.clip_onset else min(0.0, float(n @ velocity))
        member_rows = [
            (link, n @ geometry.jacobian(link, p)[self._index])
            for link, p in geometry.protected(active, point, sensed=touch is not None)
        ]
        if not onset and not safety.clip_onset:
            joined_onsets(active, member_rows, before, f_c, last_command)
        for link, row in member_rows:
            if float(row @ row) > 0.0:
                stack.normals.append(row)
                stack.lower.append(min(bound, active.joined.get(link, 0.0)))
        stack.states.append(
            ContactState(
                active.link,
                point,
                self._axis_tuple,
                np.zeros(self._k) if f_c is None else f_c,
                velocity.copy(),
                onset,
                active.admittance.ticks,
                active.links,
                n.copy(),
                tuple(active.joined.items()),
            )
        )
        stack.contacts.append(
            ContactRows(J_star, geometry.upstream_of(active.link), self._axes, velocity)
        )
        stack.eq_rows.append(S)

    def _tick(self, stack: TickRows, faults: list[str]) -> ContactTick:
        """The memory's rows and zones added, everything stacked for the solve."""
        busy = {link for a in self._active for link in a.links}
        memory_rows, memory_lower = self._memory.rows(busy)
        zones = stack.zones + [Zone(origin, push) for origin, push in self._memory.origins()]
        geometry = self._geometry
        z_rows = (
            zone_rows(
                self._robot,
                {link: geometry.segment(link) for link in geometry.all_links},
                zones,
                self._zone_radius,
                self._index,
                self._held,
                busy,
            )
            if zones
            else []
        )
        return stack.stack(
            self._no_rows,
            self._no_rhs,
            memory_rows,
            memory_lower,
            z_rows,
            faults,
            len(self._memory),
        )

    # ------------------------------------------------------------------ helpers
    def _start(self, touch: Touch) -> ActiveContact:
        return new_contact(touch, self._cfg, self._mass, self._damping, self._index, self._k)

    def _forget(self, active: ActiveContact, point: np.ndarray) -> None:
        """Released: its points go into the memory."""
        push = self._geometry.push(active.normal)
        for link, p in self._geometry.protected(active, point):
            self._memory.remember(link, p, push)
