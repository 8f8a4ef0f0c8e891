"""A controller wrapper that keeps what each tick decided (for claims checked after the run).

:func:`wbc.scenarios.runner.run_loop` logs the plant; the claims of the contact scenarios are
about the controller's own quantities — the contact admittance's ``ṗ_c``, the projected force,
the command — so :class:`RecordingController` keeps, per tick, the state the controller saw
and the :class:`~wbc.controller.command.ContactState` list it returned.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wbc.admittance.discrete import zoh_coefficients
from wbc.defaults import DEFAULT_PERIOD
from wbc.robot import Robot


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
                "status": cmd.solve.status,
                "relaxed": getattr(cmd.solve, "relaxed_level", ""),
                "contact_residual": float(cmd.solve.contact_residual),
            }
        )
        return cmd


def contact_claims(
    robot: Robot,
    ticks: list[dict[str, Any]],
    link: int,
    mass: float,
    damping: float,
    period: float = DEFAULT_PERIOD,
) -> dict[str, float]:
    """The safety-priority claims, measured on every tick with an active contact on ``link``.

    Ticks whose solve was not ``"solved"`` (scaled into the joint velocity bounds, which
    come first) are counted in ``limited_ticks`` and not judged.

    ``admittance_residual``: max ``|Vᵀ J* q̇_cmd − ṗ_c|`` (m/s); ``admittance_model_error``:
    max ``|ṗ_c(k) − A ṗ_c(k−1) − b f_c(k)|`` (exact ZOH of Eq. 19, recomputed here);
    ``free_speed``: max ``|Wᵀ J* q̇_cmd|`` (the ``a`` of Eq. 32); ``task_error``: max
    ``‖J q̇_cmd − ṗ_o‖``; ``orthogonality``: max ``‖Nᵀ Jᵀ c‖ / (‖J‖ ‖c‖)`` with ``N`` a
    basis of ``ker(Vᵀ J*)``, over ticks where ``‖c‖ > 1e-6`` m/s.
    """
    A, b = zoh_coefficients(mass, damping, period)
    out = dict.fromkeys(
        ("admittance_residual", "admittance_model_error", "free_speed", "task_error"), 0.0
    )
    out["orthogonality"] = math.nan
    out["contact_ticks"] = 0
    out["limited_ticks"] = 0
    ortho: list[float] = []
    previous: Any = None
    for tick in ticks:
        contact = next((c for c in tick["contacts"] if c.link == link), None)
        if contact is None:
            previous = None
            continue
        out["contact_ticks"] += 1
        if tick.get("status", "solved") != "solved":
            # Joint limits come first (the command was scaled into the velocity bounds):
            # the contact equality gave way by design; counted, not judged.
            out["limited_ticks"] += 1
            previous = contact
            continue
        axes = list(contact.axes)
        free = [a for a in range(robot.m) if a not in axes]
        J_star, _ = robot.contact_jacobian(contact.link, point=contact.point, q=tick["q"])
        point_velocity = J_star @ tick["qdot_cmd"]
        residual = np.abs(point_velocity[axes] - contact.velocity).max()
        out["admittance_residual"] = max(out["admittance_residual"], float(residual))
        if previous is not None and not contact.onset:
            predicted = A * previous.velocity + b * contact.force
            error = float(np.abs(contact.velocity - predicted).max())
            out["admittance_model_error"] = max(out["admittance_model_error"], error)
        if free:
            out["free_speed"] = max(out["free_speed"], float(np.abs(point_velocity[free]).max()))
        J = robot.ee_jacobian(q=tick["q"])
        c = J @ tick["qdot_cmd"] - tick["task_velocity"]
        out["task_error"] = max(out["task_error"], float(np.linalg.norm(c)))
        if np.linalg.norm(c) > 1e-6:
            S = J_star[axes]
            _, s, vt = np.linalg.svd(S)
            null = vt[int(np.sum(s > 1e-9)) :].T
            ortho.append(
                float(np.linalg.norm(null.T @ J.T @ c) / (np.linalg.norm(J, 2) * np.linalg.norm(c)))
            )
        previous = contact
    if ortho:
        out["orthogonality"] = max(ortho)
    return out
