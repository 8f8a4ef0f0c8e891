"""One collision run of the robustness studies (:mod:`wbc.scenarios.robustness`).

The paper's collision (Fig. 6, :mod:`wbc.scenarios.collision`: its placement, its metrics)
with a chosen control period, force sensor, onset/release level, plant step, plant, method
and forearm. Beside :func:`wbc.scenarios.collision.run_metrics` it counts the *false
reactions*: contact onsets while the plant's true force on every link was zero.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import wbc
from wbc.controller.config import DEFAULT_PERIOD, ContactReleaseConfig
from wbc.robot import Robot
from wbc.scenarios import collision
from wbc.scenarios.forearm import DEFAULT_FOREARM
from wbc.scenarios.provenance import reaction_config
from wbc.scenarios.recorder import RecordingController
from wbc.scenarios.runner import LoopConfig, moving_start, run_loop
from wbc.simulation import PlantConfig, SensorConfig, make_plant

PLANT_DT = 1e-4
#: Simulated time after the impact (s).
AFTER_IMPACT = 0.5


def runs() -> list[tuple[str, bool, float, float]]:
    return [("no_reaction", False, 1.0, 100.0)] + [
        (f"reaction_{i}", True, m, c) for i, (m, c) in enumerate(collision.REACTION_SETS, start=1)
    ]


def simulate(
    robot: Robot,
    setup: collision.CollisionSetup,
    react: bool,
    mass: float,
    damping: float,
    period: float = DEFAULT_PERIOD,
    sensor: SensorConfig | None = None,
    floor: float | None = None,
    plant_dt: float = PLANT_DT,
    plant: str = "pinocchio",
    method: str = "kkt",
    progress=None,
    forearm: str = DEFAULT_FOREARM,
) -> dict[str, Any]:
    """One collision run; its :func:`collision.run_metrics` plus ``false_reactions``.

    ``floor`` (N) replaces the controller's onset/release threshold (``None``: default).
    """
    arm = collision.arm_of(robot)
    release = (
        {} if floor is None else {"contact_release": ContactReleaseConfig(force_threshold=floor)}
    )
    config = reaction_config(method, react, mass, damping, period=period, **release)
    controller = RecordingController(wbc.UnifiedController(robot, config))
    approach = wbc.UnifiedController(robot, replace(config, react_to_contacts=False))
    start = moving_start(approach, arm.start_q, arm.task_velocity)
    plant_config = PlantConfig(dt=plant_dt, link_shape=arm.link_shape)
    sim = make_plant(
        plant,
        robot,
        arm.start_q,
        start,
        plant_config,
        obstacles=[collision.forearm_obstacle(setup, forearm=forearm)],
    )
    loop = LoopConfig(
        period=period,
        duration=setup.impact_time + AFTER_IMPACT,
        sensor=sensor or SensorConfig(),
    )
    meta = {"robot": robot.name, "scenario": "robustness", "plant": plant, "period": period}

    def inputs(t: float, p: Any) -> dict[str, Any]:
        return {"mode": "cooperative", "task_velocity": arm.task_velocity}

    arrays = run_loop(robot, controller, sim, loop, inputs, meta, progress).arrays()
    metrics = collision.run_metrics(arrays, robot)
    true_peak = arrays["contact_force_peak"]
    false = [
        k
        for k, tick in enumerate(controller.ticks)
        if any(c.onset for c in tick["contacts"]) and (k == 0 or true_peak[k - 1] <= 0.0)
    ]
    impact = metrics["impact_time"]
    metrics["false_reactions"] = len(false)
    metrics["false_reactions_before_impact"] = sum(1 for k in false if not arrays["t"][k] >= impact)
    return metrics
