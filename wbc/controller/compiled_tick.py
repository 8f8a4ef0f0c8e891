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

from time import perf_counter
from typing import Any

import numpy as np
import pinocchio as pin

from wbc.compiled.loader import load_core
from wbc.compiled.tick_setup import config_decline, tick_params
from wbc.controller.command import Command
from wbc.controller.compiled_command import tick_command
from wbc.controller.compiled_contact import (
    contact_vector,
    restore_contact,
    steady_contact,
)
from wbc.controller.compiled_qp import QP_DECLINE_REASONS, qp_setup
from wbc.controller.inputs import MODES

__all__ = ["CompiledTick", "config_decline", "declined_label", "run_compiled"]

#: ``TickFlags`` and ``TickCode`` of ``src/wbc_core/tick.hpp``.
AUTONOMOUS, HAS_TASK, GOAL_ROTATION, LATCH, CONTACT = 1, 2, 4, 8, 16
TICK_OK = 0
#: Why the core declined a contact tick (``TICK_CONTACT_*``).
DECLINE_REASONS = {
    3: "contact sensor fault",
    4: "quiet contact",
    5: "kkt null-space path",
    6: "priority levels",
    **QP_DECLINE_REASONS,
}
_EMPTY = np.zeros(0)
#: ``Command.backend`` of a one-call tick that solved on every joint although the robot's
#: chain leaves joints out (``Tick.reduced``, ``ChainDecline`` of src/wbc_core/tick.hpp).
FULL_SOLVE = {
    -1: "compiled (full solve: a bound acts off the chain)",
    -2: "compiled (full solve: the chain has fewer than m + K joints)",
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
        self._k = controller._contact_set._axes.size
        self._method, self._free_qp = qp_setup(self._core, controller)
        self._contact: Any = None  # this tick's steady contact report (decline sets it)
        self.reason = ""  # why the core declined the last tick it was given
        self._size = self._core.output_size
        self._chained = bool(self._core.has_chain)  # the core may solve on the chain
        self.owned = False  # the core holds the current state (else the Python objects do)
        #: The last compiled tick's solve path: True if the direct path answered.
        self.direct = False
        self._target: object = None
        self._goal: Any = None
        self._values: bytes | None = None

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
            contact_vector(controller, self._k),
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
        restore_contact(controller, flags[6:], self._k)

    def velocity_state(self) -> np.ndarray:
        """The EE velocity state ``ṗ`` held by the core (copy)."""
        return self._core.state()[: self._m].copy()

    # ------------------------------------------------------------------ tick
    def decline(self, controller: Any, contacts: object) -> str | None:
        """The first feature of this tick the core does not run (``None``: it runs it)."""
        self._contact = None
        if not isinstance(contacts, (tuple, list)):
            # A single Contact, an iterator, or a wrong type (``0``, ``None``: falsy, so
            # they looked like "no contact" and ran): Python's checks parse or reject them.
            return "contacts not a list or tuple"
        if contacts:
            steady = steady_contact(controller, contacts)
            if isinstance(steady, str):
                return steady
            self._contact = steady[0]
            return None
        if not controller._contact_set.idle:
            return "contact set active"
        return None

    def goal(self, controller: Any, target: object) -> Any:
        """The parsed target, re-parsed only when it changed (the same checks as Python's):
        the same object still holding the same bytes (a target may be mutated in place)."""
        values = _target_bytes(target)
        if target is self._target and values is not None and values == self._values:
            return self._goal
        goal = controller._inputs.goal(target)
        self._target, self._goal, self._values = target, goal, values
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
        goal: Any = None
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
        contact = self._contact
        reported = _EMPTY
        if contact is not None:
            flags |= CONTACT
            reported = np.concatenate((contact.force, contact.point))
        if not self.owned:
            self.acquire(controller)
        out = np.empty(self._size)
        task_vector = _EMPTY if task is None else task
        code = self._core.step(
            q, qdot, force, flags, position, rotation, task_vector, reported, out
        )
        if code != TICK_OK:
            self.reason = DECLINE_REASONS.get(code, "input checks")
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
        steady = None
        if contact is not None:
            link = controller._contact_set._active[0].link
            steady = (controller._contact_set._axis_tuple, self._k, link)
        qp = self._free_qp or (contact is not None and self._method != "kkt")
        command, self.direct = tick_command(
            out, (n, m), mode, self._priority, self._has_tank, start, steady, (self._method, qp)
        )
        if self._chained and self._core.reduced < 0:  # solved on every joint: say why
            command.__dict__["backend"] = FULL_SOLVE[self._core.reduced]
        return command


def _target_bytes(target: Any) -> bytes | None:
    """The values a target holds, as bytes (``None``: a kind not cached, parsed every tick)."""
    if type(target) is np.ndarray:
        return target.tobytes() + str((target.dtype, target.shape)).encode()
    if type(target) is pin.SE3:
        return target.homogeneous.tobytes()
    return None


def declined_label(reason: str) -> str:
    """``Command.backend`` of a tick the compiled core declined."""
    return f"python (compiled declined: {reason})"


def run_compiled(
    controller: Any,
    fast: CompiledTick,
    inputs: tuple[Any, Any, Any, Any, str, object, Any],
) -> tuple[Command | None, str]:
    """The one-call tick on ``step``'s inputs, or ``(None, reason)`` where it declined (before
    acting; the state is then back in the Python objects, and the Python tick runs, raising
    its error on a bad input)."""
    q, qdot, ee_force, contacts, mode, target, task = inputs
    reason = fast.decline(controller, contacts)
    if reason is None:
        fast.reason = "input checks"
        command = _checked_step(controller, fast, q, qdot, ee_force, mode, target, task)
        if command is not None:
            return command, ""
        reason = fast.reason
    fast.release(controller)
    return None, reason


def _checked_step(
    controller: Any,
    fast: CompiledTick,
    q: Any,
    qdot: Any,
    ee_force: Any,
    mode: str,
    target: object,
    task: Any,
) -> Command | None:
    """:meth:`CompiledTick.step` on float vectors; other vector-likes pass Python's checks
    first (in Python's order, so that a bad one raises Python's error)."""
    if mode not in MODES or (mode == "autonomous" and target is None):
        return None  # Python's checks raise
    n, vector = controller._n, controller._inputs.vector
    if not (type(q) is np.ndarray and q.dtype == np.float64 and q.shape == (n,)):
        q = vector(q, "q", n)
    if not (type(qdot) is np.ndarray and qdot.dtype == np.float64 and qdot.shape == (n,)):
        qdot = vector(qdot, "qdot", n)
    force = controller._zeros if ee_force is None else ee_force
    if not (type(force) is np.ndarray and force.dtype == np.float64):
        force = vector(force, "ee_force")
    if task is not None:
        task = vector(task, "task_velocity")
    return fast.step(controller, q, qdot, force, mode, target, task)
