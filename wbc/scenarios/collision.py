"""The paper's collision experiment (Section 6.2, Fig. 6) on the simulated 4-DOF planar arm.

Setup (the paper's, with what it leaves open fixed here):

* EE task ``ṗ_o = (2.5, 0) m/s`` prescribed every tick (``task_velocity``); the arm starts at
  :data:`START_Q`, already moving with the task (``q̇ = J^I ṗ_o``, Eq. 47).
* The forearm is a vertical capsule (radius 4 cm) standing still where the tip of link 2
  (the origin of joint 3, the paper's equivalent point) will pass when its speed reaches
  :data:`IMPACT_SPEED` = 0.89 m/s: it is placed from an obstacle-free rehearsal of the same
  closed loop, one link-plus-forearm radius ahead of the tip along its velocity (head-on).
* The forearm (:mod:`wbc.scenarios.forearm`) is by default the **predicted** one of ISO/TS
  15066 Annex A (2 kg, a linear 40 N/mm surface) held by the person with a relaxed arm's
  stiffness; ``forearm="paper-fit"`` is the forearm **fitted to the paper's 67.78 N** (a
  Hunt–Crossley surface, ``n = 1.5``, ``α = 0.4 s/m``, held almost free).
* Three runs: ``no_reaction`` (``react_to_contacts=False``: the EE task alone, Eq. 47),
  ``reaction_1`` and ``reaction_2`` (Eqs. 41 and 45 with the contact admittances of
  :data:`REACTION_SETS`).

Calibration of the fitted forearm only: its surface stiffness ``k`` was found once by
bisection on ``log k`` over the no-reaction run (:func:`calibrate_stiffness`) so that the
peak is the paper's 67.78 N, and frozen as :data:`FOREARM_STIFFNESS`; the test re-runs the
no-reaction case with the constant and checks the peak. The predicted forearm is not fitted
to anything; the 1-D two-mass bound ``v √(k μ)`` (:func:`ideal_peak`) is what it predicts
for a spring hit head-on, before any controller acts.

Pain threshold: :data:`PAIN_THRESHOLD` = 50 N, the usual reading of Yamada et al.'s
"unified pain tolerance limit" (the paper's ref. [25]). ISO/TS 15066 allows more on the
forearm (160 N quasi-static, 320 N transient); 50 N is the conservative reference.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import wbc
from wbc.controller.config import DEFAULT_PERIOD, ContactReleaseConfig, ContactSafetyConfig
from wbc.errors import UnsupportedRobotError
from wbc.estimation.comparison import compare_sensing
from wbc.estimation.estimator import EstimatorConfig
from wbc.estimation.sensed import ObserverSensing, SensingConfig
from wbc.robot import Robot
from wbc.safety.effective_mass import effective_mass, reduced_mass
from wbc.scenarios import collision_report, plots
from wbc.scenarios.forearm import DEFAULT_FOREARM, PAPER_FIT, Forearm, forearm_named
from wbc.scenarios.provenance import scenario_config
from wbc.scenarios.result import ScenarioResult, TableRow, progress_bar, write_summary
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.simulation import (
    Capsule,
    Obstacle,
    Plant,
    PlantConfig,
    RunLog,
    SimulatedPlant,
    make_plant,
)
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
        raise ValueError(f"the collision experiment runs on {sorted(ARMS)}, not {robot.name!r}")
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

#: Force level under which a contact counts as ended (N): the controller's default release
#: threshold. The runs use the controller's default release rule (docs/safety_model.md): the
#: forearm stays in the task's path after the release, and the contact memory, not a long
#: hold, keeps the arm from striking it again.
RELEASE_FORCE = ContactReleaseConfig().force_threshold
#: A contact has ended once its force stayed at or under :data:`RELEASE_FORCE` this long
#: (s): the controller's default release hold.
RELEASE_QUIET = ContactReleaseConfig().hold_time
#: The impact peak (the paper's Fig. 6 number) is the largest force this long after the
#: first touch (s); it comes 30–60 ms after it.
IMPACT_WINDOW = 0.12
#: Release hold of the runs (s); ``None``: the controller's default release rule
#: (docs/safety_model.md), which the scenario uses.
RELEASE_HOLD: float | None = None
#: Model mass errors of the observer sweep (signed; thresholds set for each one's size).
MASS_ERROR_SWEEP = (0.0, 0.02, -0.02, -0.05, 0.10, -0.10)
#: Time after impact every run lasts (s): long enough to see whether the arm strikes again
#: after the release.
AFTER_IMPACT = 2.0
#: A later contact is a *re-strike* if its force exceeds the smaller of this (N) ...
RESTRIKE_LIMIT = 50.0
#: ... and the larger of the first peak and this floor (N).
RESTRIKE_FLOOR = 10.0


@dataclass(frozen=True)
class CollisionSetup:
    """Where and when the link-2 tip meets the forearm."""

    forearm: Capsule
    impact_time: float
    impact_speed: float
    #: The arm's effective mass at the contact link's tip along its velocity (kg).
    effective_mass: float = math.nan


def _controller(
    robot: Robot,
    method: str,
    react: bool,
    contact_mass: float = 1.0,
    contact_damping: float = 100.0,
    clip_onset: bool = False,
    release_hold: float | None = RELEASE_HOLD,
) -> wbc.UnifiedController:
    """The controller of one run: defaults except the contact admittance (and the clip)."""
    release = (
        ContactReleaseConfig()
        if release_hold is None
        else ContactReleaseConfig(hold_time=release_hold)
    )
    return wbc.UnifiedController(
        robot,
        scenario_config(
            period=DEFAULT_PERIOD,
            method=method,
            react_to_contacts=react,
            contact_mass=contact_mass,
            contact_damping=contact_damping,
            contact_release=release,
            contact_safety=ContactSafetyConfig(clip_onset=clip_onset),
        ),
    )


def _initial_velocity(robot: Robot, method: str) -> np.ndarray:
    """``q̇ = J^I ṗ_o`` at the start (a throw-away controller, so no state leaks)."""
    arm = arm_of(robot)
    cmd = _controller(robot, method, False).step(
        arm.start_q, np.zeros(robot.nv), task_velocity=arm.task_velocity
    )
    return cmd.qdot


def _inputs(t: float, plant: SimulatedPlant) -> dict:
    return {"mode": "cooperative", "task_velocity": arm_of(plant.robot).task_velocity}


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
    plant = make_plant(plant_kind, robot, arm.start_q, _initial_velocity(robot, method), config)
    controller = _controller(robot, method, False)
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
    raise ValueError(f"the link-2 tip never reached {speed} m/s within {horizon} s")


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
        _initial_velocity(robot, method),
        plant_config,
        obstacles=[obstacle],
    )
    controller = _controller(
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
    return run_loop(robot, controller, plant, loop, _inputs, meta, progress, sensing=observer)


def run_metrics(arrays: dict[str, np.ndarray], robot: Robot | None = None) -> dict[str, float]:
    """Impact peak, impact time/speed, force 0.5 s after impact, time back under 1 N, re-strike.

    ``peak_force`` is the impact peak (within :data:`IMPACT_WINDOW` of the first touch),
    ``max_force`` the largest force of the whole run.

    The first contact ends where the force is back at or under :data:`RELEASE_FORCE` and
    stays there for :data:`RELEASE_QUIET` (the controller's release hold: a shorter dip is
    the same touch, e.g. MuJoCo's contact flickering at onset, and the controller keeps the
    contact through it); ``restrike_force`` is the largest force after that (0 if
    none), and ``restrike`` says whether it exceeds ``min(RESTRIKE_LIMIT, max(first peak,
    RESTRIKE_FLOOR))``. ``first_peak_force`` is the first contact's peak.
    """
    t = arrays["t"]
    force = np.linalg.norm(arrays["contact_force"], axis=1)
    peak_series = arrays["contact_force_peak"]
    touching = np.flatnonzero(peak_series > 0.0)
    if touching.size == 0:
        return {"peak_force": 0.0, "impact_time": math.nan}
    first = int(touching[0])
    impact_time = float(t[first])
    window = np.flatnonzero(t <= impact_time + IMPACT_WINDOW)
    peak_index = first + int(np.argmax(peak_series[first : window[-1] + 1]))
    later = t >= impact_time + 0.5
    remaining = float(force[later][0]) if later.any() else math.nan
    loud = np.flatnonzero(peak_series > RELEASE_FORCE)
    start = int(loud[0]) if loud.size else first
    end = _first_quiet_stretch(peak_series, start, _ticks(t, RELEASE_QUIET))
    first_peak = float(np.max(peak_series[start:end]))
    restrike = float(np.max(peak_series[end:])) if end < len(t) else 0.0
    restrike_limit = min(RESTRIKE_LIMIT, max(first_peak, RESTRIKE_FLOOR))
    released = end < len(t)
    out = {
        "peak_force": float(peak_series[peak_index]),
        "max_force": float(np.max(peak_series)),
        "peak_time": float(t[peak_index]),
        "impact_time": impact_time,
        "force_at_0_5s": remaining,
        "mean_force_last_0_2s": float(np.mean(force[t >= t[-1] - 0.2])),
        "time_to_release": float(t[end] - t[peak_index]) if released else math.nan,
        "released": bool(released),
        "time_above_pain": float(np.sum(peak_series > PAIN_THRESHOLD) * (t[1] - t[0])),
        "servo_saturated_ticks": int(np.sum(arrays["tau_saturated"].any(axis=1))),
        # A joint at its torque limit during the impact: the peak is the servo's there.
        "impact_saturated_ticks": int(
            np.sum(arrays["tau_saturated"][first : window[-1] + 1].any(axis=1))
        ),
        "first_peak_force": first_peak,
        "first_contact_end": float(t[end]) if end < len(t) else math.nan,
        "restrike_force": restrike,
        "restrike_limit": restrike_limit,
        "restrike": bool(end < len(t) and restrike > restrike_limit),
        "logged_after_impact": float(t[-1] - impact_time),
    }
    if robot is not None:
        # Speed of the link-2 tip at the tick before first contact.
        k = max(first - 1, 0)
        J, _ = robot.contact_jacobian(arm_of(robot).contact_link, q=arrays["q"][k])
        out["impact_speed"] = float(np.linalg.norm(J @ arrays["qdot"][k]))
    return out


def _ticks(t: np.ndarray, duration: float) -> int:
    """Number of log samples spanning ``duration`` (at least 1)."""
    step = float(t[1] - t[0]) if t.size > 1 else DEFAULT_PERIOD
    return max(1, int(round(duration / step)))


def _first_quiet_stretch(series: np.ndarray, start: int, length: int) -> int:
    """First index ≥ ``start`` opening ``length`` samples at or under :data:`RELEASE_FORCE`.

    A quiet stretch cut short by the end of the log counts too (the contact had ended as far
    as the log shows); ``len(series)`` when the force never drops.
    """
    quiet = series <= RELEASE_FORCE
    run = 0
    for k in range(start, series.size):
        run = run + 1 if quiet[k] else 0
        if run == length or (run and k == series.size - 1):
            return k - run + 1
    return series.size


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
        raise ValueError(f"stiffness bounds {bounds} do not bracket a {target} N peak")
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if peak(math.exp(mid)) < target:
            lo = mid
        else:
            hi = mid
    return math.exp(0.5 * (lo + hi))


def _fmt(value: float, unit: str = "", digits: int = 1) -> str:
    return "—" if value is None or not math.isfinite(value) else f"{value:.{digits}f}{unit}"


def reproduce(
    out_dir: Path,
    robot_name: str = "planar4",
    method: str = "kkt",
    quick: bool = False,
    progress: bool = True,
    plant: str = "pinocchio",
    sensing: str = "ideal",
    forearm: str = DEFAULT_FOREARM,
) -> ScenarioResult:
    """Fig. 6: the three runs, their logs, the plot and the summary, under ``out_dir``.

    ``forearm``: ``"iso"`` (predicted, default) or ``"paper-fit"`` (fitted to the paper's
    67.78 N), :mod:`wbc.scenarios.forearm`. Unless ``quick``, the sensitivity of the peaks
    to the tissue and hold stiffness is plotted too (:mod:`wbc.scenarios.collision_report`).

    ``quick`` only skips the observer's model-error sweep: every run lasts
    :data:`AFTER_IMPACT` past the impact, which the re-strike check needs.
    ``sensing="observer"`` also reruns the three with contacts estimated from the joint
    torques (``*_observer.npz``) and compares them with ideal sensing
    (:mod:`wbc.estimation.comparison`); ideal sensing stays the default.
    """
    if sensing not in ("ideal", "observer"):
        raise ValueError(f"unknown sensing {sensing!r}: use ideal or observer")
    chosen = forearm_named(forearm)
    robot = load_arm(robot_name)
    setup = collision_setup(robot, method, plant)
    after = AFTER_IMPACT
    runs = (
        [("no_reaction", False, 1.0, 100.0, False)]
        + [(f"reaction_{i}", True, m, c, False) for i, (m, c) in enumerate(REACTION_SETS, start=1)]
        + [
            (f"reaction_{i}_clip", True, m, c, True)
            for i, (m, c) in enumerate(REACTION_SETS, start=1)
        ]
    )
    ticks = int(round((setup.impact_time + after) / DEFAULT_PERIOD)) * len(runs)
    logs, metrics, files = [], {}, []
    with progress_bar(ticks, "collision", progress) as advance:
        for name, react, m_c, c_c, clip in runs:
            log = simulate_run(
                robot,
                setup,
                name,
                react,
                m_c,
                c_c,
                method=method,
                after_impact=after,
                progress=advance,
                plant_kind=plant,
                clip_onset=clip,
                forearm=chosen,
            )
            files.append(log.save(out_dir / f"{name}.npz"))
            arrays = log.arrays()
            logs.append((name, arrays))
            metrics[name] = run_metrics(arrays, robot) | {
                "contact_mass": m_c if react else None,
                "contact_damping": c_c if react else None,
            }
    comparison: dict[str, dict] = {}
    if sensing == "observer":
        observer_rows, comparison, observer_files = _observer_runs(
            robot,
            setup,
            [run[:4] for run in runs if not run[4]],
            dict(logs),
            method,
            after,
            plant,
            out_dir,
            progress,
            quick,
            chosen,
        )
        files += observer_files
    no_reaction = logs[0][1]
    impact = metrics["no_reaction"]["impact_time"]
    k = int(np.argmin(np.abs(no_reaction["t"] - impact)))
    drawn = Plant(
        robot,
        no_reaction["q"][k],  # the arm at impact, for the figure
        config=PlantConfig(link_shape=arm_of(robot).link_shape),
    )
    arm = drawn.geometry.segments(_placed(drawn))
    labels = (
        [f"no reaction ({chosen.label})"]
        + [
            f"reaction {i}: M_c={m:g} kg, C_c={c:g} N·s/m"
            for i, (m, c) in enumerate(REACTION_SETS, start=1)
        ]
        + [f"reaction {i}, onset clipped" for i in range(1, len(REACTION_SETS) + 1)]
    )
    files.append(
        plots.collision_figure(
            [(lab, arr) for lab, (_, arr) in zip(labels, logs, strict=True)],
            impact,
            PAIN_THRESHOLD,
            PAPER_PEAK_NO_REACTION,
            arm,
            forearm_obstacle(setup, forearm=chosen).to_dict(),
            no_reaction["ee_pos"],
            out_dir / "fig6_collision_force.png",
        )
    )
    summary = {
        "robot": robot_name,
        "method": method,
        "plant": plant,
        "pain_threshold": PAIN_THRESHOLD,
        "forearm": chosen.describe(),
        "effective_mass": setup.effective_mass,
        "ideal_peak": ideal_peak(setup, chosen),
        "impact_speed_paper": IMPACT_SPEED,
        "paper_peak_no_reaction": PAPER_PEAK_NO_REACTION,
        "runs": metrics,
        "sensing": sensing,
    }
    if comparison:
        summary["observer"] = comparison
    if not quick:
        sensitivity = collision_report.sensitivity(robot, setup, chosen, method, plant)
        summary["sensitivity"] = sensitivity
        files.append(
            plots.sensitivity_figure(sensitivity, chosen.label, out_dir / "sensitivity.png")
        )
    files.append(write_summary(out_dir / "summary.json", summary))
    table = collision_report.table(
        metrics, robot, setup, chosen, plant, _release_rule(), summary.get("sensitivity")
    )
    if sensing == "observer":
        table += observer_rows
    return ScenarioResult("collision", summary, tuple(table), tuple(files))


def _observer_runs(
    robot, setup, runs, ideal_logs, method, after, plant, out_dir, progress, quick, forearm
) -> tuple[list[TableRow], dict[str, dict], list[Path]]:
    """The runs again with observer sensing, their logs and the comparison rows.

    The shipped set-up (:class:`~wbc.estimation.sensed.SensingConfig`): the estimator's
    masses 5 % heavy, a believed friction the plant lacks, torque noise, thresholds for 5 %.
    Unless ``quick``, reaction 1 is rerun for the model errors of :data:`MASS_ERROR_SWEEP`.
    """
    config = SensingConfig()
    # The three runs of Fig. 6 (the onset-clipped variants are not rerun).
    runs = [run[:4] for run in runs if not (len(run) > 4 and run[4])]
    ticks = int(round((setup.impact_time + after) / DEFAULT_PERIOD)) * len(runs)
    rows: list[TableRow] = []
    comparison: dict[str, dict] = {}
    files: list[Path] = []
    with progress_bar(ticks, "collision (observer)", progress) as advance:
        for name, react, m_c, c_c in runs:
            log = simulate_run(
                robot,
                setup,
                name,
                react,
                m_c,
                c_c,
                method=method,
                after_impact=after,
                progress=advance,
                plant_kind=plant,
                sensing=config,
                forearm=forearm,
            )
            files.append(log.save(out_dir / f"{name}_observer.npz"))
            comparison[name] = compare_sensing(ideal_logs[name], log.arrays())
    comparison["config"] = config.describe()
    label = {"no_reaction": "no reaction"} | {
        f"reaction_{i}": f"reaction {i}" for i in range(1, len(REACTION_SETS) + 1)
    }
    for name, *_ in runs:
        c = comparison[name]
        rows.append(
            TableRow(
                f"observer, {label[name]}: peak force, ideal → observer (N)",
                "—",
                f"{c['ideal_peak_force']:.1f} → {c['observer_peak_force']:.1f}"
                f" ({100 * (c['peak_ratio'] - 1):+.0f} %)",
            )
        )
        rows.append(
            TableRow(
                f"observer, {label[name]}: detection delay (ms)",
                "—",
                _fmt(1e3 * c["detection_delay"]),
            )
        )
        rows.append(
            TableRow(
                f"observer, {label[name]}: right link / point error / force error (median)",
                "—",
                f"{100 * c.get('right_link_share', math.nan):.0f} % / "
                f"{1e3 * c.get('point_error_median', math.nan):.1f} mm / "
                f"{c.get('force_error_median', math.nan):.1f} N",
            )
        )
        rows.append(
            TableRow(
                f"observer, {label[name]}: re-strikes ideal / observer (largest, N)",
                "—",
                f"{c['ideal_restrikes']} ({c['ideal_restrike_peak']:.1f}) / "
                f"{c['observer_restrikes']} ({c['observer_restrike_peak']:.1f})",
            )
        )
        rows.append(
            TableRow(f"observer, {label[name]}: false detections", "0", f"{c['false_detections']}")
        )
    if not quick:
        # Reaction 1 under other model errors, thresholds set for each error's size.
        name, react, m_c, c_c = runs[1]
        sweep = {}
        for error in MASS_ERROR_SWEEP:
            sweep_config = SensingConfig(
                mass_error=error, estimator=EstimatorConfig(mass_error=abs(error))
            )
            log = simulate_run(
                robot,
                setup,
                name,
                react,
                m_c,
                c_c,
                method=method,
                after_impact=after,
                plant_kind=plant,
                sensing=sweep_config,
                forearm=forearm,
            )
            c = compare_sensing(ideal_logs[name], log.arrays())
            sweep[f"{error:+.2f}"] = c
            rows.append(
                TableRow(
                    f"observer, reaction 1, model masses {100 * error:+.0f} %: delay / peak / "
                    "false detections",
                    "—",
                    f"{_fmt(1e3 * c['detection_delay'])} ms / {c['observer_peak_force']:.1f} N / "
                    f"{c['false_detections']}",
                )
            )
        comparison["mass_error_sweep"] = sweep
    return rows, comparison, files


def _release_rule() -> str:
    rule = (
        ContactReleaseConfig()
        if RELEASE_HOLD is None
        else ContactReleaseConfig(hold_time=RELEASE_HOLD)
    )
    default = " (controller default)" if RELEASE_HOLD is None else ""
    return f"{rule.force_threshold:g} N for {rule.hold_time * 1e3:g} ms{default}"


def _placed(plant: Plant):
    """The plant's data with placements at its current ``q`` (for drawing)."""
    plant.ee_position()  # forward kinematics + frames on the plant's own data
    return plant.data
