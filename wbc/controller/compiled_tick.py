"""The control tick in one compiled call, where it covers the tick; the Python tick elsewhere.

``_wbc_core.Tick`` (``src/wbc_core/tick.cpp``) runs stages 2–6 of
:meth:`wbc.UnifiedController.step` in one call for the **free-motion kkt tick**: the
kinematics, the goal error, the EE admittance of Eqs. 44–46 with the Eq. 6 switch (force-rate
filter, ``k_h`` estimate, held contact stiffness, energy tank, frontier table, Eq. 16's
stiffness, resume gap, exact ZOH or Euler step, anti-windup), the joint bounds and Eq. 47
(adaptive damping, the direct path else the SVD, the scaling into the bounds), and one steady
contact. The core checks the arrays (shape, finiteness, magnitude) and declines a bad one;
Python keeps the rest: the decline checks, the goal (parsed once per target), and the
:class:`~wbc.controller.command.Command` built from the core's output buffer.

**The lane** (:meth:`CompiledTick.run`). A tick with the structure of the last core tick
(the same mode, the same target object holding the same values, no given ``ṗ_o``, the same
steady contact or none) passes its arrays straight to the core: none of those checks can
then come out differently, since only a tick can change what they read, and the core checks
the rest. Any other tick, and any tick the core declines, takes the checked path
(:mod:`wbc.controller.compiled_checked`), which declines in the same way as before.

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

from wbc.compiled.loader import load_core
from wbc.compiled.tick_setup import config_decline, tick_params
from wbc.contact import Contact
from wbc.controller.command import Command
from wbc.controller.compiled_checked import (
    DECLINE_REASONS,
    EMPTY,
    FULL_SOLVE,
    TICK_OK,
    checked_step,
    target_key,
)
from wbc.controller.compiled_command import CompiledCommand
from wbc.controller.compiled_contact import steady_contact
from wbc.controller.compiled_qp import qp_setup
from wbc.controller.compiled_state import restore_state, state_vector

__all__ = ["DECLINE_REASONS", "FULL_SOLVE", "CompiledTick", "config_decline", "declined_label"]

_new = object.__new__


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
        self._method, self._free_qp = qp_setup(self._core, controller)  # compiled_qp
        self._contact: Any = None  # this tick's steady contact report (decline sets it)
        self.reason = ""  # why the core declined the last tick it was given
        self._size = self._core.output_size
        self._chained = bool(self._core.has_chain)  # the core may solve on the chain
        self._owned = False  # the core holds the current state (else the Python objects do)
        self._step = self._core.step
        self._zeros = controller._zeros
        self._out: np.ndarray | None = None  # the last compiled tick's output
        self._target: object = None
        self._goal: Any = None
        self._key: object = None
        # The lane (run): what the next tick of the last core tick's structure passes the
        # core, None where it takes the checked path (compiled_checked.set_lane sets it after
        # a core tick): (target, mode, target_key, the steady contact's link or None, flags,
        # goal position, goal rotation, heaviside, the Command's lazy part, robot.__dict__).
        self._lane: tuple[Any, ...] | None = None

    @property
    def owned(self) -> bool:
        """The core holds the current state (else the Python objects do)."""
        return self._owned

    @owned.setter
    def owned(self, value: bool) -> None:
        self._owned = value
        if not value:  # reset, release: the Python objects' state, checked again
            self._lane = None

    # ------------------------------------------------------------------ state
    def acquire(self, controller: Any) -> None:
        """Read the state from the Python objects (before a compiled tick)."""
        self._core.set_state(state_vector(controller, self._m, self._n, self._k))
        self.owned = True

    def release(self, controller: Any) -> None:
        """Write the core's state back into the Python objects (the Python tick runs next)."""
        if not self.owned:
            return
        self.owned = False
        restore_state(controller, self._core.state(), self._m, self._n, self._k)

    def velocity_state(self) -> np.ndarray:
        """The EE velocity state ``ṗ`` held by the core (copy)."""
        return self._core.state()[: self._m].copy()

    # ------------------------------------------------------------------ tick
    def run(
        self,
        controller: Any,
        q: Any,
        qdot: Any,
        ee_force: Any,
        contacts: object,
        mode: str,
        target: object,
        task: Any,
    ) -> Command | None:
        """The one-call tick on ``step``'s inputs, or ``None`` where it declined (before
        acting; the state is then back in the Python objects, :attr:`reason` says why, and
        the Python tick runs, raising its error on a bad input).

        **The lane.** After a core tick, the next one with the same structure (the same
        mode, the same target object holding the same values, no ``task_velocity``, and the
        same steady contact or none) skips every Python check: the core checks the arrays
        (shape, finiteness, magnitude) and declines what it does not run, and this tick
        then takes the checked path below, which declines in the same way."""
        lane = self._lane
        if lane is not None and task is None:
            goal, goal_mode, key, link, flags, position, rotation, heaviside, lazy, robot = lane
            if (
                target is goal
                and type(mode) is str
                and mode == goal_mode
                and (target is None or target_key(target) == key)
            ):
                start = perf_counter()
                if link is None:  # free motion: no contact reported
                    if not (type(contacts) is tuple or type(contacts) is list) or contacts:
                        return self._run_checked(
                            controller, q, qdot, ee_force, contacts, mode, target
                        )
                    contact_force = contact_point = EMPTY
                else:  # the same steady contact: one report, with a point, on its link
                    if (
                        not (type(contacts) is tuple or type(contacts) is list)
                        or len(contacts) != 1
                    ):
                        return self._run_checked(
                            controller, q, qdot, ee_force, contacts, mode, target
                        )
                    contact = contacts[0]
                    if (
                        type(contact) is not Contact
                        or contact.point is None
                        or contact.link != link
                    ):
                        return self._run_checked(
                            controller, q, qdot, ee_force, contacts, mode, target
                        )
                    contact_force, contact_point = contact.force, contact.point
                out = np.empty(self._size)
                try:
                    code = self._step(
                        q,
                        qdot,
                        self._zeros if ee_force is None else ee_force,
                        flags,
                        position,
                        rotation,
                        EMPTY,
                        contact_force,
                        contact_point,
                        out,
                    )
                except TypeError:  # not float64 contiguous arrays: the checked path converts
                    code = -1
                if code == TICK_OK:
                    robot["_q"] = q.copy()
                    robot["_data_stale"] = True
                    self._out = out
                    command: Any = _new(CompiledCommand)
                    fields = command.__dict__
                    fields["qdot"] = out[: self._n]
                    fields["mode"] = mode
                    fields["heaviside"] = heaviside
                    fields["backend"] = "compiled"
                    fields["_lazy"] = (out, lazy, perf_counter() - start)
                    if self._chained and self._core.reduced < 0:  # solved on every joint
                        fields["backend"] = FULL_SOLVE[self._core.reduced]
                    return command
            # Declined by the core (nothing changed): the checked path decides, and declines.
        return self._run_checked(controller, q, qdot, ee_force, contacts, mode, target, task)

    def _run_checked(
        self,
        controller: Any,
        q: Any,
        qdot: Any,
        ee_force: Any,
        contacts: object,
        mode: str,
        target: object,
        task: Any = None,
    ) -> Command | None:
        """:meth:`run` with every check in Python (and the lane set after a core tick)."""
        self._lane = None
        reason = self.decline(controller, contacts)
        if reason is None:
            self.reason = "input checks"
            command = checked_step(controller, self, q, qdot, ee_force, mode, target, task)
            if command is not None:
                return command
            reason = self.reason
        self.release(controller)
        self.reason = reason
        return None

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

    @property
    def direct(self) -> bool:
        """The last compiled tick's solve path: True if the direct path answered."""
        out = self._out
        return out is not None and bool(out[self._n + 11 * self._m + 6])


def declined_label(reason: str) -> str:
    """``Command.backend`` of a tick the compiled core declined."""
    return f"python (compiled declined: {reason})"
