"""ISO/TS 15066 power and force limiting: the same collision, unlimited and limited.

The arm drives its EE in a straight line to a goal at the task's full speed
(:data:`TASK_SPEED`, prescribed every tick as ``ṗ_o``, slowing down over the last
:data:`SLOW_DISTANCE` only). A person's forearm stands in the path of a link: the
*predicted ISO forearm* of ISO/TS 15066:2016 Annex A (Tables A.2/A.3: 2 kg effective mass,
40 N/mm effective spring constant, 320 N transient and 160 N quasi-static limits), modelled
as a free 2 kg capsule with a linear undamped spring surface, held only by a weak
spring-damper (the person yields). It is placed from an obstacle-free rehearsal of the
unlimited run, one link-plus-forearm radius ahead of the contact link's far end at the tick
where the impact force the two-mass model predicts there is largest (head-on).

Two runs, both with the contact reaction on (default contact admittance):

* ``unlimited``: the controller as configured elsewhere: the first force peak is over before
  the reaction can act and exceeds the forearm's transient limit;
* ``limited``: ``ControllerConfig.power_force_limiting`` with the forearm region on every
  link (direction toward the person unknown: every direction is limited). The task is
  slowed wherever a point would hit too hard; the peak stays under 320 N and the EE still
  reaches its goal, later.

The joint path is the same in both runs (the task is only scaled in time), so the same
link meets the same forearm at the same place.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import wbc
from wbc.defaults import DEFAULT_PERIOD
from wbc.errors import UnsupportedRobotError
from wbc.robot import Robot
from wbc.safety import BODY_MODEL, effective_mass, predicted_peak_force, reduced_mass
from wbc.safety.pfl_config import PowerForceLimitingConfig
from wbc.scenarios.result import ScenarioResult, TableRow, progress_bar, write_summary
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.simulation import (
    REQUIRED_KEYS,
    Capsule,
    HuntCrossley,
    Obstacle,
    Plant,
    RunLog,
    SimulatedPlant,
    capsule_contact,
    make_plant,
)
from wbc.simulation.soft_contact import SoftContact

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
#: contact memory keeps the struck link slow near the forearm (docs/safety_model.md), which
#: delays the arrival by about a second.
DURATION = 2.8
#: MuJoCo surface: constant impedance ``d`` and the damping ratio (ISO's spring is undamped;
#: MuJoCo's soft constraint needs some).
MUJOCO_IMPEDANCE = 0.99
MUJOCO_DAMPRATIO = 0.05
PLANT_KINDS = ("pinocchio", "mujoco")
#: After this long past the force peak, a force is a later contact, not the impact (s).
QUASI_STATIC_AFTER = 0.1
#: The quasi-static (clamping) force is the largest force in this last stretch of a run (s).
SETTLED_WINDOW = 0.5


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


def load(robot_name: str) -> Robot:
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
    return PowerForceLimitingConfig(default_region=REGION)


def controller(robot: Robot, limited: bool, method: str = "kkt") -> wbc.UnifiedController:
    return wbc.UnifiedController(
        robot,
        wbc.ControllerConfig(
            period=PERIOD,
            method=method,
            power_force_limiting=pfl_config() if limited else None,
        ),
    )


def _point_velocity(robot: Robot, link: int, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    J, _ = robot.contact_jacobian(link, q=q)
    v = np.zeros(3)
    k = 2 if robot.kind == "planar" else 3
    v[:k] = (J @ qdot)[:k]
    return v


def _start(robot: Robot, q0: np.ndarray, goal: np.ndarray, speed: float, method: str) -> np.ndarray:
    """``q̇`` at the start: already moving with the unlimited task (throw-away controller)."""
    return (
        controller(robot, False, method)
        .step(q0, np.zeros(robot.nv), task_velocity=task_velocity(robot, q0, goal, speed))
        .qdot
    )


def _forearm_capsule(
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


def _first_touch(sweep: list[list[Capsule]], forearm: Capsule) -> int | None:
    """The link (1-based) that touches ``forearm`` first along the rehearsed sweep."""
    for capsules in sweep:
        for link, capsule in enumerate(capsules, start=1):
            if capsule_contact(capsule, forearm) is not None:
                return link
    return None


def place_forearm(robot: Robot, method: str = "kkt") -> Iso15066Setup:
    """Rehearse the unlimited run without the forearm; place it where the hit is hardest.

    Candidates are the contact link's far end at every tick, head-on (one link-plus-forearm
    radius ahead along its velocity), ranked by the two-mass model's predicted peak; the
    first candidate that the contact link (not another one) touches first along the
    rehearsed sweep is taken.
    """
    speed, link, q0, offset = SETUPS[robot.name]
    goal = robot.ee_pose(q0) + offset
    plant = Plant(robot, q0, _start(robot, q0, goal, speed, method))
    ctrl = controller(robot, False, method)
    reach = plant.geometry.radii[link - 1] + FOREARM_RADIUS
    candidates, sweep = [], []
    for k in range(int(round(DURATION / PERIOD))):
        sweep.append(plant.link_capsules())
        v = _point_velocity(robot, link, plant.q, plant.qdot)
        s = float(np.linalg.norm(v))
        if s > 1e-6:
            point = robot.equivalent_point(link, plant.q)
            m_u = effective_mass(robot, plant.q, link, point, v)
            candidates.append((predicted_peak_force(REGION, m_u, s), k, point, v / s, s, m_u))
        if np.linalg.norm(goal - robot.ee_pose(plant.q)) < ARRIVAL_TOLERANCE:
            break
        cmd = ctrl.step(
            plant.q,
            plant.qdot,
            mode="autonomous",
            target=goal,
            task_velocity=task_velocity(robot, plant.q, goal, speed),
        )
        plant.advance(cmd.qdot, PERIOD)
    for force, k, point, direction, s, m_u in sorted(candidates, key=lambda c: -c[0]):
        forearm = _forearm_capsule(robot, point, direction, reach)
        if _first_touch(sweep, forearm) == link:
            return Iso15066Setup(robot, goal, speed, link, forearm, k * PERIOD, s, m_u, force)
    raise ValueError(f"no place where link {link} meets the forearm first")


def mujoco_surface(setup: Iso15066Setup) -> SoftContact:
    """MuJoCo's forearm surface: 40 N/mm at the planned impact, lightly damped.

    MuJoCo's contact force is ``≈ d μ (k_ref δ + b_ref δ̇)`` with ``μ`` the effective mass
    along the normal, here the two-mass reduced mass ``(1/m_H + 1/m_u)⁻¹`` of the rehearsal.
    With ``solref = (timeconst, dampratio)``, ``d μ k_ref = μ / (d timeconst² dampratio²)``,
    so ``timeconst = √(μ / (d k)) / dampratio`` gives ``k`` = 40 N/mm at that ``μ``; the
    stiffness MuJoCo actually gave is measured in the run (``peak_contact``).
    """
    d = MUJOCO_IMPEDANCE
    mu = reduced_mass(FOREARM.human_mass, setup.effective_mass)
    timeconst = math.sqrt(mu / (d * FOREARM.stiffness)) / MUJOCO_DAMPRATIO
    return SoftContact(solref=(timeconst, MUJOCO_DAMPRATIO), solimp=(d, d, 0.001, 0.5, 2.0))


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


class _Recorder:
    """Passes ``step`` through and keeps each tick's power-and-force-limiting report."""

    def __init__(self, ctrl: wbc.UnifiedController) -> None:
        self.ctrl, self.scale, self.reaction_over = ctrl, [], []

    def step(self, *args, **kwargs):
        cmd = self.ctrl.step(*args, **kwargs)
        report = cmd.power_force_limit
        self.scale.append(1.0 if report is None else report.scale)
        self.reaction_over.append(False if report is None else report.reaction_over_limit)
        return cmd


def simulate_run(
    setup: Iso15066Setup,
    limited: bool,
    method: str = "kkt",
    progress: Callable[[int], None] | None = None,
    plant_kind: str = "pinocchio",
) -> dict[str, np.ndarray]:
    """One run; the log's arrays (the usual keys plus ``pfl_scale``, ``pfl_reaction_over``)."""
    robot = setup.robot
    q0 = SETUPS[robot.name][2]
    obstacle = forearm_obstacle(setup)
    plant = make_plant(
        plant_kind,
        robot,
        q0,
        _start(robot, q0, setup.goal, setup.task_speed, method),
        obstacles=[obstacle],
    )
    recorder = _Recorder(controller(robot, limited, method))
    name = "limited" if limited else "unlimited"
    meta = {
        "robot": robot.name,
        "plant": plant_kind,
        "scenario": "iso15066",
        "run": name,
        "method": method,
        "power_force_limiting": limited,
        "region": REGION,
        "task_speed": setup.task_speed,
        "goal": setup.goal.tolist(),
        "contact_link": setup.contact_link,
        "obstacles": [obstacle.to_dict()],
        "transient_limit": FOREARM.transient_force,
        "quasi_static_limit": FOREARM.quasi_static_force,
        "predicted_peak_unlimited": setup.predicted_peak,
        "impact_time_planned": setup.impact_time,
    }

    def inputs(_t: float, p: SimulatedPlant) -> dict:
        return {
            "mode": "autonomous",
            "target": setup.goal,
            "task_velocity": task_velocity(robot, p.q, setup.goal, setup.task_speed),
        }

    log: RunLog = run_loop(
        robot, recorder, plant, LoopConfig(period=PERIOD, duration=DURATION), inputs, meta, progress
    )
    arrays = log.arrays()
    arrays["pfl_scale"] = np.array(recorder.scale)
    arrays["pfl_reaction_over"] = np.array(recorder.reaction_over)
    peak = getattr(plant, "peak_contact", None)  # MuJoCo: (‖F‖, penetration, t) at the peak
    if peak is not None and peak[1] > 0.0:
        arrays["mujoco_peak_stiffness"] = np.array(peak[0] / peak[1])
    return arrays


def save(arrays: dict[str, np.ndarray], path: Path) -> Path:
    missing = [k for k in REQUIRED_KEYS if k not in arrays]
    if missing:
        raise ValueError(f"run log lacks required keys {missing}")
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays)
    return path


def run_metrics(arrays: dict[str, np.ndarray], goal: np.ndarray, planar: bool) -> dict:
    """Peak force, quasi-static force after it, arrival time, the least task scale."""
    t = arrays["t"]
    peaks = arrays["contact_force_peak"]
    force = np.linalg.norm(arrays["contact_force"], axis=1)
    touching = np.flatnonzero(peaks > 0.0)
    ee = arrays["ee_pos"][:, :2] if planar else arrays["ee_pos"]
    error = np.linalg.norm(ee - goal, axis=1)
    inside = error < ARRIVAL_TOLERANCE
    # Arrival: the first tick from which the EE stays within the tolerance.
    after = np.flatnonzero(~inside)
    arrival = math.nan
    if inside[-1]:
        arrival = float(t[after[-1] + 1]) if after.size else float(t[0])
    out = {
        "peak_force": float(peaks.max()) if touching.size else 0.0,
        "impact_time": float(t[touching[0]]) if touching.size else math.nan,
        "arrival_time": arrival,
        "final_goal_error": float(error[-1]),
        "min_task_scale": float(arrays["pfl_scale"].min()),
        "reaction_over_limit_ticks": int(arrays["pfl_reaction_over"].sum()),
    }
    if touching.size:
        k = int(np.argmax(peaks))
        later = t >= t[k] + QUASI_STATIC_AFTER
        out["peak_time"] = float(t[k])
        out["force_after_peak"] = float(force[later].max()) if later.any() else 0.0
    # Quasi-static (clamping) force: what still presses once the motion has settled.
    settled = t >= t[-1] - SETTLED_WINDOW
    out["quasi_static_force"] = float(force[settled].max())
    return out


def _fmt(value: float | None, digits: int = 1) -> str:
    return "—" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def reproduce(
    out_dir: Path,
    robot_name: str = "planar4",
    method: str = "kkt",
    quick: bool = False,
    progress: bool = True,
    plant: str = "pinocchio",
) -> ScenarioResult:
    """Both runs on ``plant``; logs under ``out_dir/<robot>-<plant>/``.

    The forearm is placed from a rehearsal on the Pinocchio plant (the two plants follow the
    same joint trajectory until a contact).
    """
    del quick  # the runs are as short as the limited arrival allows
    if plant not in PLANT_KINDS:
        raise ValueError(f"unknown plant {plant!r}; choose from {list(PLANT_KINDS)}")
    robot = load(robot_name)
    setup = place_forearm(robot, method)
    folder = Path(out_dir) / f"{robot_name}-{plant}"
    files, metrics = [], {}
    ticks = 2 * int(round(DURATION / PERIOD))
    with progress_bar(ticks, "iso15066", progress) as advance:
        for limited in (False, True):
            name = "limited" if limited else "unlimited"
            arrays = simulate_run(setup, limited, method, advance, plant)
            files.append(save(arrays, folder / f"{name}.npz"))
            metrics[name] = run_metrics(arrays, setup.goal, robot.kind == "planar")
            if "mujoco_peak_stiffness" in arrays:
                metrics[name]["contact_stiffness_at_peak"] = float(arrays["mujoco_peak_stiffness"])
    summary = {
        "robot": robot_name,
        "plant": plant,
        "method": method,
        "region": REGION,
        "transient_limit": FOREARM.transient_force,
        "quasi_static_limit": FOREARM.quasi_static_force,
        "forearm_stiffness": FOREARM.stiffness,
        "forearm_mass": FOREARM.human_mass,
        "task_speed": setup.task_speed,
        "contact_link": setup.contact_link,
        "rehearsal": {
            "impact_speed": setup.impact_speed,
            "effective_mass": setup.effective_mass,
            "predicted_peak": setup.predicted_peak,
        },
        "runs": metrics,
    }
    files.append(write_summary(folder / "summary.json", summary))
    return ScenarioResult("iso15066", summary, table(summary), tuple(files))


def table(summary: dict) -> tuple[TableRow, ...]:
    """The printed comparison: ISO's limit beside each run's number."""
    u, lim = summary["runs"]["unlimited"], summary["runs"]["limited"]
    transient, quasi = summary["transient_limit"], summary["quasi_static_limit"]
    tag = f"{summary['robot']}, {summary['plant']}"
    slowed = lim["arrival_time"] / u["arrival_time"] if u["arrival_time"] else math.nan
    return (
        TableRow(
            f"[{tag}] unlimited: peak force (N)",
            f"≤ {transient:g} (transient)",
            _fmt(u["peak_force"]),
        ),
        TableRow(
            f"[{tag}] limited: peak force (N)",
            f"≤ {transient:g} (transient)",
            _fmt(lim["peak_force"]),
        ),
        TableRow(
            f"[{tag}] unlimited: largest later contact, ≥ {QUASI_STATIC_AFTER:g} s after "
            "the peak (N)",
            f"≤ {transient:g} (transient)",
            _fmt(u.get("force_after_peak")),
        ),
        TableRow(
            f"[{tag}] limited: largest later contact, ≥ {QUASI_STATIC_AFTER:g} s after "
            "the peak (N)",
            f"≤ {transient:g} (transient)",
            _fmt(lim.get("force_after_peak")),
        ),
        TableRow(
            f"[{tag}] unlimited / limited: quasi-static force, last {SETTLED_WINDOW:g} s (N)",
            f"≤ {quasi:g} (quasi-static)",
            f"{_fmt(u['quasi_static_force'])} / {_fmt(lim['quasi_static_force'])}",
        ),
        TableRow(
            f"[{tag}] two-mass prediction of the unlimited peak (N)",
            "—",
            _fmt(summary["rehearsal"]["predicted_peak"]),
        ),
        TableRow(
            f"[{tag}] EE arrival, unlimited / limited (s)",
            "—",
            f"{_fmt(u['arrival_time'], 3)} / {_fmt(lim['arrival_time'], 3)}",
        ),
        TableRow(
            f"[{tag}] task slowed: arrival time ratio, least task scale",
            "—",
            f"{_fmt(slowed, 2)}×, {_fmt(lim['min_task_scale'], 3)}",
        ),
        TableRow(
            f"[{tag}] limited: ticks the reaction alone was over a limit (kept)",
            "—",
            f"{lim['reaction_over_limit_ticks']}",
        ),
    ) + tuple(
        TableRow(
            f"[{tag}] {run}: MuJoCo's contact stiffness at the peak (N/mm)",
            f"{FOREARM.stiffness / 1e3:g} (ISO forearm)",
            _fmt(summary["runs"][run]["contact_stiffness_at_peak"] / 1e3),
        )
        for run in ("unlimited", "limited")
        if "contact_stiffness_at_peak" in summary["runs"][run]
    )
