"""Which configuration fields may change between ticks, and the checked new configuration.

:meth:`wbc.UnifiedController.update_config` changes gains without losing the controller's
state. Only :data:`LIVE_FIELDS` and, of ``cooperative``, :data:`LIVE_COOPERATIVE_FIELDS` may
change: the others define the solver, the discretisation, the filters, the ``k_h``
estimator or the stability tables, whose state would not mean the same under new values.
The new controller is built aside and takes over the old one's robot view
(:func:`adopt_robot_view`) and state.
"""

from __future__ import annotations

from dataclasses import fields, replace
from typing import Any

from wbc.controller.config import ControllerConfig
from wbc.errors import ConfigError
from wbc.robot import Robot

#: Fields :meth:`~wbc.UnifiedController.update_config` changes live (the state is kept).
LIVE_FIELDS = (
    "v_max",
    "omega_max",
    "zeta",
    "cap_distance",
    "angular_cap_distance",
    "contact_mass",
    "contact_damping",
    "react_to_contacts",
    "joint_limits",
    "contact_release",
)
#: Fields of ``cooperative`` that change live.
LIVE_COOPERATIVE_FIELDS = (
    "nominal_damping",
    "min_damping",
    "max_damping",
    "intention_gain",
    "stability",
    "stability_margin",
    "per_axis_switch",
)


def live_config(
    current: ControllerConfig, config: ControllerConfig | None, changes: dict[str, Any]
) -> ControllerConfig:
    """The new configuration: a whole ``config`` or ``current`` with ``changes`` merged.

    ``cooperative`` and ``contact_release`` given as dicts merge into the current ones.

    Raises:
        ValueError: an invalid value (naming the field), an unknown field, both a config and
            changes, or a field that cannot change live.
    """
    if config is None:
        coop = changes.get("cooperative")
        if isinstance(coop, dict):
            changes["cooperative"] = replace(current.cooperative, **coop)
        release = changes.get("contact_release")
        if isinstance(release, dict):
            changes["contact_release"] = replace(current.contact_release, **release)
        unknown = sorted(set(changes) - {f.name for f in fields(ControllerConfig)})
        if unknown:
            raise ConfigError(f"unknown field {unknown[0]} in ControllerConfig")
        new = replace(current, **changes)  # validates every field
    elif isinstance(config, ControllerConfig):
        if changes:
            raise ConfigError("give either a config or the fields to change, not both")
        new = config
    else:
        raise ConfigError(f"config must be a ControllerConfig, got {type(config).__name__}")
    fixed = [
        f.name
        for f in fields(ControllerConfig)
        if f.name not in LIVE_FIELDS
        and f.name != "cooperative"
        and getattr(new, f.name) != getattr(current, f.name)
    ]
    fixed += [
        f"cooperative.{f.name}"
        for f in fields(type(new.cooperative))
        if f.name not in LIVE_COOPERATIVE_FIELDS
        and getattr(new.cooperative, f.name) != getattr(current.cooperative, f.name)
    ]
    if fixed:
        raise ConfigError(
            f"{', '.join(fixed)} cannot change live (the controller's state "
            "depends on it): build a new UnifiedController"
        )
    return new


def adopt_robot_view(controller: Any, view: Robot) -> None:
    """Make ``controller`` and each of its parts read ``view`` instead of the robot view it
    made for itself (one attribute level deep; a part holding the view deeper takes it over
    in its own ``continue_from``, as the contact set's geometry does)."""
    own = controller.robot
    controller.robot = view
    for part in list(vars(controller).values()):
        for key, value in list(getattr(part, "__dict__", {}).items()):
            if value is own:
                setattr(part, key, view)
