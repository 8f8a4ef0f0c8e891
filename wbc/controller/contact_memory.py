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

Every method holds these rows, also those that do not take inequality rows (the closed
forms, or a solve without ``enforce_rows``): :func:`govern_task` checks the command and,
where a remembered point is too fast, scales the EE task down (never the reaction) to the
largest scale that keeps every box, as the power-and-force limiter does.
A link whose force sample was a sensor fault gets the same protection (its segment ends),
since what touches it is unknown. Time is counted in ticks of ``T_s``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from wbc.controller.contact_zone import zone_excess, zone_scale
from wbc.robot import Robot
from wbc.solvers.result import SafetyResult


@dataclass
class _Remembered:
    link: int
    local: np.ndarray  # in the link's joint frame
    origin: np.ndarray  # world position at release
    ticks: int = 0
    push: np.ndarray | None = None  # world direction the touch pushed the person (−n)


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

    def remember(self, link: int, world_point: np.ndarray, push: np.ndarray | None = None) -> None:
        """Remember a point fixed on ``link`` (world position now); refreshes a near one.

        ``push``: the world direction the touch pushed the person (its zone reaches that
        way, :mod:`wbc.controller.contact_zone`), ``None`` if unknown.
        """
        if self._max_ticks == 0:
            return
        placement = self._robot.joint_placement(link)
        for p in self._points:
            if p.link == link and np.linalg.norm(p.origin - world_point) <= 1e-6:
                p.ticks, p.push = 0, push
                return
        self._points.append(
            _Remembered(
                link, placement.actInv(world_point), np.array(world_point, dtype=float), 0, push
            )
        )

    def origins(self, merge: float = 0.01) -> list[tuple[np.ndarray, np.ndarray | None]]:
        """Where the remembered touches were released (one per ``merge`` m) and the push
        direction there: the zones (:mod:`wbc.controller.contact_zone`). A sensor fault's
        remembered segment ends make none: nothing is known to have touched there."""
        out: list[tuple[np.ndarray, np.ndarray | None]] = []
        for p in self._points:
            if p.push is None:
                continue  # a sensor fault's segment ends: no touch, so no zone
            if all(float(np.linalg.norm(p.origin - o)) > merge for o, _ in out):
                out.append((p.origin, p.push))
        return out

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
        keep = []
        for p in self._points:
            p.ticks += 1
            if p.ticks > self._max_ticks:
                continue
            keep.append(p)
            if p.link in busy:
                continue
            world = self._robot.joint_placement(p.link).act(p.local)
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


#: A remembered point may exceed its box by this much (m/s) before the task is slowed.
MEMORY_TOLERANCE = 1e-9
#: Bisection steps on the task scale when a joint bound makes the solve non-linear in it.
BISECTION_STEPS = 30


def memory_slack(rows: np.ndarray, lower: np.ndarray, qdot: np.ndarray) -> float:
    """The smallest ``R q̇ − l`` (m/s): negative where a remembered point is too fast."""
    return float(np.min(rows @ qdot - lower)) if rows.shape[0] else math.inf


def largest_task_scale(
    rows: np.ndarray,
    lower: np.ndarray,
    reaction: np.ndarray,
    full: np.ndarray,
) -> float:
    """The largest ``s ∈ [0, 1]`` with ``R (q̇₀ + s (q̇₁ − q̇₀)) ≥ l`` row by row.

    ``q̇₀`` (``reaction``) is the command with the task scaled to zero, ``q̇₁`` (``full``)
    the full one; the solve is linear in the task velocity while no joint bound switches.
    A row the reaction alone already breaks may not be made worse: there ``s = 0``.
    """
    a = rows @ reaction - lower
    b = rows @ (full - reaction)
    scale = 1.0
    for slack, rate in zip(a, b, strict=True):
        if rate < 0.0:
            scale = min(scale, max(slack, 0.0) / -rate)
    return max(scale, 0.0)


def govern_task(
    rows: np.ndarray,
    lower: np.ndarray,
    full: SafetyResult,
    solve_scaled: Callable[[float], SafetyResult],
    zone_rows: np.ndarray | None = None,
    zone_bound: float = 0.0,
) -> tuple[SafetyResult, float]:
    """Slow the EE task (never the reaction) until every remembered point is in its box
    and the task moves nothing inside a contact zone faster than ``zone_bound``.

    This holds the memory and the zones (:mod:`wbc.controller.contact_zone`) for every
    method, whether or not the solve itself carries the rows
    (``ContactSafetyConfig.enforce_rows``; the closed forms ignore inequality rows).
    ``full`` is the solve at task scale 1, ``solve_scaled(s)`` solves with the task scaled
    by ``s``. Returns the result kept and its scale (1.0: nothing to do).
    """
    zones = zone_rows if zone_rows is not None else np.zeros((0, full.qdot.size))
    if not zones.shape[0] and memory_slack(rows, lower, full.qdot) >= -MEMORY_TOLERANCE:
        return full, 1.0
    reaction = solve_scaled(0.0)
    scale = min(
        largest_task_scale(rows, lower, reaction.qdot, full.qdot),
        zone_scale(zones, zone_bound, reaction.qdot, full.qdot),
    )
    if scale >= 1.0:
        return full, 1.0
    if scale <= 0.0:
        return reaction, 0.0
    floor = min(memory_slack(rows, lower, reaction.qdot), 0.0)

    def held(trial: SafetyResult) -> bool:
        return (
            memory_slack(rows, lower, trial.qdot) >= floor - MEMORY_TOLERANCE
            and zone_excess(zones, zone_bound, reaction.qdot, trial.qdot) <= MEMORY_TOLERANCE
        )

    result = solve_scaled(scale)
    if held(result):
        return result, scale
    # A joint bound switched between the two solves: bisect on the scale.
    lo, hi, kept = 0.0, scale, reaction
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        trial = solve_scaled(mid)
        if held(trial):
            lo, kept = mid, trial
        else:
            hi = mid
    return kept, lo
