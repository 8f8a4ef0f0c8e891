"""The run log: one row per control tick, saved as one ``.npz`` per run.

Keys every log holds (viewers and tests rely on these names):

=================== ========= ===============================================================
``t``               T         time (s)
``q``, ``qdot``     T × n     joint positions (rad) and velocities (rad/s) of the plant
``qdot_cmd``        T × n     the controller's joint velocity command
``ee_pos``          T × 3     EE position (world, m)
``ee_vel``          T × 3     EE linear velocity (world, m/s)
``contact_force``   T × 3     total obstacle force on the robot (world, N)
``contact_force_peak`` T      largest ‖contact force‖ within the tick's sub-steps (N)
``mode``            T         0 cooperative, 1 autonomous
``contact_active``  T         whether the controller's contact reaction was engaged
``tau``             T × n     servo torque after saturation (N·m)
``tau_saturated``   T × n     effort limit hit during the tick
``meta``            str       JSON: robot, scenario, run, parameters, obstacles, target
=================== ========= ===============================================================

Scenarios add their own series (e.g. ``delta``, ``ee_force``, ``stiffness``) through
:meth:`RunLog.append`'s keyword arguments.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from wbc.errors import InvalidInputError

REQUIRED_KEYS = (
    "t",
    "q",
    "qdot",
    "qdot_cmd",
    "ee_pos",
    "ee_vel",
    "contact_force",
    "contact_force_peak",
    "mode",
    "contact_active",
    "tau",
    "tau_saturated",
)


class RunLog:
    """Accumulates per-tick rows, then stacks them into arrays.

    Args:
        meta: JSON-serialisable run description (robot, scenario, run name, parameters...).
    """

    def __init__(self, meta: dict[str, Any]) -> None:
        self.meta = dict(meta)
        self._rows: dict[str, list[Any]] = {}

    def append(self, **values: Any) -> None:
        """Add one tick; every tick must give the same keys."""
        if self._rows and set(values) != set(self._rows):
            missing = set(self._rows) ^ set(values)
            raise InvalidInputError(f"log row keys differ from the first row's: {sorted(missing)}")
        for key, value in values.items():
            self._rows.setdefault(key, []).append(np.array(value, copy=True))

    def __len__(self) -> int:
        return len(self._rows.get("t", []))

    def arrays(self) -> dict[str, np.ndarray]:
        """The log as stacked arrays (plus ``meta`` as a JSON string)."""
        out = {key: np.stack(rows) for key, rows in self._rows.items()}
        out["meta"] = np.array(json.dumps(self.meta))
        return out

    def save(self, path: str | Path) -> Path:
        """Write the ``.npz``; ``ValueError`` if a required key is missing."""
        arrays = self.arrays()
        missing = [k for k in REQUIRED_KEYS if k not in arrays]
        if missing:
            raise InvalidInputError(f"run log lacks required keys {missing}")
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        payload: dict[str, Any] = dict(arrays)  # numpy's stub reads ** as its own keywords
        np.savez_compressed(path, **payload)
        return path


def read_npz(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of a run log file (the one reader: :func:`load_log` and the viewer's
    :func:`wbc.viz.runlog.load_replay` both use it); ``ValueError`` if it is not one."""
    path = Path(path)
    if not path.is_file():
        raise InvalidInputError(f"run log not found: {path}")
    try:
        with np.load(path, allow_pickle=False) as npz:
            if not hasattr(npz, "files"):
                raise InvalidInputError("a single array, not a run log")
            return {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise InvalidInputError(f"{path} is not a run log (.npz): {exc}") from exc


def load_log(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read a run log: the arrays and the decoded ``meta``."""
    arrays = read_npz(path)
    if "meta" not in arrays:
        raise InvalidInputError(f"run log {path} has no 'meta'")
    meta = json.loads(str(arrays.pop("meta")))
    return arrays, meta
