"""The collision experiment's closed loop: one run, the forearm's placement, its calibration.

:func:`simulate_run` drives one run of :mod:`wbc.scenarios.collision` (the controller of
:func:`~wbc.scenarios.collision_arm.collision_controller` against the forearm on a simulated
plant). :func:`place_forearm` rehearses the no-reaction loop without the forearm and puts it
in the contact link's way; :func:`collision_setup` corrects that once so that the measured
impact speed is the arm's; :func:`calibrate_stiffness` is how the fitted forearm's surface
stiffness was found.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from wbc.controller.config import DEFAULT_PERIOD
from wbc.errors import InvalidInputError
from wbc.estimation.sensed import ObserverSensing, SensingConfig
from wbc.robot import Robot
from wbc.safety.effective_mass import effective_mass
from wbc.scenarios.collision_arm import (
    AFTER_IMPACT,
    FOREARM_RADIUS,
    PAIN_THRESHOLD,
    PAPER_PEAK_NO_REACTION,
    RELEASE_HOLD,
    CollisionSetup,
    arm_of,
    collision_controller,
    forearm_obstacle,
    initial_velocity,
    task_inputs,
)
from wbc.scenarios.collision_metrics import run_metrics
from wbc.scenarios.forearm import DEFAULT_FOREARM, PAPER_FIT, Forearm, forearm_named
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.simulation import Capsule, PlantConfig, RunLog, make_plant


def place_forearm(
    robot: Robot,
    method: str = "kkt",
    speed: float | None = None,
    horizon: float = 0.3,
    plant_kind: str = "pinocchio",
) -> CollisionSetup:
    """Rehearse the no-reaction loop without the forearm and place it in the tip's way.

    The forearm's axis is set one ``link radius + forearm radius`` ahead of the link-2 tip
    along its velocity, at the first tick the tip's speed reaches ``speed``.
    """
    arm = arm_of(robot)
    speed = arm.impact_speed if speed is None else speed
    config = PlantConfig(link_shape=arm.link_shape)
    plant = make_plant(plant_kind, robot, arm.start_q, initial_velocity(robot, method), config)
    controller = collision_controller(robot, method, False)
    reach = config.link_geometry(robot).radii[arm.contact_link - 1] + FOREARM_RADIUS
    for k in range(int(round(horizon / DEFAULT_PERIOD))):
        J, _ = robot.contact_jacobian(arm.contact_link, q=plant.q)
        tip_velocity = J @ plant.qdot
        tip_speed = float(np.linalg.norm(tip_velocity))
        if tip_speed >= speed:
            tip = robot.equivalent_point(arm.contact_link)
            direction = np.zeros(3)
            direction[: tip_velocity.size] = tip_velocity[:3] / tip_speed
            centre = tip + reach * direction
            forearm = Capsule(centre - [0, 0, 0.15], centre + [0, 0, 0.15], FOREARM_RADIUS)
            m_u = effective_mass(robot, plant.q, arm.contact_link, tip, direction)
            return CollisionSetup(forearm, k * DEFAULT_PERIOD, tip_speed, m_u)
        cmd = controller.step(plant.q, plant.qdot, task_velocity=arm.task_velocity)
        plant.advance(cmd.qdot, DEFAULT_PERIOD)
    raise InvalidInputError(f"the link-2 tip never reached {speed} m/s within {horizon} s")


def collision_setup(robot: Robot, method: str = "kkt", plant: str = "pinocchio") -> CollisionSetup:
    """:func:`place_forearm`, corrected once so that the *measured* impact speed is 0.89 m/s.

    The side of link 2 near its tip touches a few ticks before the tip's sphere would, while
    the tip is still speeding up; one secant step on the placement speed absorbs that.
    """
    first = place_forearm(robot, method, plant_kind=plant)
    log = simulate_run(
        robot, first, "placement", False, method=method, after_impact=0.01, plant_kind=plant
    )
    measured = run_metrics(log.arrays(), robot)["impact_speed"]
    target = arm_of(robot).impact_speed
    return place_forearm(robot, method, speed=2 * target - measured, plant_kind=plant)


def simulate_run(
    robot: Robot,
    setup: CollisionSetup,
    name: str,
    react: bool,
    contact_mass: float = 1.0,
    contact_damping: float = 100.0,
    stiffness: float | None = None,
    method: str = "kkt",
    after_impact: float = AFTER_IMPACT,
    plant_config: PlantConfig | None = None,
    progress: Callable[[int], None] | None = None,
    plant_kind: str = "pinocchio",
    clip_onset: bool = False,
    release_hold: float | None = RELEASE_HOLD,
    sensing: SensingConfig | None = None,
    forearm: str | Forearm = DEFAULT_FOREARM,
    hold_stiffness: float | None = None,
) -> RunLog:
    """One collision run; the log's ``meta`` holds the forearm and the admittance.

    ``sensing``: ``None`` for the ideal force sensor, else the momentum observer's set-up
    (:class:`wbc.estimation.sensed.SensingConfig`): contacts come from joint torques.
    ``forearm``: ``"iso"`` (predicted, default) or ``"paper-fit"``
    (:mod:`wbc.scenarios.forearm`); ``stiffness`` / ``hold_stiffness`` vary it.
    """
    chosen = forearm_named(forearm).varied(stiffness, hold_stiffness)
    obstacle = forearm_obstacle(setup, forearm=chosen)
    arm = arm_of(robot)
    plant_config = plant_config or PlantConfig(link_shape=arm.link_shape)
    plant = make_plant(
        plant_kind,
        robot,
        arm.start_q,
        initial_velocity(robot, method),
        plant_config,
        obstacles=[obstacle],
    )
    controller = collision_controller(
        robot, method, react, contact_mass, contact_damping, clip_onset, release_hold
    )
    meta = {
        "robot": robot.name,
        "scenario": "collision",
        "run": name,
        "method": method,
        "react_to_contacts": react,
        "contact_mass": contact_mass,
        "contact_damping": contact_damping,
        "task_velocity": arm.task_velocity.tolist(),
        "contact_link": arm.contact_link,
        "link_shape": plant_config.link_shape,
        "impact_time_planned": setup.impact_time,
        "impact_speed_planned": setup.impact_speed,
        "obstacles": [obstacle.to_dict()],
        "pain_threshold": PAIN_THRESHOLD,
        "plant": plant_kind,
        "clip_onset": clip_onset,
        "sensing": "ideal" if sensing is None else "observer",
        "forearm": chosen.describe(),
    }
    observer = None
    if sensing is not None:
        meta["observer"] = sensing.describe()
        observer = ObserverSensing(robot, sensing, plant_config.link_geometry(robot))
    loop = LoopConfig(duration=setup.impact_time + after_impact)
    return run_loop(robot, controller, plant, loop, task_inputs, meta, progress, sensing=observer)


def calibrate_stiffness(
    robot: Robot,
    setup: CollisionSetup,
    target: float = PAPER_PEAK_NO_REACTION,
    bounds: tuple[float, float] = (1e3, 1e5),
    iterations: int = 14,
    method: str = "kkt",
) -> float:
    """Bisection on ``log k`` so that the fitted forearm's no-reaction peak is ``target`` (N).

    The peak grows monotonically with the surface stiffness; ``bounds`` must bracket it.
    """

    def peak(k: float) -> float:
        log = simulate_run(
            robot,
            setup,
            "calibration",
            False,
            stiffness=k,
            method=method,
            after_impact=0.1,
            forearm=PAPER_FIT,
        )
        return run_metrics(log.arrays())["peak_force"]

    lo, hi = math.log(bounds[0]), math.log(bounds[1])
    if not peak(math.exp(lo)) < target < peak(math.exp(hi)):
        raise InvalidInputError(f"stiffness bounds {bounds} do not bracket a {target} N peak")
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if peak(math.exp(mid)) < target:
            lo = mid
        else:
            hi = mid
    return math.exp(0.5 * (lo + hi))
