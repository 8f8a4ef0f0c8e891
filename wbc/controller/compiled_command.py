"""The :class:`~wbc.controller.command.Command` of a compiled tick, from the core's output.

``_wbc_core.Tick.step`` writes one flat buffer (``src/wbc_core/tick.cpp``, "the outputs"):
``q̇`` (n), then the m-vectors of :data:`OUTPUT_VECTORS`, then the scalars (tank energy, the
scale into the bounds and its kind, the bound violation, the task residual, stop, direct
path, anti-windup, sensor fault, scalar ``δ``, recovery level given way, the latched
rotation). :func:`tick_command` reads them into the same ``SafetyResult`` and ``Command`` the
Python tick builds (``wbc.solvers.base.SafetySolver._unconstrained`` and
``wbc.solvers.result.build_result``): the same status, method, fallback, message and relaxed
level. The ``Command`` is a :class:`CompiledCommand`, which reads its diagnostics on first
access.
"""

from __future__ import annotations

from dataclasses import MISSING, fields
from typing import Any

import numpy as np

from wbc.controller.command import Command, ContactState
from wbc.controller.compiled_contact import contact_state
from wbc.solvers.result import SafetyResult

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
EQ47_NOTE = "no contact: Eq. 47, q̇ = J^I ṗ_o"
STOP_NOTE = "no finite command: stopped (zero velocity)"


class CompiledCommand(Command):
    """The ``Command`` of a compiled tick: ``q̇``, the mode and the backend at once, every
    diagnostic read from the tick's own output buffer when one is first read.

    The same values as the constructor would store (:func:`_diagnostics`, all at once); the
    tick only skips building them, about half of its Python time, for the callers that read
    ``q̇`` alone. Equal by value to an eagerly built ``Command`` in every field.
    """


class _Diagnostic:
    """A ``Command`` field of a :class:`CompiledCommand` before its first read.

    A non-data descriptor on the class: it shadows the dataclass default (a class attribute,
    which an instance ``__getattr__`` would never get past) until the diagnostics are in the
    instance's ``__dict__``, which then takes precedence."""

    def __init__(self, name: str) -> None:
        self.name = name

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self
        state = obj.__dict__
        lazy = state.get("_lazy")
        if lazy is None:
            raise AttributeError(self.name)
        state.update(_diagnostics(*lazy))
        state["_lazy"] = None
        return state[self.name]


#: The fields a compiled tick sets at once; every other one is a :class:`_Diagnostic`.
EAGER_FIELDS = ("qdot", "mode", "heaviside", "backend")
for _field in fields(Command):
    if _field.name not in EAGER_FIELDS:
        setattr(CompiledCommand, _field.name, _Diagnostic(_field.name))


def tick_command(out: np.ndarray, mode: str, lazy: tuple[Any, ...], solve_time: float) -> Command:
    """The tick's ``Command``, its diagnostics filled on first read; ``lazy`` is
    ``((n, m), mode, priority, has_tank, contact, (method, qp))``, ``contact`` the steady
    contact's ``(axes, k, link)`` or ``None``, ``qp`` whether the method's QP ran."""
    command: Any = object.__new__(CompiledCommand)
    command.__dict__.update(
        qdot=out[: lazy[0][0]],
        mode=mode,
        heaviside=int(mode == "autonomous"),
        backend="compiled",
        _lazy=(out, lazy, solve_time),
    )
    return command


def _diagnostics(out: np.ndarray, lazy: tuple[Any, ...], solve_time: float) -> dict[str, Any]:
    """Every field of the tick's ``Command`` but ``q̇``, the mode and the backend."""
    sizes, mode, priority, has_tank, contact, solved_by = lazy
    n, m = sizes
    s = n + 11 * m
    tank, alpha, kind, bound, residual, stopped, direct, limited, fault, scalar, relaxed = out[
        s : s + 11
    ].tolist()
    method, qp = solved_by  # the method, and whether its QP ran (src/wbc_core/qp_proxsuite.cpp)
    # A contact tick took the constrained closed form, which met the levels, or the QP, whose
    # exact finish on its active set met them: no note.
    notes = [] if contact is not None or qp else [EQ47_NOTE]
    status = "solved"
    qp_fields = {"iterations": int(out[-1]), "exact_finish": "active set"} if qp else {}
    if kind == 1.0:
        notes.append(f"command scaled by {alpha:.6g} into the velocity bounds")
    elif kind == 2.0:
        notes.append("bounds exclude zero velocity: command clipped")
    if kind and alpha < 1.0:
        status = "scaled"
    if stopped:
        method, status = "stop", "stopped"
        notes.append(STOP_NOTE)
    level = {1.0: "recovery", 2.0: "contact"}.get(relaxed, "")
    if level and status != "stopped":
        status = f"{level}_relaxed"
    extra: dict[str, Any] = {}
    states: tuple[ContactState, ...] = ()
    if contact is not None:
        axes, k, link = contact
        state, contact_residual, violation = contact_state(out[s + 20 :], k, link, axes)
        states = (state,)
        rows = k
        extra = {
            "contact_residual": contact_residual,
            "feasible_contact_residual": contact_residual,
            "contact_rank": rows,
            "normal_violation": violation,
        }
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
        solve_time=solve_time,
        fallback=bool(stopped),
        message="; ".join(notes),
        priority=priority,
        bound_violation=bound,
        relaxed_level=level,
        requested_method=solved_by[0],
        **extra,
        **qp_fields,
    )
    vec = list(out[n : n + 11 * m].reshape(11, m))  # row views, one per vector
    return _COMMAND_DEFAULTS | {
        "ee_velocity": vec[0],
        "delta": int(vec[10][0]) if scalar else vec[10].astype(int),
        "damping": vec[1],
        "intention_damping": vec[2],
        "reference_damping": vec[3],
        "critical_damping": vec[4],
        "stability_damping": vec[5],
        "stiffness": vec[6],
        "human_stiffness": vec[7],
        "goal_error": vec[9],
        "solve": result,
        "sensor_faults": ("ee_force",) if fault else (),
        "ee_held": bool(fault),
        "ee_state_limited": bool(limited),
        "tank_energy": np.full(m, tank) if has_tank else None,
        "frontier_stiffness": vec[8],
        "contacts": states,
    }


#: The fields a compiled tick's result and command share with every such tick.
_RESULT_DEFAULTS = {f.name: f.default for f in fields(SafetyResult) if f.default is not MISSING} | {
    "requested_method": "kkt",
    "contact_residual": 0.0,
    "contact_rank": 0,
    "rank_deficient": False,
    "iterations": None,
}
_COMMAND_DEFAULTS = {
    f.name: f.default for f in fields(Command) if f.default is not MISSING and f.name != "backend"
}


def _frozen(cls: type, defaults: dict[str, Any], **values: Any) -> Any:
    """An instance of the frozen dataclass ``cls`` with every field set, without __init__
    (``tests/unit/compiled/test_tick.py`` checks that no field is missing)."""
    obj: Any = object.__new__(cls)
    obj.__dict__.update(defaults)
    obj.__dict__.update(values)
    return obj
