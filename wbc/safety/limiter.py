"""Power-and-force limiting in the controller's tick: scale the EE task, never the reaction.

Each monitored point ``p`` (:class:`~wbc.safety.pfl_config.MonitoredPoint`) has the speed
limit ``v_max = F_max / √(μ k)`` of its body region at the robot's effective mass there
(``docs/iso15066.md``). Its speed under a command ``q̇`` is measured as

* along the direction ``u`` toward the person when it is known: the approach speed
  ``uᵀ v`` (``v = J_p q̇``) must stay under ``v_max`` at the effective mass ``m_u`` along
  ``u``, i.e. the ratio ``r = uᵀ v / v_max(u) ≤ 1``;
* in every direction when it is not: ``uᵀ v ≤ v_max(u)`` for every unit ``u``. With
  ``W = J_p M⁻¹ J_pᵀ`` and ``A = I/m_H + W`` the reduced mass along ``u`` is
  ``μ(u) = 1/(uᵀ A u)``, so the condition reads ``(uᵀ v)² ≤ (F²/k) uᵀ A u`` for all ``u``;
  its worst ``u`` (Cauchy–Schwarz) gives the exact equivalent
  ``r² = (k/F²) vᵀ A⁻¹ v ≤ 1``: the kinetic energy of ``v`` with the reduced operational
  inertia ``A⁻¹`` must stay under the energy ``F²/(2k)`` the body region tolerates.
  ``A`` is a 3 × 3 positive definite matrix (solved by its Cholesky factor), even where the
  point cannot move along some direction (``W`` singular).

The speed reported for a point is ``uᵀ v`` or ``‖v‖``, its limit that speed divided by
``r``: the limit along its current direction of motion.

The safety-priority solve is linear in the task velocity while no joint bound switches, so
``J_p q̇(s) = a + s b`` for the task scaled by ``s`` (``a``: the reaction alone, ``s = 0``;
``a + b``: the full task). The limiter solves at ``s = 1``; if a point is over its limit it
solves at ``s = 0``, takes the largest ``s ∈ [0, 1]`` that keeps every point at or under
its limit (``r`` is linear, or ``r²`` quadratic, in ``s``), solves once more and checks. If
a bound made the solve non-linear it bisects on ``s``. The reaction (``s = 0``) is never
slowed: where it alone exceeds a limit, the task may only not add to it (the allowed ratio
is raised to the reaction's own there), and the report says so.

The closed forms are limited this way (:meth:`PowerForceLimiter.limit`). The QP methods hold
the limits as inequality rows on ``q̇`` instead (:meth:`PowerForceLimiter.limit_rows`,
:mod:`wbc.safety.speed_rows`), solved below the contact equality and above the task: only
the offending motion is held back, and where the reaction alone misses a row the row gives
way to it. Either way the reaction is never slowed.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from wbc.errors import InvalidInputError
from wbc.kinematics import point_linear_jacobian
from wbc.robot import Robot
from wbc.safety.body_model import body_region
from wbc.safety.effective_mass import MOBILITY_TOLERANCE, mobility, speed_limit
from wbc.safety.pfl_config import PowerForceLimitingConfig
from wbc.safety.pfl_report import PowerForceLimitReport, limit_report, on_rows
from wbc.safety.point_limit import PointSpeedLimit
from wbc.safety.speed_rows import SpeedRows, speed_rows
from wbc.solvers.result import SafetyResult

#: Speeds may exceed a limit by this much (m/s) before it counts as broken (round-off).
SPEED_TOLERANCE = 1e-9
#: A speed row this close to its bound (m/s) counts as holding its point back (QP route).
ACTIVE_ROW_TOLERANCE = 1e-6

__all__ = ["ACTIVE_ROW_TOLERANCE", "SPEED_TOLERANCE", "PowerForceLimitReport", "PowerForceLimiter"]


class PowerForceLimiter:
    """Holds every monitored point of ``robot`` under its ISO/TS 15066 speed limit."""

    def __init__(self, robot: Robot, config: PowerForceLimitingConfig) -> None:
        # Own kinematics and dynamics scratch space: the caller's robot.data is never touched.
        self.robot, self.config = robot.with_own_data(), config
        self._data = robot.model.createData()  # CRBA/Cholesky
        points = config.points
        specs: list[tuple[int, np.ndarray | None, str, np.ndarray | None]] = []
        if not points:
            specs = [(i, None, config.default_region, None) for i in range(1, robot.nv + 1)]
        for p in points:
            offset = None if p.offset is None else np.array(p.offset)
            direction = None if p.direction is None else np.array(p.direction)
            specs.append(
                (robot.link_index(p.link), offset, p.region or config.default_region, direction)
            )
        self._links = [s[0] for s in specs]
        self._offsets = [s[1] for s in specs]
        self._regions = [body_region(s[2]).name for s in specs]
        self._directions: list[np.ndarray | None] = [s[3] for s in specs]

    @property
    def links(self) -> tuple[int, ...]:
        return tuple(self._links)

    def set_direction(self, link: int | str, direction: np.ndarray | None) -> None:
        """Set (or forget, ``None``) the world direction toward the person of ``link``'s points."""
        index = self.robot.link_index(link)
        if index not in self._links:
            raise InvalidInputError(f"link {link!r} is not monitored (monitored: {self._links})")
        u = None
        if direction is not None:
            u = np.asarray(direction, dtype=float)
            norm = float(np.linalg.norm(u)) if u.shape == (3,) else 0.0
            if not (math.isfinite(norm) and norm > 0.0):
                raise InvalidInputError(
                    f"direction must be a finite non-zero 3-vector, got {direction!r}"
                )
            u = u / norm
        for k, lk in enumerate(self._links):
            if lk == index:
                self._directions[k] = u

    def point_limits(self, q: np.ndarray) -> tuple[PointSpeedLimit, ...]:
        """Every monitored point's Jacobian, effective mass and speed limit at ``q``."""
        robot, model = self.robot, self.robot.model
        robot.update(q)
        points, jacobians = [], []
        for link, offset in zip(self._links, self._offsets, strict=True):
            p = robot.equivalent_point(link) if offset is None else robot.data.oMi[link].act(offset)
            points.append(p)
            jacobians.append(point_linear_jacobian(model, robot.data, link, p))
        W = mobility(model, self._data, q, np.vstack(jacobians))
        cfg = self.config
        out = []
        for k, (link, p, J) in enumerate(zip(self._links, points, jacobians, strict=True)):
            block = W[3 * k : 3 * k + 3, 3 * k : 3 * k + 3]
            body = body_region(self._regions[k])
            force = cfg.speed_factor * body.force_limit(cfg.contact)
            u = self._directions[k]
            if u is None:
                directional, chol = (
                    math.nan,
                    np.linalg.cholesky(np.eye(3) / body.human_mass + block),
                )
            else:
                inverse = float(u @ block @ u)
                mass = math.inf if inverse <= MOBILITY_TOLERANCE else 1.0 / inverse
                directional = cfg.speed_factor * speed_limit(body, mass, cfg.contact)
                chol = None
            out.append(
                PointSpeedLimit(
                    link,
                    p,
                    body.name,
                    u,
                    J,
                    block,
                    directional,
                    chol,
                    math.sqrt(body.stiffness) / force,
                )
            )
        return tuple(out)

    def limit(
        self, q: np.ndarray, solve: Callable[[float], SafetyResult]
    ) -> tuple[SafetyResult, PowerForceLimitReport, float]:
        """Solve with the task scaled so that every monitored point holds its limit.

        Args:
            q: configuration of the tick.
            solve: ``solve(s)`` = the tick's safety-priority solve with the task times ``s``.

        Returns:
            the solve result, the report, and the scale ``s`` applied.
        """
        limits = self.point_limits(q)
        full = solve(1.0)
        if all(p.ratio(full.qdot) <= 1.0 + SPEED_TOLERANCE for p in limits):
            return full, limit_report(limits, 1.0, full, full, None, False), 1.0
        reaction = solve(0.0)
        ratios_reaction = [p.ratio(reaction.qdot) for p in limits]
        allowed = [max(1.0, r) for r in ratios_reaction]
        over = any(r > 1.0 + SPEED_TOLERANCE for r in ratios_reaction)
        scales = []
        for p, c in zip(limits, allowed, strict=True):
            a = p.transform(p.jacobian @ reaction.qdot)
            b = p.transform(p.jacobian @ full.qdot) - a
            scales.append(_largest_scale(p.direction is not None, a, b, c))
        binding = int(np.argmin(scales))
        scale = scales[binding]

        def holds(result: SafetyResult) -> bool:
            return all(
                p.ratio(result.qdot) <= c + SPEED_TOLERANCE
                for p, c in zip(limits, allowed, strict=True)
            )

        result = solve(scale) if scale > 0.0 else reaction
        if not holds(result):  # a bound switched: the solve is not linear in s
            lo, hi, result = 0.0, scale, reaction
            for _ in range(self.config.refine_iterations):
                mid = 0.5 * (lo + hi)
                trial = solve(mid)
                if holds(trial):
                    lo, result = mid, trial
                else:
                    hi = mid
            scale = lo
        return result, limit_report(limits, scale, result, full, binding, over), scale

    def limit_rows(
        self,
        q: np.ndarray,
        solve: Callable[[SpeedRows | None], SafetyResult],
        task_share: Callable[[SafetyResult], float],
    ) -> tuple[SafetyResult, PowerForceLimitReport, SpeedRows | None]:
        """Solve with every monitored point's limit as inequality rows (QP methods).

        Args:
            q: configuration of the tick.
            solve: ``solve(rows)`` = the tick's safety-priority solve with those speed rows
                (``None``: without any).
            task_share: the report's ``scale`` of a result (the share of the task it makes).

        Returns:
            the solve result, the report, and the rows used (``None`` when no point was over
            its limit with the full task: then no row is needed and none is passed).
        """
        limits = self.point_limits(q)
        full = solve(None)
        if all(p.ratio(full.qdot) <= 1.0 + SPEED_TOLERANCE for p in limits):
            report = limit_report(limits, 1.0, full, full, None, False)
            return full, on_rows(report, ()), None
        rows = speed_rows(limits)
        result = solve(rows)
        slack = rows.point_slack(result.qdot, len(limits))
        held = [k for k in range(len(limits)) if slack[k] <= ACTIVE_ROW_TOLERANCE]
        over = [p.ratio(full.qdot) for p in limits]
        # The limit reported: the held point most over its limit under the full task.
        binding = max(held or range(len(limits)), key=lambda k: over[k])
        # Rows turn the motion: each limit is taken along the final direction of motion.
        report = limit_report(
            limits,
            task_share(result),
            result,
            full,
            binding,
            result.speed_relaxed > 0,
            result.qdot,
        )
        return result, on_rows(report, tuple(limits[k].link for k in held)), rows


def _largest_scale(directional: bool, a: np.ndarray, b: np.ndarray, allowed: float) -> float:
    """Largest ``s ∈ [0, 1]`` with ``r(a + s b) ≤ allowed``, given ``r(a) ≤ allowed``.

    ``r`` is the signed value of the 1-vector (known direction) or the Euclidean norm.
    """
    if directional:
        alpha, beta = float(a[0]), float(b[0])
        if beta <= 0.0:
            return 1.0
        return float(min(1.0, max(0.0, (allowed - alpha) / beta)))
    aa, ab, bb = float(a @ a), float(a @ b), float(b @ b)
    if bb <= 0.0:
        return 1.0
    # ‖a + s b‖² = allowed²: the larger root (the smaller is ≤ 0 since ‖a‖ ≤ allowed).
    disc = max(ab * ab - bb * (aa - allowed * allowed), 0.0)
    return float(min(1.0, max(0.0, (-ab + math.sqrt(disc)) / bb)))
