"""Stage 1 of the tick: the checks of every input, before any state changes.

A tick either accepts all its inputs or raises a ``ValueError`` that names the bad one, with
the controller unchanged (so a caller may catch it and keep going). The checks:

* vectors have the right shape, are finite and below :data:`MAGNITUDE_LIMIT` (no arm has
  larger values, and their squares in the RLS and the norms would overflow);
* contacts are :class:`wbc.Contact` objects on known links, one resultant per link;
* the mode is one of :data:`MODES`; autonomous mode has a valid target (:mod:`.goal`).

An EE force beyond ``contact_safety.force_limit`` is not an error but a sensor fault: the
sample is replaced by zero and reported (:attr:`TickInputs.faults`). :class:`InputChecks`
runs the whole stage.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wbc.controller.contact import Contact
from wbc.controller.goal import Goal, parse_target
from wbc.errors import InvalidInputError
from wbc.robot import Robot

#: The two modes of :meth:`wbc.UnifiedController.step` (the paper's ``H = 0`` and ``H = 1``).
MODES = ("cooperative", "autonomous")

#: Inputs beyond this magnitude (rad, m, m/s, N) are rejected: no arm has them, and squares of
#: them (RLS, norms) would overflow into a non-finite state.
MAGNITUDE_LIMIT = 1e15


@dataclass(frozen=True)
class TickInputs:
    """One tick's inputs once validated, as the later stages read them."""

    q: np.ndarray
    qdot: np.ndarray
    force: np.ndarray  # the EE force, zero after a sensor fault
    faults: tuple[str, ...]
    mode: str
    autonomous: bool
    goal: Goal | None
    task: np.ndarray | None  # ṗ_o given by the caller, else None
    reports: dict[int, Contact]  # by 1-based link index


def checked_vector(value: object, name: str, size: int) -> np.ndarray:
    """``value`` as a float vector of ``size`` finite entries below :data:`MAGNITUDE_LIMIT`."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be a {size}-vector, got {value!r}") from exc
    if arr.shape != (size,):
        raise InvalidInputError(f"{name} must have shape ({size},), got {arr.shape}")
    # One reduction accepts the usual input (NaN compares False); the errors are told apart
    # only on the way out.
    if np.abs(arr).max() <= MAGNITUDE_LIMIT:
        return arr
    if not np.isfinite(arr).all():
        raise InvalidInputError(f"{name} contains NaN or inf: {arr}")
    raise InvalidInputError(f"{name} has entries beyond ±{MAGNITUDE_LIMIT:g}: {arr}")


def contact_sequence(contacts: object) -> Sequence[Contact]:
    """A lone :class:`Contact` or any iterable of them as a tuple; ``ValueError`` otherwise."""
    if isinstance(contacts, Contact):
        return (contacts,)
    if isinstance(contacts, (str, bytes)) or not hasattr(contacts, "__iter__"):
        raise InvalidInputError(
            f"contacts must be a sequence of wbc.Contact, got {type(contacts).__name__}"
        )
    return tuple(contacts)


def resolve_contacts(
    robot: Robot, link_index: dict[int | str, int], contacts: Sequence[Contact]
) -> tuple[dict[int, Contact], dict[int | str, int]]:
    """Contacts by link index, and the link names/indices not yet in ``link_index``."""
    if isinstance(contacts, Contact):
        contacts = (contacts,)
    reports: dict[int, Contact] = {}
    new_links: dict[int | str, int] = {}
    for c in contacts:
        if not isinstance(c, Contact):
            raise InvalidInputError(f"contacts must be wbc.Contact objects, got {type(c).__name__}")
        link = link_index.get(c.link)
        if link is None:
            link = new_links[c.link] = robot.link_index(c.link)
        # Contact already checked shape and finiteness; the magnitude check is inlined so
        # that the error's name is formatted only on the way out.
        if not np.abs(c.force).max() <= MAGNITUDE_LIMIT:
            checked_vector(c.force, f"contact force on link {c.link!r}", 3)
        if c.point is not None and not np.abs(c.point).max() <= MAGNITUDE_LIMIT:
            checked_vector(c.point, f"contact point on link {c.link!r}", 3)
        if link in reports:
            raise InvalidInputError(f"link {c.link!r} reported twice: give one resultant per link")
        reports[link] = c
    return reports, new_links


class InputChecks:
    """Stage 1 of the tick: every input of :meth:`wbc.UnifiedController.step` checked.

    Args:
        robot: the controller's robot view (its sizes, link names and kinematic kind).
        force_limit: ``contact_safety.force_limit`` (N): an EE force beyond it is a fault.
    """

    def __init__(self, robot: Robot, force_limit: float) -> None:
        self.robot = robot
        self._n, self._m = robot.nv, robot.m
        self._zeros = np.zeros(robot.m)
        self._force_limit = force_limit

    def __call__(
        self,
        link_index: dict[int | str, int],
        q: object,
        qdot: object,
        ee_force: object,
        contacts: object,
        mode: str,
        target: object,
        task_velocity: object,
    ) -> TickInputs:
        """The tick's inputs, checked; only then does ``link_index`` (the controller's memo of
        link names) learn the new links."""
        if mode not in MODES:
            raise InvalidInputError(f"mode must be one of {MODES}, got {mode!r}")
        q = self.vector(q, "q", self._n)
        qdot = self.vector(qdot, "qdot", self._n)
        force = self._zeros if ee_force is None else self.vector(ee_force, "ee_force")
        faults: tuple[str, ...] = ()
        if not float(np.sqrt(force @ force)) <= self._force_limit:
            # Sensor fault: the sample is not used and the EE motion is held (ṗ_o = 0,
            # stage 3): what the EE pushes into is unknown; reported in the Command.
            force, faults = self._zeros, ("ee_force",)
        task = None if task_velocity is None else self.vector(task_velocity, "task_velocity")
        autonomous = mode == "autonomous"
        goal = self.goal(target) if autonomous or target is not None else None
        if not isinstance(contacts, (tuple, list)):
            contacts = contact_sequence(contacts)
        reports, new_links = (
            resolve_contacts(self.robot, link_index, contacts) if contacts else ({}, None)
        )
        # Every input is valid: only now may the memo learn from it.
        if new_links:
            link_index.update(new_links)
        return TickInputs(q, qdot, force, faults, mode, autonomous, goal, task, reports)

    def vector(self, value: object, name: str, size: int | None = None) -> np.ndarray:
        """:func:`checked_vector`, ``m`` entries unless ``size`` says otherwise."""
        return checked_vector(value, name, self._m if size is None else size)

    def goal(self, target: object) -> Goal:
        """:func:`~wbc.controller.goal.parse_target`, its position checked like every other
        input vector."""
        goal = parse_target(self.robot, target)
        self.vector(goal.position, "target", goal.position.size)
        return goal
