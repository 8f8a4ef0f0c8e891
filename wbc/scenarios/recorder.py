"""A controller wrapper that keeps what each tick decided (for claims checked after the run).

:func:`wbc.scenarios.runner.run_loop` logs the plant; the claims of the contact scenarios are
about the controller's own quantities — the contact admittance's ``ṗ_c``, the projected force,
the command — so :class:`RecordingController` keeps, per tick, the state the controller saw
and the :class:`~wbc.controller.command.ContactState` list it returned.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class RecordingController:
    """Delegates :meth:`step` to ``controller`` and records each tick.

    ``ticks[k]`` holds ``q``, ``qdot`` (measured), ``qdot_cmd``, ``task_velocity`` (the
    ``ṗ_o`` given to the solve), ``contacts`` (the command's active contacts) and
    ``reported`` (how many contacts the sensing reported).
    """

    def __init__(self, controller: Any) -> None:
        self.controller = controller
        self.config = controller.config
        self.ticks: list[dict[str, Any]] = []

    def step(self, q: np.ndarray, qdot: np.ndarray, **kwargs: Any) -> Any:
        cmd = self.controller.step(q, qdot, **kwargs)
        self.ticks.append(
            {
                "q": np.array(q, dtype=float),
                "qdot": np.array(qdot, dtype=float),
                "qdot_cmd": cmd.qdot.copy(),
                "task_velocity": np.array(cmd.ee_velocity, dtype=float),
                "contacts": cmd.contacts,
                "reported": len(kwargs.get("contacts") or ()),
            }
        )
        return cmd
