"""The control tick in one compiled call, where it covers the tick; the Python tick elsewhere.

``_wbc_core.Tick`` (``src/wbc_core/tick.cpp``) runs stages 2–6 of
:meth:`wbc.UnifiedController.step` in one call for the **free-motion kkt tick**: the
kinematics, the goal error, the EE admittance of Eqs. 44–46 with the Eq. 6 switch (force-rate
filter, ``k_h`` estimate, held contact stiffness, energy tank, frontier table, Eq. 16's
stiffness, resume gap, exact ZOH or Euler step, anti-windup), the joint bounds and Eq. 47
(adaptive damping, the direct path else the SVD, the scaling into the bounds). Python keeps
the cheap parts: the type checks of the inputs, the goal (parsed once per target), and the
:class:`~wbc.controller.command.Command` built from the core's output buffer.

**Declines.** :func:`config_decline` names the first feature of the config that the core
does not run (a QP method, power-and-force limiting, a given solver, solver options);
:meth:`CompiledTick.decline` the first of the tick (contacts reported, a contact set that is
not idle: active contacts or remembered points). Then, *before anything changes*, the state
moves back to the Python objects and the Python tick runs; ``Command.backend`` says
``"python (compiled declined: <reason>)"``. The supported set is listed in
docs/compiled_core.md.

**State.** While the core runs ticks it owns the EE admittance and anti-windup state;
:meth:`CompiledTick.release` writes it back into the :class:`EEAdmittance` and the
controller (on a decline, a reset, a live config change), :meth:`CompiledTick.acquire` reads
it from them before the next compiled tick. The goal and the latched rotation stay Python's.
"""

from __future__ import annotations

from dataclasses import MISSING, fields
from time import perf_counter
from typing import Any

import numpy as np

from wbc.compiled.loader import load_core
from wbc.controller.command import Command
from wbc.solvers.result import SafetyResult

#: The output buffer's m-vectors, in order (``src/wbc_core/tick.cpp``, stage "outputs").
OUTPUT_VECTORS = (
    "velocity",
    "damping",
    "intention_damping",
    "reference_damping",
    "critical_damping",
    "stability_damping",
    "stiffness",
    "human_stiffness",
    "frontier_stiffness",
    "goal_error",
    "delta",
)
#: ``TickFlags`` and ``TickCode`` of ``src/wbc_core/tick.hpp``.
AUTONOMOUS, HAS_TASK, GOAL_ROTATION, LATCH = 1, 2, 4, 8
TICK_OK = 0
#: Solver options the one-call tick reads from the built solver itself.
SUPPORTED_OPTIONS = frozenset({"adaptive_damping", "rcond", "constraint_tol"})
EQ47_NOTE = "no contact: Eq. 47, q̇ = J^I ṗ_o"
STOP_NOTE = "no finite command: stopped (zero velocity)"
_EMPTY = np.zeros(0)


def config_decline(controller: Any, solver_given: bool) -> str | None:
    """The first feature of the controller's config the compiled tick does not run."""
    cfg = controller.config
    if cfg.method != "kkt":
        return f"method {cfg.method}"
    if cfg.power_force_limiting is not None:
        return "power-and-force limiting"
    if solver_given:
        return "a given solver"
    unknown = sorted(set(cfg.solver_options) - SUPPORTED_OPTIONS)
    if unknown:
        return f"solver option {unknown[0]}"
    return None


def tick_params(controller: Any, windup_tolerance: float) -> dict[str, Any]:
    """The constants of ``_wbc_core.Tick`` for ``controller`` (read from its built parts)."""
    robot, ee, cfg = controller.robot, controller._ee, controller.config
    p = ee.parameters
    m = p.mass.size
    bounds = controller._bounds
    solver = controller.solver
    adaptive = solver.adaptive_damping
    enabled = adaptive is not None and adaptive.enabled
    shown, tank = ee._shown, ee._tank
    zeros = np.zeros(m)
    return {
        "ee_frame": int(robot._ee_frame_id),
        "rows": [int(a) for a in robot._axes],
        "held": list(controller._held_list),
        "planar": robot.kind == "planar",
        "period": float(p.period),
        "mass": p.mass,
        "nominal_damping": p.nominal_damping,
        "intention_gain": p.intention_gain,
        "min_damping": p.min_damping,
        "max_damping": p.max_damping,
        "stiffness_min": ee._human._lower,
        "stiffness_max": ee._human._upper,
        "stiffness_initial": ee._human._initial,
        "group_axes": [[int(i) for i in g.axes] for g in p.groups],
        "stiffness_cap": ee._stiffness.cap,
        "stiffness_numerator": ee._stiffness._numerator,
        "zeta": float(ee._stiffness.zeta),
        "euler": bool(p.euler),
        "rate_beta": float(ee._rate._beta),
        "forgetting": float(ee._human._lambda),
        "covariance_limit": float(ee._human._p_max),
        "has_max_rise": ee._human._max_rise is not None,
        "max_rise": float(ee._human._max_rise or 0.0),
        "stability": bool(p.stability),
        "stability_margin": float(p.stability_margin),
        "per_axis_switch": bool(p.per_axis_switch),
        "tables": [
            ([int(i) for i in axes], table.log_stiffness, table.log_damping)
            for axes, table in ee._tables
        ],
        "has_shown": shown is not None,
        "shown_resolution": zeros if shown is None else shown._resolution,
        "shown_ceiling": zeros if shown is None else shown._ceiling,
        "shown_release": 0.0 if shown is None else float(shown._release),
        "has_tank": tank is not None,
        "tank_capacity": 0.0 if tank is None else float(tank.capacity),
        "tank_refill": 0.0 if tank is None else float(tank.refill),
        "tank_ceiling": np.broadcast_to(ee._tank_stiffness._ceiling, (m,)).astype(float),
        "tank_release": float(ee._tank_stiffness._release),
        "has_resume_gap": p.resume_gap is not None,
        "resume_gap": float(p.resume_gap or 0.0),
        "force_limit": float(cfg.contact_safety.force_limit),
        "joint_limits": bool(cfg.joint_limits),
        "vel_lo": bounds._vel_lo,
        "vel_hi": bounds._vel_hi,
        "pos_lo": bounds._pos_lo,
        "pos_hi": bounds._pos_hi,
        "recovery": float(bounds._recovery),
        "regularization": float(controller._solve_settings.regularization),
        "rcond": float(solver.rcond),
        "damping_threshold": float(adaptive.threshold) if enabled else 0.0,
        "damping_max": float(adaptive.max_damping) if enabled else 0.0,
        "windup_tolerance": float(windup_tolerance),
    }


class CompiledTick:
    """The controller's one-call tick: its core object, who owns the state, the last path.

    Build it with :meth:`build` (``None`` where the config declines, see
    :func:`config_decline`).
    """

    def __init__(self, controller: Any, windup_tolerance: float) -> None:
        core: Any = load_core()
        robot = controller.robot
        self._core = core.Tick(robot._kinematics, tick_params(controller, windup_tolerance))
        self._m, self._n = robot.m, robot.nv
        self._planar = robot.kind == "planar"
        self._priority = controller.config.priority
        self._has_tank = controller._ee._tank is not None
        self._size = self._core.output_size
        self.owned = False  # the core holds the current state (else the Python objects do)
        #: The last compiled tick's solve path: True if the direct path answered.
        self.direct = False
        self._target: object = None
        self._goal: Any = None

    # ------------------------------------------------------------------ state
    def acquire(self, controller: Any) -> None:
        """Read the state from the Python objects (before a compiled tick)."""
        ee = controller._ee
        m, n = self._m, self._n
        zeros = np.zeros(m)
        shown, tank = ee._shown, ee._tank
        previous = None if shown is None else shown._previous
        last, windup = controller._last_command, controller._windup
        parts = [
            ee._velocity,
            ee._position,
            ee._rate.rate,
            ee._rate._previous,
            ee._human.estimate,
            ee._human._P,
            ee._human._prev_p,
            ee._human._prev_f,
            zeros if shown is None else shown.held,
            zeros if previous is None else previous[0],
            zeros if previous is None else previous[1],
            zeros if shown is None else shown._informative.astype(float),
            ee._tank_stiffness.assumed,
            ee._previous_damping,
            ee._sent,
            ee._c_vi,
            zeros if windup is None else windup[0],
            zeros if windup is None else windup[1],
            np.zeros(n) if last is None else last,
            [
                float(ee._rate._primed),
                float(ee._human._primed),
                float(previous is not None),
                0.0 if tank is None else float(tank.energy),
                float(last is not None),
                float(windup is not None),
            ],
        ]
        self._core.set_state(np.concatenate([np.asarray(x, dtype=float) for x in parts]))
        self.owned = True

    def release(self, controller: Any) -> None:
        """Write the core's state back into the Python objects (the Python tick runs next)."""
        if not self.owned:
            return
        self.owned = False
        state = self._core.state()
        m, n = self._m, self._n
        v = [state[i * m : (i + 1) * m].copy() for i in range(18)]
        last = state[18 * m : 18 * m + n].copy()
        flags = state[18 * m + n :]
        ee = controller._ee
        ee._velocity, ee._position = v[0], v[1]
        ee._rate.restore((v[2], v[3], bool(flags[0])))
        ee._human.restore((v[4], v[5], v[6], v[7], bool(flags[1])))
        if ee._shown is not None:
            previous = (v[9], v[10]) if flags[2] else None
            ee._shown.restore((v[8], previous, v[11] != 0.0))
        if ee._tank is not None:
            ee._tank.restore(float(flags[3]))
            ee._tank_stiffness.assumed = v[12]
        ee._previous_damping, ee._sent = v[13], v[14]
        ee._c_vi[:] = v[15]
        ee._critical_key = None
        ee._saved = ee.snapshot()
        controller._last_command = last if flags[4] else None
        controller._windup = (v[16], v[17]) if flags[5] else None

    def velocity_state(self) -> np.ndarray:
        """The EE velocity state ``ṗ`` held by the core (copy)."""
        return self._core.state()[: self._m].copy()

    # ------------------------------------------------------------------ tick
    def decline(self, contacts: object, contact_set: Any) -> str | None:
        """The first feature of this tick the core does not run (``None``: it runs it)."""
        if contacts:
            return "contacts"
        if not contact_set.idle:
            return "contact set active"
        return None

    def goal(self, controller: Any, target: object) -> Any:
        """The parsed target, re-parsed only when it changed (the same checks as Python's)."""
        if target is self._target and self._goal is not None and _same_target(target, self._goal):
            return self._goal
        goal = controller._inputs.goal(target)
        self._target, self._goal = target, goal
        return goal

    def step(
        self,
        controller: Any,
        q: np.ndarray,
        qdot: np.ndarray,
        force: np.ndarray,
        mode: str,
        target: object,
        task: np.ndarray | None,
    ) -> Command | None:
        """One compiled tick, or ``None`` if it declined before acting (bad or non-finite
        input: the Python tick then raises its error)."""
        start = perf_counter()
        autonomous = mode == "autonomous"
        goal = None
        if autonomous or target is not None:
            try:
                goal = self.goal(controller, target)
            except ValueError:
                return None  # the Python tick checks the inputs in order, and raises
        flags = AUTONOMOUS if autonomous else 0
        position, rotation = _EMPTY, _EMPTY
        latch = False
        if autonomous:
            position = goal.position
            if self._m == 6:
                previous, latched = controller._goal, controller._latched
                same = goal is previous or goal.same_as(previous)
                latch = goal.rotation is None and not (same and latched is not None)
                if latch:
                    flags |= LATCH
                else:
                    flags |= GOAL_ROTATION
                    held = goal.rotation if goal.rotation is not None else latched
                    rotation = np.ascontiguousarray(held, dtype=float).reshape(-1)
        if task is not None:
            flags |= HAS_TASK
        if not self.owned:
            self.acquire(controller)
        out = np.empty(self._size)
        code = self._core.step(
            q, qdot, force, flags, position, rotation, _EMPTY if task is None else task, out
        )
        if code != TICK_OK:
            return None
        robot = controller.robot
        robot.__dict__["_q"] = q.copy()
        robot.__dict__["_data_stale"] = True
        m, n = self._m, self._n
        s = n + 11 * m  # the scalars follow the vectors
        if autonomous:
            controller._goal = goal
            if latch:
                controller._latched = out[s + 11 : s + 20].reshape(3, 3)
        return self._command(out, mode, autonomous, start)

    def _command(self, out: np.ndarray, mode: str, autonomous: bool, start: float) -> Command:
        m, n = self._m, self._n
        s = n + 11 * m
        tank, alpha, kind, bound, residual, stopped, direct, limited, fault, scalar, relaxed = out[
            s : s + 11
        ].tolist()
        self.direct = bool(direct)
        notes = [EQ47_NOTE]
        status, method = "solved", "kkt"
        if kind == 1.0:
            notes.append(f"command scaled by {alpha:.6g} into the velocity bounds")
        elif kind == 2.0:
            notes.append("bounds exclude zero velocity: command clipped")
        if kind and alpha < 1.0:
            status = "scaled"
        if stopped:
            method, status = "stop", "stopped"
            notes.append(STOP_NOTE)
        level = "recovery" if relaxed else ""
        if level and status != "stopped":
            status = "recovery_relaxed"
        qdot = out[:n]
        # The frozen dataclasses filled field by field (their __init__ costs ~5 µs each):
        # every field is given, so the objects equal those their constructors would build.
        result = _frozen(
            SafetyResult,
            _RESULT_DEFAULTS,
            qdot=qdot,
            method=method,
            status=status,
            task_residual=residual,
            solve_time=perf_counter() - start,
            fallback=bool(stopped),
            message="; ".join(notes),
            priority=self._priority,
            bound_violation=bound,
            relaxed_level=level,
        )
        vec = list(out[n : n + 11 * m].reshape(11, m))  # row views, one per vector
        return _frozen(
            Command,
            _COMMAND_DEFAULTS,
            qdot=qdot,
            mode=mode,
            ee_velocity=vec[0],
            heaviside=int(autonomous),
            delta=int(vec[10][0]) if scalar else vec[10].astype(int),
            damping=vec[1],
            intention_damping=vec[2],
            reference_damping=vec[3],
            critical_damping=vec[4],
            stability_damping=vec[5],
            stiffness=vec[6],
            human_stiffness=vec[7],
            goal_error=vec[9],
            solve=result,
            sensor_faults=("ee_force",) if fault else (),
            ee_held=bool(fault),
            ee_state_limited=bool(limited),
            tank_energy=np.full(m, tank) if self._has_tank else None,
            frontier_stiffness=vec[8],
        )


#: The fields a compiled tick's result and command share with every such tick.
_RESULT_DEFAULTS = {f.name: f.default for f in fields(SafetyResult) if f.default is not MISSING} | {
    "requested_method": "kkt",
    "contact_residual": 0.0,
    "contact_rank": 0,
    "rank_deficient": False,
    "iterations": None,
}
_COMMAND_DEFAULTS = {f.name: f.default for f in fields(Command) if f.default is not MISSING} | {
    "contacts": (),
    "backend": "compiled",
}


def _frozen(cls: type, defaults: dict[str, Any], **values: Any) -> Any:
    """An instance of the frozen dataclass ``cls`` with every field set, without __init__."""
    obj = object.__new__(cls)
    obj.__dict__.update(defaults)
    obj.__dict__.update(values)
    return obj


def _same_target(target: object, goal: Any) -> bool:
    """``target`` still holds the values ``goal`` was parsed from (it may be mutated)."""
    if isinstance(target, np.ndarray):
        return target.shape == goal.position.shape and bool((target == goal.position).all())
    translation = getattr(target, "translation", None)
    if translation is None:
        return False
    if not (translation == goal.position).all():
        return False
    return goal.rotation is None or bool((target.rotation == goal.rotation).all())


def declined_label(reason: str) -> str:
    """``Command.backend`` of a tick the compiled core declined."""
    return f"python (compiled declined: {reason})"
