"""The ISO/TS 15066 scenario's set-up: the predicted forearm, the arms, where the forearm stands.

What :mod:`wbc.scenarios.iso15066` fixes before its two runs: the body region and its
forearm (ISO/TS 15066 Annex A, :data:`FOREARM`), each robot's start, goal and task speed
(:data:`SETUPS`), the controller of a run (:func:`controller`, limited or not), and the
forearm's place, found from an obstacle-free rehearsal of a run where the two-mass model
predicts the hardest hit (:func:`place_forearm`): the unlimited run's for both runs when the
limit scales the task (the closed forms: the same joint path), each run's own when it is
held by inequality rows (the QP methods: the rows change the joint path, :func:`uses_rows`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import wbc
from wbc.defaults import DEFAULT_PERIOD
from wbc.errors import InvalidInputError, UnsupportedRobotError
from wbc.robot import Robot
from wbc.safety import BODY_MODEL, effective_mass, predicted_peak_force
from wbc.safety.pfl_config import PowerForceLimitingConfig
from wbc.scenarios.forearm import SKIN_DAMPING, SKIN_MASS
from wbc.simulation import Capsule, HuntCrossley, Obstacle, Plant, capsule_contact
from wbc.simulation.skin import SpringSkin

REGION = "forearm_wrist"
FOREARM = BODY_MODEL[REGION]
FOREARM_RADIUS = 0.04
#: The person's hold on the forearm: no spring back into the arm's path, a damper that stops
#: the knocked forearm within ~0.25 s (N/m, N·s/m).
FOREARM_HOLD_STIFFNESS = 0.0
FOREARM_HOLD_DAMPING = 8.0
#: EE task speed (m/s), the link whose far end meets the forearm, start, goal offset (m).
SETUPS = {
    "planar4": (2.5, 3, np.array([2.37, 0.75, -0.17, -1.72]), np.array([1.4, 0.0])),
    "panda": (2.0, 6, np.array([-1.0, 0.3, 0.0, -1.6, 0.0, 1.9, 0.8]), np.array([0.0, 0.9, 0.0])),
}
SLOW_DISTANCE = 0.1  # m: the task slows down linearly over this last stretch
ARRIVAL_TOLERANCE = 2e-3  # m
PERIOD = DEFAULT_PERIOD
#: Run length (s): the limited run arrives, then settles for over 0.5 s. After the hit the
#: contact memory and the contact zone keep the arm slow near the forearm
#: (docs/safety_model.md), which delays the arrival by about two seconds (planar4 limited:
#: 2.909 s with the zones, 2.126 s before them).
DURATION = 3.5
#: MuJoCo surface: the ISO spring as a sprung skin (wbc.simulation.skin), the same as the
#: collision scenario's predicted forearm: its mass (kg) and damper (N·s/m).
MUJOCO_SKIN_MASS = SKIN_MASS
MUJOCO_SKIN_DAMPING = SKIN_DAMPING
PLANT_KINDS = ("pinocchio", "mujoco")


@dataclass(frozen=True)
class Iso15066Setup:
    """Where the forearm stands and what the rehearsal predicted there."""

    robot: Robot
    goal: np.ndarray
    task_speed: float
    contact_link: int
    forearm: Capsule
    impact_time: float
    impact_speed: float
    effective_mass: float
    predicted_peak: float
    #: The rehearsal's EE arrival without the forearm (s; nan if it never arrived).
    free_arrival: float = math.nan
    #: Whose rehearsal placed the forearm: the limited run's (True) or the unlimited one's.
    limited: bool = False


@dataclass(frozen=True)
class Candidate:
    """A place for the forearm: a link's far end at a tick, head-on."""

    force: float  # the two-mass model's predicted peak there (N)
    tick: int
    link: int
    point: np.ndarray  # world (m)
    direction: np.ndarray  # unit velocity of the point
    speed: float  # m/s
    mass: float  # the robot's effective mass along the velocity (kg)


@dataclass(frozen=True)
class Rehearsal:
    """One obstacle-free run: the candidate hits, the sweep, the arrival."""

    goal: np.ndarray
    candidates: list[Candidate]
    sweep: list[list[Capsule]]
    arrival: float
    reach: tuple[float, ...]  # per link, its radius plus the forearm's (m)


def uses_rows(method: str) -> bool:
    """The controller holds the limits as QP inequality rows (else it scales the task)."""
    return bool(wbc.make_solver(method).is_qp)


def load(robot_name: str) -> Robot:
    """The robot as the scenario drives it; ``UnsupportedRobotError`` without a set-up."""
    if robot_name not in SETUPS:
        raise UnsupportedRobotError(
            f"the iso15066 scenario runs on {sorted(SETUPS)}, not {robot_name!r}"
        )
    return wbc.load_robot(robot_name, m=None if robot_name == "planar4" else 3)


def task_velocity(robot: Robot, q: np.ndarray, goal: np.ndarray, speed: float) -> np.ndarray:
    """Straight to the goal at ``speed``, slowing linearly over :data:`SLOW_DISTANCE`."""
    error = goal - robot.ee_pose(q)
    distance = float(np.linalg.norm(error))
    if distance < 1e-12:
        return np.zeros_like(error)
    return speed * min(1.0, distance / SLOW_DISTANCE) * error / distance


def pfl_config() -> PowerForceLimitingConfig:
    """Power and force limiting with the forearm region on every link."""
    return PowerForceLimitingConfig(default_region=REGION)


def controller(robot: Robot, limited: bool, method: str = "kkt") -> wbc.UnifiedController:
    """The controller of a run: defaults, with :func:`pfl_config` if ``limited``."""
    return wbc.UnifiedController(
        robot,
        wbc.ControllerConfig(
            period=PERIOD,
            method=method,
            power_force_limiting=pfl_config() if limited else None,
        ),
    )


def point_velocity(robot: Robot, link: int, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """Velocity (3-D, m/s) of ``link``'s far end, the equivalent point."""
    J, _ = robot.contact_jacobian(link, q=q)
    v = np.zeros(3)
    k = 2 if robot.kind == "planar" else 3
    v[:k] = (J @ qdot)[:k]
    return v


def start_velocity(
    robot: Robot,
    q0: np.ndarray,
    goal: np.ndarray,
    speed: float,
    method: str,
    limited: bool = False,
) -> np.ndarray:
    """``q̇`` at the start: already moving with the run's task command (throw-away
    controller, limited or not like the run)."""
    return (
        controller(robot, limited, method)
        .step(q0, np.zeros(robot.nv), task_velocity=task_velocity(robot, q0, goal, speed))
        .qdot
    )


def forearm_capsule(
    robot: Robot, point: np.ndarray, direction: np.ndarray, reach: float
) -> Capsule:
    """The forearm one ``reach`` ahead of ``point`` along ``direction``, across the motion."""
    centre = point + reach * direction
    axis = np.array([0.0, 0.0, 1.0])  # vertical: across a planar arm's plane
    if robot.kind != "planar":  # level and across the motion
        axis = np.cross(direction, [0.0, 0.0, 1.0])
        norm = float(np.linalg.norm(axis))
        axis = axis / norm if norm > 1e-6 else np.array([1.0, 0.0, 0.0])
    return Capsule(centre - 0.12 * axis, centre + 0.12 * axis, FOREARM_RADIUS)


def first_touch(sweep: list[list[Capsule]], forearm: Capsule) -> int | None:
    """The link (1-based) that touches ``forearm`` first along the rehearsed sweep.

    ``None`` if none does, or if one already does at the start (no place to stand).
    """
    if sweep and any(capsule_contact(c, forearm) is not None for c in sweep[0]):
        return None
    for capsules in sweep:
        for link, capsule in enumerate(capsules, start=1):
            if capsule_contact(capsule, forearm) is not None:
                return link
    return None


def rehearse(
    robot: Robot, method: str = "kkt", limited: bool = False, every_link: bool = False
) -> Rehearsal:
    """The run without the forearm, until the EE arrives: candidates for the forearm's place.

    A candidate is a link's far end at a tick, head-on (moving along its velocity), with the
    two-mass model's predicted peak there: the contact link's of :data:`SETUPS`, or with
    ``every_link`` every link's but the last (the EE's).
    """
    speed, contact_link, q0, offset = SETUPS[robot.name]
    # Not the EE's own link: the EE struck head-on knocks the forearm along the task's path
    # to the goal, and then meets it again and again (each touch restarting the contact
    # memory): the planar QP run's EE was still 0.46 m short when the run ended.
    links = range(1, robot.nv) if every_link else (contact_link,)
    goal = robot.ee_pose(q0) + offset
    plant = Plant(robot, q0, start_velocity(robot, q0, goal, speed, method, limited))
    ctrl = controller(robot, limited, method)
    candidates, sweep = [], []
    arrival = math.nan
    for k in range(int(round(DURATION / PERIOD))):
        sweep.append(plant.link_capsules())
        for link in links:
            v = point_velocity(robot, link, plant.q, plant.qdot)
            s = float(np.linalg.norm(v))
            if s > 1e-6:
                point = robot.equivalent_point(link, plant.q)
                m_u = effective_mass(robot, plant.q, link, point, v)
                force = predicted_peak_force(REGION, m_u, s)
                candidates.append(Candidate(force, k, link, point, v / s, s, m_u))
        if np.linalg.norm(goal - robot.ee_pose(plant.q)) < ARRIVAL_TOLERANCE:
            arrival = k * PERIOD
            break
        cmd = ctrl.step(
            plant.q,
            plant.qdot,
            mode="autonomous",
            target=goal,
            task_velocity=task_velocity(robot, plant.q, goal, speed),
        )
        plant.advance(cmd.qdot, PERIOD)
    radii = tuple(float(r) + FOREARM_RADIUS for r in plant.geometry.radii)
    return Rehearsal(goal, candidates, sweep, arrival, radii)


def place_forearm(
    robot: Robot, method: str = "kkt", limited: bool = False, every_link: bool = False
) -> Iso15066Setup:
    """Rehearse a run (the unlimited one by default) without the forearm; place it where
    the hit is hardest.

    Candidates (:func:`rehearse`: the contact link's, or every link's) are ranked by the
    two-mass model's predicted peak; the first one whose link (not another one) touches it
    first along the rehearsed sweep is taken, the forearm one link-plus-forearm radius
    ahead of it. If the contact link has no such place on this path (every forearm ahead
    of it is met first by another link, as on the Panda's OSQP path, which differs from
    ProxSuite's after the first ticks), every link's candidates but the
    EE's are ranked instead, as for a limited run on the QP route.
    """
    speed = SETUPS[robot.name][0]
    run = rehearse(robot, method, limited, every_link)
    place = hardest_place(robot, run)
    if place is None and not every_link:
        run = rehearse(robot, method, limited, every_link=True)
        place = hardest_place(robot, run)
    if place is None:
        raise InvalidInputError("no place where the candidate's link meets the forearm first")
    c, forearm = place
    return Iso15066Setup(
        robot,
        run.goal,
        speed,
        c.link,
        forearm,
        c.tick * PERIOD,
        c.speed,
        c.mass,
        c.force,
        run.arrival,
        limited,
    )


def hardest_place(robot: Robot, run: Rehearsal) -> tuple[Candidate, Capsule] | None:
    """The candidate with the highest predicted peak whose own link touches its forearm
    first along the sweep, and that forearm; ``None`` if no candidate does."""
    for c in sorted(run.candidates, key=lambda c: -c.force):
        forearm = forearm_capsule(robot, c.point, c.direction, run.reach[c.link - 1])
        if first_touch(run.sweep, forearm) == c.link:
            return c, forearm
    return None


def mujoco_surface(setup: Iso15066Setup) -> SpringSkin:
    """MuJoCo's forearm surface: ISO's 40 N/mm as joint springs under a light skin.

    The spring is a MuJoCo joint spring, not the soft contact's ``solref``, so its force is
    ``K δ`` whatever the effective mass or the servo's push (wbc.simulation.skin); the
    stiffness MuJoCo gave is measured in the run (``peak_contact``: force over the skin's
    compression plus the contact's penetration). ``setup`` is kept for callers.
    """
    del setup
    return SpringSkin(FOREARM.stiffness, MUJOCO_SKIN_DAMPING, MUJOCO_SKIN_MASS)


def forearm_obstacle(setup: Iso15066Setup) -> Obstacle:
    """ISO's predicted forearm: 2 kg, a linear 40 N/mm spring surface, no damping."""
    return Obstacle(
        "forearm",
        setup.forearm,
        HuntCrossley(FOREARM.stiffness, exponent=1.0, alpha=0.0),
        mass=FOREARM.human_mass,
        hold_stiffness=FOREARM_HOLD_STIFFNESS,
        hold_damping=FOREARM_HOLD_DAMPING,
        soft=mujoco_surface(setup),
    )
