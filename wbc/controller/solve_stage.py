"""Stage 5 of the tick: the safety-priority solve, power-and-force limiting, the memory governor.

The problem (:func:`safety_problem`) is the EE task ``ṗ_o``, the contact equality of Eq. 40,
the joint bounds and the non-penetration rows of the contact points. :func:`solve_tick` then:

* without power-and-force limiting, solves it;
* with it, on a QP method in safety priority, holds the ISO/TS 15066 speed limits as
  inequality rows below the contact equality
  (:meth:`~wbc.safety.limiter.PowerForceLimiter.limit_rows`); on the closed forms (or task
  priority), scales the EE task only, never the reaction
  (:meth:`~wbc.safety.limiter.PowerForceLimiter.limit`);
* holds the contact memory and the contact zones the same way for every method: where a
  remembered point would go too fast, the task is slowed further
  (:func:`wbc.controller.contact_memory.govern_task`), the speed rows kept. On the QP route
  the governor runs first, without the rows (the solve is then linear in the task scale),
  and checks the rowed command again only where rows were needed.

With ``ContactSafetyConfig.task_scale_rise_time`` the governor's scale may rise at most
``T_s / t_rise`` a tick (it falls at once) while no contact admittance is active: the task
enters the tick already scaled by that ceiling, ``min(1, s_prev + T_s / t_rise)``, and the
governor may slow it further. Without it
the scale returns from a zone's 0.05 to 1 in one tick, a step of the joint command that
saturates the servo (docs/collision.md, "The task's return after a contact zone").

Where the task was scaled, the EE admittance state must take the scaled velocity (so that it
does not wind up while held): :attr:`SolvedTick.held` says so and the controller does it.
:func:`checked_solver` gives the controller its solver, once.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np

from wbc.controller.chain_solve import ChainReduction
from wbc.controller.config import ControllerConfig
from wbc.controller.contact_memory import govern_task
from wbc.controller.contact_tick import ContactTick
from wbc.errors import SolverError
from wbc.safety.limiter import PowerForceLimiter, PowerForceLimitReport
from wbc.safety.speed_rows import SpeedRows
from wbc.solvers import SafetyProblem, SafetyResult, SafetySolver, make_solver
from wbc.solvers.damping import AdaptiveDamping
from wbc.solvers.problem import DEFAULT_REGULARIZATION

Bounds = tuple[np.ndarray | None, np.ndarray | None]


@dataclass(frozen=True)
class SolveSettings:
    """What stage 5 reads of the configuration (fixed for a controller).

    Attributes:
        regularization: ``ε`` of the solve.
        enforce_rows: pass the contact points' non-penetration rows to the solve.
        priority: ``"safety"`` or ``"task"``.
        zone_bound: ``memory_speed/√k``, the contact zones' speed bound per axis (m/s).
        scale_rise: the most the governor's task scale may rise in a tick
            (``T_s / task_scale_rise_time``; ``1.0``, the whole scale in one tick, when the
            option is off: the ceiling ``min(1, s + 1)`` is then 1 for every scale ``s ≥ 0``,
            and the state stays finite, which the robustness tests check of every field).
    """

    regularization: float
    enforce_rows: bool
    priority: str
    zone_bound: float
    scale_rise: float = 1.0

    @classmethod
    def of(cls, config: ControllerConfig, k: int) -> SolveSettings:
        """The settings of ``config`` with ``k`` contact axes (``ε``: the config's, or
        :data:`~wbc.solvers.problem.DEFAULT_REGULARIZATION`)."""
        eps = config.regularization
        safety = config.contact_safety
        rise = safety.task_scale_rise_time
        return cls(
            DEFAULT_REGULARIZATION if eps is None else float(eps),
            safety.enforce_rows,
            config.priority,
            safety.memory_speed / math.sqrt(k),
            config.period / rise if rise > 0.0 else 1.0,
        )


@dataclass(frozen=True)
class SolvedTick:
    """The solve's result, the EE velocity actually asked for, the limiter's report and the
    governor's task scale (1.0 when it did nothing; the rise bound's ceiling included);
    ``held``: the task was scaled; ``ceiling``: the largest scale the rise bound allowed."""

    result: SafetyResult
    velocity: np.ndarray
    power_force_limit: PowerForceLimitReport | None
    governor_scale: float
    held: bool
    ceiling: float = 1.0


def checked_solver(solver: SafetySolver | None, cfg: ControllerConfig) -> SafetySolver:
    """The config's solver, or the given one once it is shown to solve the config's problem.

    The config's solver damps singular configurations (:mod:`wbc.solvers.damping`) unless
    ``solver_options`` say otherwise (``{"adaptive_damping": None}``: the constant ``ε``).
    Without it an arm whose task pulls it out of reach chatters at the stretched
    singularity, its command flipping between the velocity limits tick to tick
    (docs/safety_model.md, "Regularisation near singularities").
    """
    if solver is None:
        options = {"adaptive_damping": AdaptiveDamping(), **cfg.solver_options}
        return make_solver(cfg.method, priority=cfg.priority, **options)
    if not isinstance(solver, SafetySolver):
        raise SolverError(f"solver must be a wbc SafetySolver, got {type(solver).__name__}")
    if solver.method != cfg.method or solver.priority != cfg.priority:
        raise SolverError(
            f"solver {solver!r} does not match the config "
            f"(method={cfg.method!r}, priority={cfg.priority!r})"
        )
    return solver


def task_share(J: np.ndarray, velocity: np.ndarray, qdot: np.ndarray) -> float:
    """``ṗ_oᵀ J q̇ / ‖ṗ_o‖²`` in [0, 1]: how much of the task a command makes along it."""
    norm2 = float(velocity @ velocity)
    if norm2 == 0.0:
        return 1.0
    return float(min(1.0, max(0.0, float(velocity @ (J @ qdot)) / norm2)))


def safety_problem(
    J: np.ndarray,
    velocity: np.ndarray,
    reaction: ContactTick,
    bounds: Bounds,
    settings: SolveSettings,
) -> SafetyProblem:
    """Stage 5's problem: the EE task, the contact rows, the bounds, non-penetration."""
    # The contact points' rows only: the memory's rows (last among them) are held by
    # slowing the whole task (govern_task in solve_tick). Held in the solve instead, they let
    # the task run at full speed past the remembered points, and the next link struck the
    # ISO forearm again at 320 N 1 s after the release (reaction 2, docs/safety_model.md).
    contact_rows = reaction.normal_rows.shape[0] - reaction.memory_rows.shape[0]
    normal_rows: np.ndarray | None = reaction.normal_rows[:contact_rows]
    normal_lower: np.ndarray | None = reaction.normal_lower[:contact_rows]
    if not settings.enforce_rows or not contact_rows:
        normal_rows = normal_lower = None
    return SafetyProblem(
        J,
        velocity,
        regularization=settings.regularization,
        qdot_lower=bounds[0],
        qdot_upper=bounds[1],
        normal_rows=normal_rows,
        normal_lower=normal_lower,
        contacts=reaction.contacts,
    )


def solve_tick(
    solver: SafetySolver,
    limiter: PowerForceLimiter | None,
    settings: SolveSettings,
    J: np.ndarray,
    velocity: np.ndarray,
    reaction: ContactTick,
    bounds: Bounds,
    q: np.ndarray,
    reduction: ChainReduction | None = None,
    previous_scale: float = 1.0,
) -> SolvedTick:
    """Stage 5 (rules in the module docstring); every solve on the chain columns where
    ``reduction`` shows that exact (:mod:`wbc.controller.chain_solve`). ``previous_scale``:
    the last tick's governor scale, from which the rise bound lets it rise."""
    solve = solver.solve if reduction is None else partial(reduction.solve, solver)
    # Not while a contact admittance is active: during the impact its own rows decelerate
    # the arm, and a slowed task only moves the servo's saturation (docs/collision.md).
    ceiling = 1.0 if reaction.contacts else min(1.0, previous_scale + settings.scale_rise)
    if ceiling < 1.0:  # the rise bound: the governor may slow this task further
        velocity = ceiling * velocity
    problem = safety_problem(J, velocity, reaction, bounds, settings)
    pfl, rows = None, None
    memory_scale = 1.0
    held, governed = ceiling < 1.0, False
    if limiter is None:
        result = solve(problem)
    elif solver.is_qp and settings.priority == "safety":
        if reaction.memory_rows.shape[0] or reaction.zone_rows.shape[0]:
            # The memory and the zones first, without the rows: the solve is linear in the
            # task scale then (two or three solves; with the rows it is not, and the governor
            # bisected, 67 solves a tick). The rows follow on the governed task.
            problem, velocity, memory_scale = _governed(
                solve, settings, J, velocity, reaction, bounds, problem
            )
            governed, held = True, held or memory_scale < 1.0

        def solve_rows(speed: SpeedRows | None) -> SafetyResult:
            if speed is None:
                return solve(problem)
            return solve(problem.replaced(None, speed.rows, speed.lower))

        result, pfl, rows = limiter.limit_rows(
            q, solve_rows, lambda r: task_share(J, velocity, r.qdot)
        )
    else:

        def solve_scaled(scale: float) -> SafetyResult:
            if scale == 1.0:
                return solve(problem)
            return solve(safety_problem(J, scale * velocity, reaction, bounds, settings))

        result, pfl, scale = limiter.limit(q, solve_scaled)
        if scale < 1.0:
            velocity = scale * velocity
            held = True
    # Governed before the rows (QP route): again only if the rows were used (not linear).
    if (reaction.memory_rows.shape[0] or reaction.zone_rows.shape[0]) and (
        rows is not None or not governed
    ):
        base = velocity

        def solve_memory(scale: float) -> SafetyResult:
            scaled = safety_problem(J, scale * base, reaction, bounds, settings)
            if rows is not None:
                scaled = scaled.replaced(None, rows.rows, rows.lower)
            return solve(scaled)

        result, again = govern_task(
            reaction.memory_rows,
            reaction.memory_lower,
            result,
            solve_memory,
            reaction.zone_rows,
            settings.zone_bound,
        )
        if again < 1.0:
            velocity, memory_scale = again * velocity, again * memory_scale
            held = True
    return SolvedTick(result, velocity, pfl, ceiling * memory_scale, held, ceiling)


def _governed(
    solve: Callable[[SafetyProblem], SafetyResult],
    settings: SolveSettings,
    J: np.ndarray,
    velocity: np.ndarray,
    reaction: ContactTick,
    bounds: Bounds,
    problem: SafetyProblem,
) -> tuple[SafetyProblem, np.ndarray, float]:
    """The problem, task velocity and scale the contact memory and zones allow (solved
    without speed rows)."""

    def solve_scaled(scale: float) -> SafetyResult:
        return solve(safety_problem(J, scale * velocity, reaction, bounds, settings))

    _, scale = govern_task(
        reaction.memory_rows,
        reaction.memory_lower,
        solve(problem),
        solve_scaled,
        reaction.zone_rows,
        settings.zone_bound,
    )
    if scale >= 1.0:
        return problem, velocity, 1.0
    velocity = scale * velocity
    return safety_problem(J, velocity, reaction, bounds, settings), velocity, scale
