"""A run log (``.npz``, :class:`wbc.simulation.RunLog`) as a :class:`Replay` the viewer trusts.

The file is read by :func:`wbc.simulation.log.read_npz`, the one reader of run logs.

A log holds, per tick ``k`` (``T`` ticks): ``t`` (s), ``q`` (T×n), ``ee_pos`` (T×3),
``contact_force`` (T×3, world frame, total obstacle force on the robot, N), ``mode``
(0 cooperative / 1 autonomous), ``contact_active`` (bool) and ``meta``, a JSON string with
``robot`` and optionally ``obstacle`` = ``{"p0", "p1", "radius"}`` (the forearm capsule; or
``obstacles``, a list of them),
``target`` (EE target position), ``contact_link``, ``scenario``, ``run``.

Optional arrays the viewer uses when present: ``ee_force`` (T×3 or T×2, the hand's force on
the EE) and ``contact_point`` (T×3, where the obstacle force acts). Missing optional keys are
filled with documented neutral values (zero force, cooperative mode, no obstacle); missing
required keys or non-finite values raise ``ValueError``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from wbc.errors import InvalidInputError
from wbc.simulation.geometry import Capsule
from wbc.simulation.log import read_npz

REQUIRED_KEYS = ("t", "q")


@dataclass(frozen=True)
class Replay:
    """One run, ready to draw. Arrays share the first dimension ``T``."""

    t: np.ndarray
    q: np.ndarray
    ee_pos: np.ndarray | None
    ee_force: np.ndarray
    contact_force: np.ndarray
    contact_point: np.ndarray | None
    contact_active: np.ndarray
    mode: np.ndarray
    robot: str
    obstacles: tuple[Capsule, ...] = ()
    target: np.ndarray | None = None
    contact_link: int | str | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def obstacle(self) -> Capsule | None:
        """The first obstacle (the forearm), if any."""
        return self.obstacles[0] if self.obstacles else None

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])


def _as_xyz(arr: np.ndarray, name: str, T: int) -> np.ndarray:
    """``(T, 3)`` float array; planar ``(T, 2)`` data gets ``z = 0``."""
    a = np.asarray(arr, dtype=float)
    if a.ndim != 2 or a.shape[0] != T or a.shape[1] not in (2, 3):
        raise InvalidInputError(
            f"log key {name!r} must have shape ({T}, 3) or ({T}, 2), got {a.shape}"
        )
    if a.shape[1] == 2:
        a = np.hstack([a, np.zeros((T, 1))])
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f"log key {name!r} contains NaN or inf")
    return a


def _point(value: Any, name: str) -> np.ndarray:
    p = np.asarray(value, dtype=float).reshape(-1)
    if p.shape[0] == 2:
        p = np.append(p, 0.0)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InvalidInputError(f"meta {name!r} must be a finite 2- or 3-vector, got {value!r}")
    return p


def _capsule(ob: Any) -> Capsule:
    try:
        p0, p1, radius = ob["p0"], ob["p1"], float(ob["radius"])
    except (KeyError, TypeError, ValueError) as exc:
        raise InvalidInputError(f"an obstacle needs p0, p1 and radius, got {ob!r}") from exc
    if not radius > 0.0:
        raise InvalidInputError(f"obstacle radius must be positive, got {radius!r}")
    return Capsule(_point(p0, "obstacle p0"), _point(p1, "obstacle p1"), radius)


def parse_meta(raw: Any) -> dict[str, Any]:
    """Decode the ``meta`` entry (a JSON string, possibly stored as a 0-d array)."""
    if raw is None:
        return {}
    text = raw.item() if isinstance(raw, np.ndarray) else raw
    if isinstance(text, bytes):
        text = text.decode("utf-8")
    if isinstance(text, dict):
        return text
    try:
        meta = json.loads(str(text))
    except json.JSONDecodeError as exc:
        raise InvalidInputError(f"log 'meta' is not valid JSON: {exc}") from exc
    if not isinstance(meta, dict):
        raise InvalidInputError("log 'meta' must be a JSON object")
    return meta


def load_replay(path: str | Path, robot: str | None = None) -> Replay:
    """Load and check a run log; ``robot`` overrides ``meta["robot"]``."""
    arrays = read_npz(path)
    missing = [k for k in REQUIRED_KEYS if k not in arrays]
    if missing:
        raise InvalidInputError(f"run log {path} lacks required keys {missing}")
    meta = parse_meta(arrays.get("meta"))
    return replay_from_arrays(arrays, meta, robot)


def replay_from_arrays(
    arrays: dict[str, np.ndarray], meta: dict[str, Any], robot: str | None = None
) -> Replay:
    """Build a :class:`Replay` from the log's arrays and decoded ``meta``."""
    t = np.asarray(arrays["t"], dtype=float).reshape(-1)
    T = t.shape[0]
    if T < 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise InvalidInputError("log 't' must be a non-empty, finite, non-decreasing time vector")
    q = np.asarray(arrays["q"], dtype=float)
    if q.ndim != 2 or q.shape[0] != T or not np.all(np.isfinite(q)):
        raise InvalidInputError(f"log 'q' must be a finite ({T}, n) array, got shape {q.shape}")
    zeros = np.zeros((T, 3))
    ee_pos = _as_xyz(arrays["ee_pos"], "ee_pos", T) if "ee_pos" in arrays else None
    ee_force = _as_xyz(arrays["ee_force"], "ee_force", T) if "ee_force" in arrays else zeros
    contact_force = (
        _as_xyz(arrays["contact_force"], "contact_force", T)
        if "contact_force" in arrays
        else zeros.copy()
    )
    contact_point = (
        _as_xyz(arrays["contact_point"], "contact_point", T) if "contact_point" in arrays else None
    )
    if "contact_active" in arrays:
        active = np.asarray(arrays["contact_active"]).reshape(-1).astype(bool)
    else:  # a contact is whatever pushes on the robot
        active = np.linalg.norm(contact_force, axis=1) > 0.0
    mode = (
        np.asarray(arrays["mode"]).reshape(-1).astype(int)
        if "mode" in arrays
        else np.zeros(T, dtype=int)
    )
    if active.shape != (T,) or mode.shape != (T,):
        raise InvalidInputError("log 'contact_active' and 'mode' must have one entry per tick")
    name = robot or meta.get("robot")
    if not name:
        raise InvalidInputError("the log's meta has no 'robot'; pass --robot NAME")
    described = meta.get("obstacles") or meta.get("obstacle") or []
    if isinstance(described, dict):
        described = [described]
    obstacles = tuple(_capsule(ob) for ob in described)
    target = _point(meta["target"], "target") if meta.get("target") is not None else None
    return Replay(
        t=t,
        q=q,
        ee_pos=ee_pos,
        ee_force=ee_force,
        contact_force=contact_force,
        contact_point=contact_point,
        contact_active=active,
        mode=mode,
        robot=str(name),
        obstacles=obstacles,
        target=target,
        contact_link=meta.get("contact_link"),
        meta=meta,
    )
