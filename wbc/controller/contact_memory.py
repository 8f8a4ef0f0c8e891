"""Contact memory: after a release the arm does not strike the same person again.

When a contact is released the person is still where the arm touched them (the paper's
experiment: the forearm stays in the task's path). Resuming the task at full speed would
drive the same link back into them, faster than the first time. The memory remembers the
released contact's body points (its point on the link, or both ends of every member's
segment when it had no point) and where they were, and for ``memory_time`` seconds keeps
each of them, while it is within ``memory_distance`` of where it was released, under
``memory_speed`` **in every direction** (a normal-only limit lets the arm pivot about the
point and fold the next link onto the person):

    −v_mem/√k ≤ e_aᵀ J_p q̇ ≤ v_mem/√k    for each contact-space axis ``a``

(a box inscribed in the ball ‖J_p q̇‖ ≤ v_mem), written as the lower-bounded rows of the
non-penetration constraint. A new touch there then starts at no more than ``v_mem``.
A link whose force sample was a sensor fault gets the same protection (its segment ends),
since what touches it is unknown. Time is counted in ticks of ``T_s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wbc.robot import Robot


@dataclass
class _Remembered:
    link: int
    local: np.ndarray  # in the link's joint frame
    origin: np.ndarray  # world position at release
    ticks: int = 0


class ContactMemory:
    """The remembered points and the speed-limit rows they give each tick.

    Args:
        robot: the arm (its data must be updated at the current ``q`` before :meth:`rows`).
        contact_index: the contact-space axes as a row index into ``J*``.
        k: number of contact-space axes.
        speed, time, distance: ``memory_speed`` (m/s), ``memory_time`` (s),
            ``memory_distance`` (m).
        period: ``T_s`` (s).
        held: joints no method may move: zero columns.
    """

    def __init__(
        self,
        robot: Robot,
        contact_index: slice | list[int],
        k: int,
        speed: float,
        time: float,
        distance: float,
        period: float,
        held: list[int] | None = None,
    ) -> None:
        self._robot, self._index = robot, contact_index
        self._bound = speed / math.sqrt(k)
        self._max_ticks = int(round(time / period))
        self._distance = distance
        self._points: list[_Remembered] = []
        self._held = list(held or [])

    def snapshot(self) -> list[tuple[_Remembered, int]]:
        """The remembered points and their ages (to undo a rejected tick)."""
        return [(p, p.ticks) for p in self._points]

    def restore(self, saved: list[tuple[_Remembered, int]]) -> None:
        self._points = []
        for p, ticks in saved:
            p.ticks = ticks
            self._points.append(p)

    def clear(self) -> None:
        self._points = []

    def __len__(self) -> int:
        return len(self._points)

    def remember(self, link: int, world_point: np.ndarray) -> None:
        """Remember a point fixed on ``link`` (world position now); refreshes a near one."""
        if self._max_ticks == 0:
            return
        placement = self._robot.data.oMi[link]
        for p in self._points:
            if p.link == link and np.linalg.norm(p.origin - world_point) <= 1e-6:
                p.ticks = 0
                return
        self._points.append(
            _Remembered(link, placement.actInv(world_point), np.array(world_point, dtype=float))
        )

    def rows(
        self, busy: set[int] | frozenset[int] = frozenset()
    ) -> tuple[list[np.ndarray], list[float]]:
        """This tick's rows and lower bounds; ages every point and forgets the expired.

        Points on ``busy`` links (in contact again) give no rows: that contact's own
        admittance and non-penetration rows govern them (a speed box there would fight the
        reaction pushing the link away).
        """
        rows: list[np.ndarray] = []
        lower: list[float] = []
        data, keep = self._robot.data, []
        for p in self._points:
            p.ticks += 1
            if p.ticks > self._max_ticks:
                continue
            keep.append(p)
            if p.link in busy:
                continue
            world = data.oMi[p.link].act(p.local)
            if np.linalg.norm(world - p.origin) > self._distance:
                continue  # moved away: free until it comes back within reach
            S = self._robot.point_jacobian(p.link, world)[self._index]
            if self._held:
                S[:, self._held] = 0.0
            for row in S:
                if float(row @ row) > 0.0:
                    rows += [row, -row]
                    lower += [-self._bound, -self._bound]
        self._points = keep
        return rows, lower
