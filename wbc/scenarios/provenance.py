"""What a run was made with: the full controller configuration and the library versions.

Every run log's ``meta`` gets ``config`` (:meth:`wbc.ControllerConfig.to_dict`) and
``versions``; every ``summary.json`` gets ``provenance`` with the versions and each run's
config. ``wbc reproduce --config FILE`` sets a *base* configuration with :func:`base_config`:
a scenario builds its controllers with :func:`scenario_config`, which starts from the base
and applies the fields the experiment is about (e.g. the contact mass and damping of the
paper's Fig. 6 runs); :func:`overridden` lists the file's fields a scenario replaced.
"""

from __future__ import annotations

import platform
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import replace
from importlib import metadata
from typing import Any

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
#: Configs of the runs since the last summary: (run name, config dict).
_RUNS: list[tuple[str, dict[str, Any]]] = []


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
        seen.update(
            name
            for name, value in fields.items()
            if getattr(base, name) != getattr(default, name) and getattr(base, name) != value
        )
    return replace(base, **fields)


def overridden() -> list[str]:
    """Fields of the base configuration that the scenarios replaced (within :func:`base_config`)."""
    return sorted(_OVERRIDDEN.get() or ())


def record_run(meta: dict[str, Any], controller: Any) -> None:
    """Put the controller's full config and the versions into a run's ``meta``."""
    config = getattr(controller, "config", None)
    if isinstance(config, ControllerConfig):
        meta["config"] = config.to_dict()
        _RUNS.append((str(meta.get("run", len(_RUNS))), meta["config"]))
    meta["versions"] = library_versions()


def drain_runs() -> dict[str, Any]:
    """The ``provenance`` block of a summary: versions and the configs recorded since the last.

    Runs sharing a name (e.g. a sweep's grid) are numbered ``name#2``, ``name#3``, …
    """
    configs: dict[str, Any] = {}
    for name, config in _RUNS:
        key, k = name, 1
        while key in configs:
            k += 1
            key = f"{name}#{k}"
        configs[key] = config
    _RUNS.clear()
    return {"versions": library_versions(), "configs": configs}
