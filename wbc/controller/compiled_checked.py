"""The checked path of the one-call tick: every input checked in Python, then the core.

:func:`checked_step` is what ``CompiledTick.run`` (:mod:`wbc.controller.compiled_tick`) does
on a tick whose structure differs from the last core tick's (the first tick, a new target, a
new mode, a contact's first tick in the core, a given ``ṗ_o``), or that the lane could not
take: the type checks of the vectors (in the Python tick's order, so a bad one raises its
error there), the goal (parsed once per target, :func:`goal`), the goal's rotation or the
latch, the core call, and the ``Command``. After a core tick without a given ``ṗ_o`` it sets
the lane (:func:`set_lane`): what the next tick of the same structure passes the core.
"""

from __future__ import annotations

from time import perf_counter
from typing import Any

import numpy as np
import pinocchio as pin

from wbc.controller.command import Command
from wbc.controller.compiled_command import tick_command
from wbc.controller.compiled_qp import QP_DECLINE_REASONS
from wbc.controller.inputs import MODES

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
EMPTY = np.zeros(0)
#: ``Command.backend`` of a one-call tick that solved on every joint although the robot's
#: chain leaves joints out (``Tick.reduced``, ``ChainDecline`` of src/wbc_core/tick.hpp).
FULL_SOLVE = {
    -1: "compiled (full solve: a bound acts off the chain)",
    -2: "compiled (full solve: the chain has fewer than m + K joints)",
}


def checked_step(
    controller: Any,
    fast: Any,
    q: Any,
    qdot: Any,
    ee_force: Any,
    mode: str,
    target: object,
    task: Any,
) -> Command | None:
    """:func:`core_step` on float vectors; other vector-likes pass Python's checks first (in
    Python's order, so that a bad one raises Python's error)."""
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
    return core_step(controller, fast, q, qdot, force, mode, target, task)


def goal(fast: Any, controller: Any, target: object) -> Any:
    """The parsed target, re-parsed only when it changed (the same checks as Python's): the
    same object still holding the same values (a target may be mutated in place)."""
    key = target_key(target)
    if target is fast._target and key is not None and key == fast._key:
        return fast._goal
    parsed = controller._inputs.goal(target)
    fast._target, fast._goal, fast._key = target, parsed, key
    return parsed


def target_key(target: Any) -> object:
    """The values a target holds (``None``: a kind not cached, parsed every tick)."""
    if type(target) is np.ndarray:
        return (target.dtype, target.shape, target.tobytes())
    if type(target) is pin.SE3:
        return target.homogeneous.tobytes()
    return None


def core_step(
    controller: Any,
    fast: Any,
    q: np.ndarray,
    qdot: np.ndarray,
    force: np.ndarray,
    mode: str,
    target: object,
    task: np.ndarray | None,
) -> Command | None:
    """One compiled tick, or ``None`` if it declined before acting (bad or non-finite input:
    the Python tick then raises its error; ``fast.reason`` says why)."""
    start = perf_counter()
    autonomous = mode == "autonomous"
    parsed: Any = None
    if autonomous or target is not None:
        try:
            parsed = goal(fast, controller, target)
        except ValueError:
            return None  # the Python tick checks the inputs in order, and raises
    flags = AUTONOMOUS if autonomous else 0
    position, rotation = EMPTY, EMPTY
    latch = False
    if autonomous:
        position = parsed.position
        if fast._m == 6:
            previous, latched = controller._goal, controller._latched
            same = parsed is previous or parsed.same_as(previous)
            latch = parsed.rotation is None and not (same and latched is not None)
            if latch:
                flags |= LATCH
            else:
                flags |= GOAL_ROTATION
                held = parsed.rotation if parsed.rotation is not None else latched
                rotation = np.ascontiguousarray(held, dtype=float).reshape(-1)
    if task is not None:
        flags |= HAS_TASK
    contact = fast._contact
    contact_force = contact_point = EMPTY
    if contact is not None:
        flags |= CONTACT
        contact_force, contact_point = contact.force, contact.point
    if not fast.owned:
        fast.acquire(controller)
    out = np.empty(fast._size)
    given = EMPTY if task is None else task
    arrays = [q, qdot, force, contact_force, contact_point]
    try:
        code = fast._step(*arrays[:3], flags, position, rotation, given, *arrays[3:], out)
    except TypeError:  # a strided view: the core takes contiguous float64 arrays
        arrays = [np.ascontiguousarray(a, dtype=float) for a in arrays]
        code = fast._step(*arrays[:3], flags, position, rotation, given, *arrays[3:], out)
    if code != TICK_OK:
        fast.reason = DECLINE_REASONS.get(code, "input checks")
        return None
    robot = controller.robot
    robot.__dict__["_q"] = q.copy()
    robot.__dict__["_data_stale"] = True
    fast._out = out
    m, n = fast._m, fast._n
    s = n + 11 * m  # the scalars follow the vectors
    if autonomous:
        controller._goal = parsed
        if latch:
            controller._latched = out[s + 11 : s + 20].reshape(3, 3)
    steady = None
    if contact is not None:
        link = controller._contact_set._active[0].link
        steady = (controller._contact_set._axis_tuple, fast._k, link)
    qp = fast._free_qp or (steady is not None and fast._method != "kkt")  # the QP ran
    lazy = ((n, m), mode, fast._priority, fast._has_tank, steady, (fast._method, qp))
    if task is None:
        set_lane(fast, controller, mode, target, parsed, flags & ~CONTACT, contact, lazy)
    command = tick_command(out, mode, lazy, perf_counter() - start)
    if fast._chained and fast._core.reduced < 0:  # solved on every joint: say why
        command.__dict__["backend"] = FULL_SOLVE[fast._core.reduced]
    return command


def set_lane(
    fast: Any,
    controller: Any,
    mode: str,
    target: object,
    parsed: Any,
    flags: int,
    contact: Any,
    lazy: tuple[Any, ...],
) -> None:
    """What the next tick of the same structure passes the core: the goal as this tick left
    it (a latched rotation is then the goal's), and the contact's link (``None``: free
    motion). A target of a kind not cached (a list) sets no lane."""
    if flags & LATCH:
        flags = flags & ~LATCH | GOAL_ROTATION
        rotation = np.ascontiguousarray(controller._latched).reshape(-1)
    elif flags & GOAL_ROTATION:
        held = parsed.rotation if parsed.rotation is not None else controller._latched
        rotation = np.ascontiguousarray(held, dtype=float).reshape(-1)
    else:
        rotation = EMPTY
    key = fast._key if target is not None else None
    if key is None and target is not None:
        fast._lane = None  # a target of a kind not cached (a list): parsed every tick
        return
    fast._lane = (
        target,
        mode,
        key,
        None if contact is None else contact.link,
        flags if contact is None else flags | CONTACT,
        parsed.position if flags & AUTONOMOUS else EMPTY,
        rotation,
        int(mode == "autonomous"),
        lazy,
        controller.robot.__dict__,
    )
