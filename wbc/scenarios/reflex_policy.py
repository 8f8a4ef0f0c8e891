"""The reflex strategies of ``wbc reproduce reflexes``: what each commands once detected.

A :class:`ReflexPolicy` has ``UnifiedController``'s ``step()``: it runs the EE task until the
momentum observer detects a contact, then one of (survey: Haddadin, De Luca, Albu-Schäffer,
T-RO 2017, Section VII; De Luca et al., IROS 2006):

* ``stop`` — the arm holds still (``q̇_cmd = 0``) and stays stopped;
* ``zero_gravity`` — torque mode ``τ = g(q)``: the arm goes limp;
* ``reflex_torque`` — ``τ = g(q) + K_R r``: pushed away along the residual;
* ``admittance_reflex`` — a joint-space mass-damper driven by the residual,
  ``M_r q̈_r + D_r q̇_r = r``, in velocity control.

The reflexes other than ``stop`` hand the arm back to the EE task once the observer has seen
no contact for :data:`RESUME_HOLD`, and react again at the next detection.

**The joint admittance reflex is a velocity reference the drives can follow.** The plants'
velocity servo applies ``τ = sat(M K_v (q̇_cmd − q̇) + h)``. Clipping a coupled
computed-torque command joint by joint breaks its decoupling: when a proximal joint saturates,
the torque meant to hold the distal joints still is applied without the proximal torque it
balanced, and the distal links are whipped (joints 3–4 at 41 rad/s, 237 N, in a first
version that commanded the raw admittance state). So, as on a real arm whose reflex runs
within its drives' limits, the reflex velocity is scaled into the joint velocity limits along
its own direction, and moves from the measured ``q̇`` only as far towards it as the effort
limits allow (:func:`drive_feasible_command`). A reflex that hands the arm back to the task
ramps the task velocity in over :data:`RESUME_RAMP`, through the same drive limit, instead of
restarting it as a full-speed step (which also whipped the arm). Until the first detection
every policy runs the EE task exactly as the ``scheme`` run does.

The velocity-servoed plants take torque-mode commands through their computed-torque servo:
``q̇_cmd = q̇ + (K_v M̂)⁻¹ (τ_d − ĥ)`` makes the servo apply ``τ_d`` at the start of each tick
(it drifts from it within the tick as ``q̇`` changes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from types import SimpleNamespace

import numpy as np
import pinocchio as pin

import wbc
from wbc.defaults import DEFAULT_PERIOD
from wbc.errors import InvalidInputError
from wbc.estimation.rehearsal import default_gravity
from wbc.estimation.sensed import ObserverSensing
from wbc.robot import Robot

STRATEGIES = ("scheme", "stop", "zero_gravity", "reflex_torque", "admittance_reflex")
#: ``τ = g + K_R r``.
REFLEX_TORQUE_GAIN = 1.0
#: Joint-space reflex admittance ``(M_r kg·m², D_r N·m·s/rad)``: the paper's reaction 1
#: (``M_c = 2 kg``, ``C_c = 50 N·s/m``) seen through a 0.5 m lever.
JOINT_ADMITTANCE = (0.5, 12.5)
#: Quiet time (no detection) before a reflex hands the arm back to the task (s).
RESUME_HOLD = 0.2
#: Time over which the resumed task's velocity rises from 0 to its own (s, smoothstep
#: ``3s² − 2s³``: peak acceleration ``1.5 v / RESUME_RAMP``, 4.4 m/s² for the planar arm's
#: 0.89 m/s task).
RESUME_RAMP = 0.3


def drive_feasible_command(
    M: np.ndarray,
    h: np.ndarray,
    qdot: np.ndarray,
    qdot_cmd: np.ndarray,
    servo_gain: float,
    effort_limit: np.ndarray,
) -> np.ndarray:
    """The command ``q̇ + s (q̇_cmd − q̇)`` with the largest ``s ∈ [0, 1]`` the drives can apply.

    The servo applies ``M K_v s Δ + h`` with ``Δ = q̇_cmd − q̇``: each joint's torque is affine
    in ``s``, so the bound ``|τ_i| ≤ τ_max,i`` gives an interval of ``s`` per joint, and the
    smallest upper end over the joints is the step. ``s = 0`` (hold the measured velocity,
    ``τ = h``) when even that is out of bounds: ``h`` is the model's, and beyond the effort
    limits no step would help.
    """
    step = qdot_cmd - qdot
    torque_per_s = M @ (servo_gain * step)
    s = 1.0
    for rate, bias, limit in zip(torque_per_s, h, effort_limit, strict=True):
        if not math.isfinite(limit) or abs(rate) < 1e-12:
            continue
        room = (limit - bias) / rate if rate > 0 else (-limit - bias) / rate
        s = min(s, max(room, 0.0))
    return qdot + s * step


def within_speed_limit(qdot: np.ndarray, velocity_limit: np.ndarray) -> np.ndarray:
    """``qdot`` scaled uniformly (its direction kept) so no joint exceeds its velocity limit."""
    ratio = np.abs(qdot) / np.where(np.isfinite(velocity_limit), velocity_limit, np.inf)
    worst = float(ratio.max(initial=0.0))
    return qdot / worst if worst > 1.0 else qdot


@dataclass
class ReflexPolicy:
    """``step()`` like ``UnifiedController``'s: the EE task, or a reflex once detected."""

    robot: Robot
    strategy: str
    sensing: ObserverSensing
    task: wbc.UnifiedController
    servo_gain: float
    period: float = DEFAULT_PERIOD

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES[1:]:
            raise InvalidInputError(
                f"unknown reflex {self.strategy!r}: choose from {STRATEGIES[1:]}"
            )
        self.model = pin.Model(self.robot.model)
        self.model.gravity.linear = default_gravity(self.robot)
        self.data = self.model.createData()
        self.state = "task"
        self.ticks = 0
        self.quiet = 0.0
        self.detected_at = math.nan
        self.resumed_at = math.nan
        self._resume_start = math.nan  # the latest hand-back to the task
        self._qdot_reflex = np.zeros(self.robot.nv)

    def _dynamics(self, q: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        M = pin.crba(self.model, self.data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.rnea(self.model, self.data, q, qdot, np.zeros(self.robot.nv))
        return M, h

    def torque_command(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The velocity command ``q̇ + (K_v M)⁻¹ (τ_d − h)`` whose servo applies ``τ_d = tau``.

        The servo applies ``M K_v (q̇_cmd − q̇) + h``; the torque strategies drive it this way.
        """
        M, h = self._dynamics(q, qdot)
        return qdot + np.linalg.solve(M, tau - h) / self.servo_gain

    def feasible(self, q: np.ndarray, qdot: np.ndarray, qdot_cmd: np.ndarray) -> np.ndarray:
        """:func:`drive_feasible_command` with this arm's model and effort limits."""
        M, h = self._dynamics(q, qdot)
        return drive_feasible_command(
            M, h, qdot, qdot_cmd, self.servo_gain, self.robot.effort_limit
        )

    def _update_state(self, t: float, qdot: np.ndarray, detected: bool) -> None:
        if self.state == "task" and detected:
            if not math.isfinite(self.detected_at):
                self.detected_at = t
            self.state, self.quiet = "reflex", 0.0
            self._qdot_reflex = np.array(qdot, dtype=float)  # bumpless: the arm's own velocity
        elif self.state == "reflex" and self.strategy != "stop":
            self.quiet = 0.0 if detected else self.quiet + self.period
            if self.quiet >= RESUME_HOLD:
                self.state, self._resume_start = "task", t
                if not math.isfinite(self.resumed_at):
                    self.resumed_at = t

    def _task_command(self, t: float, q: np.ndarray, qdot: np.ndarray, inputs: dict):
        if not math.isfinite(self._resume_start):  # before the first detection: the task as is
            return self.task.step(q, qdot, **inputs)
        s = min(1.0, (t - self._resume_start) / RESUME_RAMP)
        ramp = s * s * (3.0 - 2.0 * s)
        if "task_velocity" in inputs:
            inputs = dict(inputs, task_velocity=ramp * np.asarray(inputs["task_velocity"]))
        cmd = self.task.step(q, qdot, **inputs)
        return replace(cmd, qdot=self.feasible(q, qdot, cmd.qdot))

    def step(self, q, qdot, ee_force=None, contacts=(), **inputs):
        t = self.ticks * self.period
        self.ticks += 1
        estimate = self.sensing.estimate
        self._update_state(t, qdot, bool(estimate is not None and estimate.detected))
        if self.state == "task":
            return self._task_command(t, q, qdot, inputs)
        r = estimate.residual if estimate is not None else np.zeros(self.robot.nv)
        g = pin.computeGeneralizedGravity(self.model, self.data, q)
        if self.strategy == "stop":
            qdot_cmd = np.zeros(self.robot.nv)
        elif self.strategy == "zero_gravity":
            qdot_cmd = self.torque_command(q, qdot, g)
        elif self.strategy == "reflex_torque":
            qdot_cmd = self.torque_command(q, qdot, g + REFLEX_TORQUE_GAIN * r)
        else:  # admittance_reflex: exact ZOH of M_r q̈_r + D_r q̇_r = r, within the limits
            mass, damping = JOINT_ADMITTANCE
            a = math.exp(-self.period * damping / mass)
            reflex = a * self._qdot_reflex + (1.0 - a) * r / damping
            self._qdot_reflex = within_speed_limit(reflex, self.robot.velocity_limit)
            qdot_cmd = self.feasible(q, qdot, self._qdot_reflex)
        J = self.robot.ee_jacobian(q)
        return SimpleNamespace(
            qdot=qdot_cmd, ee_velocity=J @ qdot_cmd, mode="cooperative", contacts=(), delta=1.0
        )
