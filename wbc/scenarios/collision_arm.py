"""The collision experiment's set-up: the paper's numbers, the arms, the forearm, the controller.

What :mod:`wbc.scenarios.collision` (Section 6.2, Fig. 6) fixes before any run: where each
robot starts and which EE task it follows, the forearms it may strike
(:mod:`wbc.scenarios.forearm`), the contact admittances of the reaction runs, and the
controller every run is driven by (:func:`collision_controller`: defaults except the contact
admittance). The 1-D two-mass bound :func:`ideal_peak` is what a forearm predicts before any
controller acts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

import wbc
from wbc.controller.config import DEFAULT_PERIOD, ContactReleaseConfig
from wbc.errors import InvalidInputError, UnsupportedRobotError
from wbc.robot import Robot
from wbc.safety.effective_mass import reduced_mass
from wbc.scenarios.forearm import DEFAULT_FOREARM, PAPER_FIT, Forearm, forearm_named
from wbc.scenarios.provenance import base_value, reaction_config
from wbc.scenarios.runner import moving_start
from wbc.simulation import Capsule, Obstacle, SimulatedPlant
from wbc.simulation.soft_contact import SoftContact

#: The paper's numbers (Section 6.3).
PAPER_PEAK_NO_REACTION = 67.78
IMPACT_SPEED = 0.89
TASK_VELOCITY = np.array([2.5, 0.0])
PAIN_THRESHOLD = 50.0

#: Start configuration: the EE at (−0.95, 0.74) m; moving with the task, the link-2 tip
#: speeds up through 0.89 m/s about 0.1 s later with every joint under 50 % of its limit.
START_Q = np.array([2.37, 0.75, -0.17, -1.72])
CONTACT_LINK = 2


@dataclass(frozen=True)
class Arm:
    """Where a robot starts, the EE task it follows and the link that meets the forearm."""

    start_q: np.ndarray
    task_velocity: np.ndarray
    contact_link: int
    #: Link capsules: ``"joints"`` (the planar arm's rods) or ``"fitted"`` to the meshes.
    link_shape: str = "joints"
    #: Speed of the contact link's tip at impact (m/s): the paper's 0.89 on the planar arm.
    impact_speed: float = IMPACT_SPEED


#: The paper's planar arm, and the Panda (m = 3, gravity on; not in the paper): the arm
#: reaching forward and left, sweeping its EE along +y at 1.5 m/s (joints under 61 % of their
#: speed limits), the forearm struck by link 5 (the Panda's forearm; the origin of joint 6 is
#: its equivalent point) at 1.15 m/s — its tip starts at 1.07 m/s —, capsules fitted to the
#: Panda's collision meshes (:mod:`wbc.simulation.capsule_fit`).
ARMS = {
    "planar4": Arm(START_Q, TASK_VELOCITY, CONTACT_LINK),
    "panda": Arm(
        np.array([-0.6, 0.4, 0.0, -1.6, 0.0, 2.0, 0.8]),
        np.array([0.0, 1.5, 0.0]),
        5,
        "fitted",
        1.15,
    ),
}


def arm_of(robot: Robot) -> Arm:
    """The collision setup of ``robot``; ``ValueError`` for a robot without one."""
    if robot.name not in ARMS:
        raise InvalidInputError(
            f"the collision experiment runs on {sorted(ARMS)}, not {robot.name!r}"
        )
    return ARMS[robot.name]


def load_arm(robot_name: str) -> Robot:
    """The robot as the collision experiment drives it (the Panda's task is its EE position)."""
    if robot_name not in ARMS:
        raise UnsupportedRobotError(
            f"the collision experiment runs on {sorted(ARMS)}: use --robot "
            f"planar4 or --robot panda, not {robot_name!r}"
        )
    return wbc.load_robot(robot_name, m=None if robot_name == "planar4" else 3)


FOREARM_RADIUS = 0.04
#: How rows name the default forearm (the predicted one, :data:`wbc.scenarios.forearm.ISO`).
FOREARM_LABEL = forearm_named(DEFAULT_FOREARM).label
#: The forearm **fitted to the paper's 67.78 N** (``forearm="paper-fit"``,
#: :data:`wbc.scenarios.forearm.PAPER_FIT`): 2 kg (ISO/TS 15066's lower arm) ...
FOREARM_MASS = PAPER_FIT.mass
FOREARM_HOLD_STIFFNESS = PAPER_FIT.hold_stiffness  # N/m: yields to a sustained push ...
FOREARM_HOLD_DAMPING = PAPER_FIT.hold_damping  # N·s/m: ... resisting mostly by damping
FOREARM_ALPHA = PAPER_FIT.surface.alpha  # s/m (restitution ≈ 0.64 at 0.89 m/s)
FOREARM_EXPONENT = PAPER_FIT.surface.exponent
#: Calibrated with :func:`calibrate_stiffness` (no-reaction peak = 67.78 N), N/m^1.5.
FOREARM_STIFFNESS = PAPER_FIT.surface.stiffness
#: The fitted forearm's surface in the MuJoCo plant. MuJoCo takes no force law: the
#: impedance rises linearly from 0.001 at the surface to 0.95 at 5 cm (``solimp``), so that,
#: like the Hunt–Crossley law, the force starts at zero and stiffens with depth; the time
#: constant (``solref``, critically damped) was fitted by hand on the no-reaction run for the
#: same 67.78 N peak. See docs/mujoco.md.
FOREARM_SOFT: SoftContact = PAPER_FIT.soft  # type: ignore[assignment]

#: Contact admittances ``(M_c kg, C_c N·s/m)`` of the two reaction runs (Fig. 6).
REACTION_SETS = ((2.0, 50.0), (0.5, 200.0))

#: Release hold of the runs (s); ``None``: the controller's default release rule
#: (docs/safety_model.md), which the scenario uses.
RELEASE_HOLD: float | None = None
#: Time after impact every run lasts (s): long enough to see whether the arm strikes again
#: after the release.
AFTER_IMPACT = 2.0


@dataclass(frozen=True)
class CollisionSetup:
    """Where and when the link-2 tip meets the forearm."""

    forearm: Capsule
    impact_time: float
    impact_speed: float
    #: The arm's effective mass at the contact link's tip along its velocity (kg).
    effective_mass: float = math.nan


def collision_controller(
    robot: Robot,
    method: str,
    react: bool,
    contact_mass: float = 1.0,
    contact_damping: float = 100.0,
    clip_onset: bool = False,
    release_hold: float | None = RELEASE_HOLD,
) -> wbc.UnifiedController:
    """The controller of one run: defaults except the contact admittance (and the clip).

    The contact safety is the base configuration's (``wbc reproduce --config``) with the
    clip set: a file's other contact-safety fields (e.g. ``task_scale_rise_time``) apply."""
    release = (
        ContactReleaseConfig()
        if release_hold is None
        else ContactReleaseConfig(hold_time=release_hold)
    )
    config = reaction_config(
        method,
        react,
        contact_mass,
        contact_damping,
        period=DEFAULT_PERIOD,
        contact_release=release,
        contact_safety=replace(base_value("contact_safety"), clip_onset=clip_onset),
    )
    return wbc.UnifiedController(robot, config)


def initial_velocity(robot: Robot, method: str) -> np.ndarray:
    """``q̇ = J^I ṗ_o`` at the start (a throw-away controller, so no state leaks)."""
    arm = arm_of(robot)
    return moving_start(collision_controller(robot, method, False), arm.start_q, arm.task_velocity)


def task_inputs(t: float, plant: SimulatedPlant) -> dict:
    """The loop's inputs at ``t``: the arm's EE task velocity, in cooperative mode."""
    return {"mode": "cooperative", "task_velocity": arm_of(plant.robot).task_velocity}


def forearm_obstacle(
    setup: CollisionSetup,
    stiffness: float | None = None,
    forearm: str | Forearm = DEFAULT_FOREARM,
    hold_stiffness: float | None = None,
) -> Obstacle:
    """The forearm ``forearm`` where ``setup`` placed it; ``stiffness`` / ``hold_stiffness``
    replace its surface and hold stiffness (None: its own)."""
    chosen = forearm_named(forearm).varied(stiffness, hold_stiffness)
    return chosen.obstacle(setup.forearm, setup.effective_mass)


def ideal_peak(setup: CollisionSetup, forearm: str | Forearm = DEFAULT_FOREARM) -> float:
    """The 1-D two-mass bound ``F = v √(k μ)`` (N) of a linear spring hit at ``v``.

    ``μ = (1/m_H + 1/m_u)⁻¹`` is the reduced mass of the forearm and the arm's effective mass
    at the impact (ISO/TS 15066 Annex A's model): the peak of an undamped spring between two
    free masses, with no controller acting. For a non-linear (Hunt–Crossley) surface ``k`` is
    not defined and the bound is ``nan``.
    """
    chosen = forearm_named(forearm)
    if chosen.surface.exponent != 1.0:
        return math.nan
    mu = reduced_mass(chosen.mass, setup.effective_mass)
    return setup.impact_speed * math.sqrt(chosen.surface.stiffness * mu)
