"""The closed loop every scenario runs: plant → sensor → controller → plant, one row per tick.

Per control period ``T_s``:

1. the sensor samples the plant's true link forces of the last tick (``wbc.Contact`` list)
   and, if a hand or hold acts on the EE, the EE force;
2. :meth:`wbc.UnifiedController.step` (or any ``policy`` with the same signature) returns
   ``q̇_cmd``;
3. the plant holds ``q̇_cmd`` for ``T_s`` of fine sub-steps;
4. the row is logged (:mod:`wbc.simulation.log`).

The sensed forces are one tick old when the controller sees them — a real loop's latency.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wbc.controller.config import DEFAULT_PERIOD
from wbc.controller.controller import UnifiedController
from wbc.robot import Robot
from wbc.scenarios.provenance import record_run
from wbc.simulation import ForceSensor, RunLog, SensorConfig, SimulatedPlant

#: ``inputs(t, plant) -> dict`` of ``step`` keyword arguments: ``mode``, ``target``,
#: ``task_velocity`` (any may be omitted).
Inputs = Callable[[float, SimulatedPlant], dict[str, Any]]


@dataclass(frozen=True)
class LoopConfig:
    """Closed-loop settings.

    Args:
        period: control period ``T_s`` (s).
        duration: simulated time (s).
        sensor: the contact force sensor model.
        use_contact_point: report the true contact point (else the equivalent point).
        sense_ee_force: give the EE force (hand) to the controller as ``ee_force``.
        command_delay: ticks between a command and its application by the plant (a real
            robot's bus latency; the cooperative stability frontier assumes one).
    """

    period: float = DEFAULT_PERIOD
    duration: float = 1.0
    sensor: SensorConfig = field(default_factory=SensorConfig)
    use_contact_point: bool = False
    sense_ee_force: bool = True
    command_delay: int = 0


def ee_force_on_axes(robot: Robot, force3: np.ndarray) -> np.ndarray:
    """A world EE force (3) as the controller's ``m``-vector (zero torque components)."""
    if robot.kind == "planar":
        return np.concatenate((force3[:2], np.zeros(robot.m - 2)))
    return np.concatenate((force3, np.zeros(robot.m - 3)))


def _per_axis(command: Any, name: str, m: int) -> np.ndarray:
    value = getattr(command, name, None)
    return np.zeros(m) if value is None else np.asarray(value, dtype=float)


def moving_start(
    controller: UnifiedController, q0: np.ndarray, task_velocity: np.ndarray
) -> np.ndarray:
    """``q̇ = J^I ṗ_o`` at ``q0``: the arm starts already moving with its task. One tick at
    rest of ``controller``, a throw-away one (so that no state leaks into the run)."""
    return controller.step(q0, np.zeros(controller.robot.nv), task_velocity=task_velocity).qdot


def run_loop(
    robot: Robot,
    controller: Any,
    plant: SimulatedPlant,
    config: LoopConfig,
    inputs: Inputs,
    meta: dict[str, Any],
    progress: Callable[[int], None] | None = None,
    sensing: Any | None = None,
) -> RunLog:
    """Simulate ``config.duration`` seconds and return the log.

    Args:
        robot: the arm (the controller's model).
        controller: a :class:`wbc.UnifiedController` or an object with the same ``step``.
        plant: the simulated arm, any :class:`~wbc.simulation.SimulatedPlant` (Pinocchio,
            MuJoCo): its own state and obstacles.
        config: loop settings.
        inputs: per-tick mode/target/task velocity.
        meta: run description stored in the log (the controller's full config and the library
            versions are added: :func:`wbc.scenarios.provenance.record_run`).
        progress: called with the number of ticks done (for a progress bar).
        sensing: ``None`` for the ideal force sensor, or a sensorless estimator such as
            :class:`wbc.estimation.sensed.ObserverSensing` (``start``, ``contacts``,
            ``after_tick``, ``log_fields``): the controller then gets its contacts, and the
            log gains its fields and the true ``contact_point``.
    """
    meta = dict(meta)
    record_run(meta, controller)
    log = RunLog(meta)
    sensor = ForceSensor(robot.nv, config.period, config.sensor)
    ticks = int(round(config.duration / config.period))
    last_links: tuple = ()
    last_ee = np.zeros(3)
    pending = [plant.qdot.copy() for _ in range(config.command_delay)]
    if sensing is not None:
        sensing.start(plant.q, plant.qdot)
    for k in range(ticks):
        t = k * config.period
        if sensing is None:
            contacts = sensor.contacts(last_links, use_point=config.use_contact_point)
        else:
            contacts = sensing.contacts()
        ee_force = ee_force_on_axes(robot, last_ee) if config.sense_ee_force else None
        step_inputs = inputs(t, plant)
        cmd = controller.step(
            plant.q, plant.qdot, ee_force=ee_force, contacts=contacts, **step_inputs
        )
        pending.append(cmd.qdot)
        tick = plant.advance(pending.pop(0), config.period)
        last_links, last_ee = tick.link_forces, tick.ee_force
        strongest = max(
            tick.link_forces, key=lambda f: float(np.linalg.norm(f.force)), default=None
        )
        delta = np.atleast_1d(np.asarray(getattr(cmd, "delta", 1), dtype=float))
        extra: dict[str, Any] = {}
        if sensing is not None:
            tau_mean = tick.tau if tick.tau_mean is None else tick.tau_mean
            sensing.after_tick(
                tau_mean, tick.ee_force if config.sense_ee_force else None, plant.q, plant.qdot
            )
            extra = sensing.log_fields()
            extra["contact_point"] = np.full(3, np.nan) if strongest is None else strongest.point
        log.append(
            t=plant.t,
            q=plant.q,
            qdot=plant.qdot,
            qdot_cmd=cmd.qdot,
            ee_pos=plant.ee_position(),
            ee_vel=plant.ee_velocity(),
            ee_vel_cmd=cmd.ee_velocity,
            contact_force=tick.contact_force,
            contact_force_peak=tick.contact_force_peak,
            contact_link=0 if strongest is None else strongest.link,
            ee_force=tick.ee_force,
            mode=int(getattr(cmd, "mode", "autonomous") == "autonomous"),
            contact_active=bool(getattr(cmd, "contacts", ())),
            tau=tick.tau,
            tau_saturated=tick.tau_saturated,
            delta=float(np.min(delta)),
            stiffness=np.asarray(getattr(cmd, "stiffness", np.zeros(robot.m)), dtype=float),
            damping=np.asarray(getattr(cmd, "damping", np.zeros(robot.m)), dtype=float),
            # The cooperative frontier per axis (C_c at the k_h estimate), for the tests that
            # damping never drops below it; zero for a policy that has none.
            critical_damping=_per_axis(cmd, "critical_damping", robot.m),
            stability_damping=_per_axis(cmd, "stability_damping", robot.m),
            human_stiffness=_per_axis(cmd, "human_stiffness", robot.m),
            frontier_stiffness=_per_axis(cmd, "frontier_stiffness", robot.m),
            **extra,
        )
        if progress is not None:
            progress(k + 1)
    return log
