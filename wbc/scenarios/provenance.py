"""What a run was made with: the full controller configuration and the library versions.

Every run log's ``meta`` gets ``config`` (:meth:`wbc.ControllerConfig.to_dict`) and
``versions``; every ``summary.json`` gets ``provenance`` with the versions and each run's
config. ``wbc reproduce --config FILE`` sets a *base* configuration with :func:`base_config`:
a scenario builds its controllers with :func:`scenario_config`, which starts from the base
and applies the fields the experiment is about (e.g. the contact mass and damping of the
paper's Fig. 6 runs, :func:`reaction_config`); :func:`overridden` lists the file's fields a
scenario replaced.

The configs a summary lists are those of the runs made *within the scenario's reproduce*:
each ``reproduce`` is decorated with :func:`collects_runs`, which gives it a fresh list for
the call (a context variable, no module-level list), :func:`record_run` appends to it and
:func:`drain_runs` empties it into the summary. A run simulated outside any reproduce (a
test's, a user's script) is recorded in its own log's ``meta`` only, so it can never reach the
next scenario's summary.
"""

from __future__ import annotations

import functools
import platform
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import fields as dataclass_fields
from dataclasses import is_dataclass, replace
from importlib import metadata
from typing import Any, TypeVar, cast

from wbc.controller.config import ControllerConfig

#: Distributions whose versions are recorded (display name → distribution name).
LIBRARIES = {
    "numpy": "numpy",
    "scipy": "scipy",
    "pinocchio": "pin",
    "example-robot-data": "example-robot-data",
    "osqp": "osqp",
    "proxsuite": "proxsuite",
    "qpsolvers": "qpsolvers",
    "mujoco": "mujoco",
}

_BASE: ContextVar[ControllerConfig | None] = ContextVar("wbc_base_config", default=None)
_OVERRIDDEN: ContextVar[set[str] | None] = ContextVar("wbc_overridden", default=None)
#: Configs of the current reproduce's runs since its last summary: (run name, config dict);
#: ``None`` outside a reproduce (:func:`collects_runs`).
_RUNS: ContextVar[list[tuple[str, dict[str, Any]]] | None] = ContextVar("wbc_runs", default=None)

F = TypeVar("F", bound=Callable[..., Any])


def library_versions() -> dict[str, str | None]:
    """wbc, Python and the installed versions of :data:`LIBRARIES` (``None``: not installed)."""
    from wbc import __version__

    out: dict[str, str | None] = {"wbc": __version__, "python": platform.python_version()}
    for name, distribution in LIBRARIES.items():
        try:
            out[name] = metadata.version(distribution)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


@contextmanager
def base_config(config: ControllerConfig | None) -> Iterator[None]:
    """Within the block, :func:`scenario_config` starts from ``config`` (None: the defaults)."""
    token, seen = _BASE.set(config), _OVERRIDDEN.set(set())
    try:
        yield
    finally:
        _BASE.reset(token)
        _OVERRIDDEN.reset(seen)


def scenario_config(**fields: Any) -> ControllerConfig:
    """The base configuration with the scenario's own ``fields`` applied."""
    base = _BASE.get()
    if base is None:
        return ControllerConfig(**fields)
    seen = _OVERRIDDEN.get()
    if seen is not None:
        default = ControllerConfig()
        for name, value in fields.items():
            seen.update(_replaced(name, getattr(base, name), getattr(default, name), value))
    return replace(base, **fields)


def _replaced(name: str, base: Any, default: Any, value: Any) -> list[str]:
    """The base's fields that ``value`` replaced (set in the file, and not kept): a nested
    config field by field (``contact_safety.clip_onset``: a scenario may keep the file's
    other fields of it, :func:`base_value`)."""
    if is_dataclass(value) and type(value) is type(base) is type(default):
        return [
            f"{name}.{f.name}"
            for f in dataclass_fields(value)
            if getattr(base, f.name) != getattr(default, f.name)
            and getattr(base, f.name) != getattr(value, f.name)
        ]
    return [name] if base != default and base != value else []


def base_value(name: str) -> Any:
    """The base configuration's field ``name`` (the default's without a base): for a scenario
    that sets some fields of a nested config and keeps the file's others."""
    base = _BASE.get()
    return getattr(ControllerConfig() if base is None else base, name)


def reaction_config(
    method: str, react: bool, contact_mass: float, contact_damping: float, **fields: Any
) -> ControllerConfig:
    """:func:`scenario_config` of a contact-reaction run: the solve ``method``, whether the
    controller reacts to contacts, the contact admittance ``M_c``, ``C_c`` (Eq. 19) and any
    other ``fields`` of the experiment."""
    return scenario_config(
        method=method,
        react_to_contacts=react,
        contact_mass=contact_mass,
        contact_damping=contact_damping,
        **fields,
    )


def overridden() -> list[str]:
    """Fields of the base configuration that the scenarios replaced (within :func:`base_config`)."""
    return sorted(_OVERRIDDEN.get() or ())


def collects_runs(reproduce: F) -> F:
    """Decorate a scenario's ``reproduce``: the runs of each call go to its own summaries."""

    @functools.wraps(reproduce)
    def collecting(*args: Any, **kwargs: Any) -> Any:
        token = _RUNS.set([])
        try:
            return reproduce(*args, **kwargs)
        finally:
            _RUNS.reset(token)

    return cast(F, collecting)


def record_run(meta: dict[str, Any], controller: Any) -> None:
    """Put the controller's full config and the versions into a run's ``meta``; within a
    reproduce (:func:`collects_runs`) also keep the config for its summary."""
    config = getattr(controller, "config", None)
    if isinstance(config, ControllerConfig):
        meta["config"] = config.to_dict()
        runs = _RUNS.get()
        if runs is not None:
            runs.append((str(meta.get("run", len(runs))), meta["config"]))
    meta["versions"] = library_versions()


def drain_runs() -> dict[str, Any]:
    """The ``provenance`` block of a summary: versions and the configs the current reproduce
    recorded since its last summary (none outside a reproduce).

    Runs sharing a name (e.g. a sweep's grid) are numbered ``name#2``, ``name#3``, …
    """
    runs = _RUNS.get()
    if runs is None:
        runs = []
    configs: dict[str, Any] = {}
    for name, config in runs:
        key, k = name, 1
        while key in configs:
            k += 1
            key = f"{name}#{k}"
        configs[key] = config
    runs.clear()
    return {"versions": library_versions(), "configs": configs}
