"""Autonomous motion by variable stiffness (Section 3): Fig. 2 (synchronisation), Fig. 3.

One point-to-point motion on the plant (:func:`simulate_motion`, the controller in
autonomous mode with the goal as its only input), compared with

* the same admittance law with each axis limited to ``v_max`` on its own (the paper's
  "setting each component of ṗ_max to v_max"): axes arrive at different times and the speed
  norm exceeds ``v_max`` (Fig. 2). This comparison is the admittance alone, integrated per
  axis with the library's Eq. 16 / Eq. 8 functions — no robot;
* a trapezoidal-velocity trajectory (cruise at ``v_max``, the acceleration of the
  variable-stiffness motion's peak) and a 5th-order polynomial (rest-to-rest, peak speed
  ``v_max``: duration ``15 D / (8 v_max)``) over the same distance (Fig. 3).

Arrival: the first time the EE stays within :data:`ARRIVAL_TOLERANCE` of the goal (per
axis for Fig. 2).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import wbc
from wbc.admittance.autonomous import reference_damping, stiffness_cap, variable_stiffness
from wbc.admittance.discrete import spring_step
from wbc.controller.config import DEFAULT_PERIOD
from wbc.errors import UnsupportedRobotError
from wbc.scenarios import plots
from wbc.scenarios.provenance import collects_runs, scenario_config
from wbc.scenarios.result import ScenarioResult, TableRow, progress_bar, write_summary
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.simulation import RunLog, make_plant

V_MAX = 0.25
ARRIVAL_TOLERANCE = 1e-3
#: Start configurations and goal offsets (m) per robot.
STARTS = {
    "planar4": (np.array([0.3, 0.9, 0.6, 0.3]), np.array([0.4, -0.2])),
    "panda": (np.array([0.0, -0.4, 0.0, -2.2, 0.0, 1.9, 0.8]), np.array([0.25, -0.15, 0.1])),
}


def load(robot_name: str) -> wbc.Robot:
    if robot_name not in STARTS:
        raise UnsupportedRobotError(
            f"autonomous scenarios run on {sorted(STARTS)}, not {robot_name!r}"
        )
    return wbc.load_robot(robot_name, m=None if robot_name == "planar4" else 3)


def controller(robot: wbc.Robot, method: str = "kkt", v_max: float = V_MAX):
    return wbc.UnifiedController(
        robot, scenario_config(period=DEFAULT_PERIOD, method=method, v_max=v_max)
    )


def simulate_motion(
    robot: wbc.Robot,
    duration: float,
    method: str = "kkt",
    progress=None,
    name: str = "variable_stiffness",
    plant_kind: str = "pinocchio",
) -> tuple[RunLog, np.ndarray]:
    """The controller drives the plant from the start to the goal; returns (log, goal)."""
    q0, offset = STARTS[robot.name]
    goal = robot.ee_pose(q0) + offset
    plant = make_plant(plant_kind, robot, q0)
    meta = {
        "robot": robot.name,
        "scenario": "autonomous",
        "run": name,
        "method": method,
        "v_max": V_MAX,
        "target": goal.tolist(),
        "start": robot.ee_pose(q0).tolist(),
        "obstacles": [],
        "plant": plant_kind,
    }
    log = run_loop(
        robot,
        controller(robot, method),
        plant,
        LoopConfig(duration=duration),
        lambda t, p: {"mode": "autonomous", "target": goal},
        meta,
        progress,
    )
    return log, goal


def per_axis_limited(
    offset: np.ndarray,
    duration: float,
    mass: float = 5.0,
    zeta: float = 1.0,
    cap_distance: float = 0.02,
    period: float = DEFAULT_PERIOD,
) -> tuple[np.ndarray, np.ndarray]:
    """Each axis on its own law, ``|Δ_i|`` for ``‖Δ‖`` (no Eq. 15): positions and velocities."""
    cap = float(stiffness_cap(mass, V_MAX, zeta, cap_distance))
    x = -np.asarray(offset, dtype=float)  # error p − p_d
    v = np.zeros_like(x)
    xs, vs = [], []
    for _ in range(int(round(duration / period))):
        k = [float(variable_stiffness(abs(xi), mass, V_MAX, zeta, cap)) for xi in x]
        c = [float(reference_damping(np.array(ki), np.array(mass), zeta)) for ki in k]
        v = np.array(
            spring_step([mass] * len(x), c, k, period, x.tolist(), v.tolist(), [0.0] * len(x))
        )
        x = x + period * v
        xs.append(x + offset)
        vs.append(v)
    return np.array(xs), np.array(vs)


def trapezoid(distance: float, v_max: float, accel: float, t: np.ndarray) -> np.ndarray:
    """Path length ``s(t)`` of a trapezoidal-velocity profile (triangular if too short)."""
    t_acc = v_max / accel
    if accel * t_acc**2 > distance:  # never reaches v_max
        t_acc = np.sqrt(distance / accel)
        v_max = accel * t_acc
    t_cruise = (distance - accel * t_acc**2) / v_max
    total = 2 * t_acc + t_cruise
    s = np.where(
        t < t_acc,
        0.5 * accel * t**2,
        np.where(
            t < t_acc + t_cruise,
            0.5 * accel * t_acc**2 + v_max * (t - t_acc),
            distance - 0.5 * accel * np.clip(total - t, 0, None) ** 2,
        ),
    )
    return np.where(t >= total, distance, s)


def quintic(distance: float, v_max: float, t: np.ndarray) -> np.ndarray:
    """Rest-to-rest 5th-order polynomial with peak speed ``v_max`` (``T = 15 D / 8 v_max``)."""
    total = 15.0 * distance / (8.0 * v_max)
    tau = np.clip(t / total, 0.0, 1.0)
    return distance * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)


def arrival_time(t: np.ndarray, error: np.ndarray, tolerance: float = ARRIVAL_TOLERANCE) -> float:
    """First time after which ``|error|`` stays within ``tolerance`` (NaN if never)."""
    outside = np.flatnonzero(np.abs(error) > tolerance)
    if outside.size == 0:
        return float(t[0])
    return float(t[outside[-1] + 1]) if outside[-1] + 1 < len(t) else float("nan")


def motion_metrics(arrays: dict[str, np.ndarray], goal: np.ndarray, start: np.ndarray) -> dict:
    """Peak speed, per-axis arrival, overshoot beyond the goal, final error."""
    t = arrays["t"]
    m = goal.size
    p = arrays["ee_pos"][:, :m]
    speed = np.linalg.norm(arrays["ee_vel"][:, :m], axis=1)
    direction = (goal - start) / np.linalg.norm(goal - start)
    progress = (p - start) @ direction
    arrivals = [arrival_time(t, p[:, i] - goal[i]) for i in range(m)]
    return {
        "peak_speed": float(speed.max()),
        "v_max": V_MAX,
        "arrival_per_axis": arrivals,
        "arrival_spread": float(np.max(arrivals) - np.min(arrivals)),
        "arrival": arrival_time(t, np.linalg.norm(p - goal, axis=1)),
        "overshoot": float(max(progress.max() - np.linalg.norm(goal - start), 0.0)),
        "final_error": float(np.linalg.norm(p[-1] - goal)),
        "servo_saturated_ticks": int(np.sum(arrays["tau_saturated"].any(axis=1))),
    }


@collects_runs
def reproduce(
    out_dir: Path,
    robot_name: str = "planar4",
    method: str = "kkt",
    quick: bool = False,
    progress: bool = True,
    plant: str = "pinocchio",
) -> ScenarioResult:
    """Fig. 2 and Fig. 3 from one plant run plus the comparison profiles."""
    robot = load(robot_name)
    duration = 2.6 if quick else 3.6
    with progress_bar(int(duration / DEFAULT_PERIOD), "autonomous", progress) as advance:
        log, goal = simulate_motion(robot, duration, method, advance, plant_kind=plant)
    files = [log.save(out_dir / "variable_stiffness.npz")]
    arrays = log.arrays()
    q0, offset = STARTS[robot_name]
    start = goal - offset
    metrics = motion_metrics(arrays, goal, start)
    t = arrays["t"]
    xs, vs = per_axis_limited(offset, duration)
    per_axis_arrivals = [arrival_time(t, xs[:, i] - offset[i]) for i in range(offset.size)]
    speed = np.linalg.norm(arrays["ee_vel"][:, : offset.size], axis=1)
    accel = float(np.max(np.abs(np.gradient(speed, t))[: len(t) // 2]))
    distance = float(np.linalg.norm(offset))
    s_trap, s_quin = trapezoid(distance, V_MAX, accel, t), quintic(distance, V_MAX, t)
    np.savez_compressed(
        out_dir / "comparison.npz",
        t=t,
        per_axis_pos=xs,
        per_axis_vel=vs,
        trapezoid_s=s_trap,
        quintic_s=s_quin,
        distance=distance,
    )
    files.append(out_dir / "comparison.npz")
    files += plots.autonomous_figures(arrays, start, goal, xs, vs, s_trap, s_quin, V_MAX, out_dir)
    summary = {
        "robot": robot_name,
        "method": method,
        "goal": goal.tolist(),
        "start": start.tolist(),
        "variable_stiffness": metrics,
        "per_axis_limited": {
            "arrival_per_axis": per_axis_arrivals,
            "arrival_spread": float(np.nanmax(per_axis_arrivals) - np.nanmin(per_axis_arrivals)),
            "peak_speed": float(np.linalg.norm(vs, axis=1).max()),
        },
        "trapezoid": {"acceleration": accel, "duration": distance / V_MAX + V_MAX / accel},
        "quintic": {"duration": 15 * distance / (8 * V_MAX)},
    }
    files.append(write_summary(out_dir / "summary.json", summary))
    pa = summary["per_axis_limited"]
    free_motion = f"{robot_name}, {plant} plant, free motion to the goal"
    per_axis = f"{robot_name}, per-axis v_max profile (no plant)"
    comparison = f"{robot_name}, {plant} plant; trapezoid and quintic profiles (no plant)"
    table = (
        # ``paper``: the paper's own words (Section 6.1); ``target``: the tests' bounds.
        TableRow(
            "peak speed / v_max (Eq. 15)",
            '"velocity is always under v_max"',
            f"{metrics['peak_speed'] / V_MAX:.3f}",
            "≤ 1.02",
            free_motion,
        ),
        TableRow(
            "arrival spread between axes (s)",
            '"synchronize the motion on all axes" (Fig. 2)',
            f"{metrics['arrival_spread']:.3f}",
            "< 0.05",
            free_motion,
        ),
        TableRow(
            "per-axis v_max instead: spread (s)",
            '"a non-synchronized motion on each axis"',
            f"{pa['arrival_spread']:.3f}",
            "> 0.5",
            per_axis,
        ),
        TableRow(
            "per-axis v_max instead: peak speed / v_max",
            '"the norm of the robot velocity will be above the value of v_max"',
            f"{pa['peak_speed'] / V_MAX:.3f}",
            "> 1.2",
            per_axis,
        ),
        TableRow(
            "overshoot (mm), ζ = 1",
            '— (too low a damping: "an oscillatory behaviour")',
            f"{metrics['overshoot'] * 1e3:.2f}",
            "< 1",
            free_motion,
        ),
        TableRow(
            "arrival (s) vs trapezoid / quintic",
            '"similar to those produced by other approaches" (Fig. 3)',
            f"{metrics['arrival']:.2f} vs {summary['trapezoid']['duration']:.2f} / "
            f"{summary['quintic']['duration']:.2f}",
            "between the v_max bound and the quintic",
            comparison,
        ),
    )
    return ScenarioResult("autonomous", summary, table, tuple(files))
