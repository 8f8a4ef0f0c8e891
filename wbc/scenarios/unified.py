"""One run through every mode (Section 5): cooperative → autonomous → contact → resume.

* ``0 ≤ t < HAND_RELEASE``: cooperative mode; a hand (spring ``k_h`` =
  :data:`HUMAN_STIFFNESS`) guides the EE along a minimum-jerk path and lets go halfway, at
  its peak speed (~0.94 ``v_max``): the mode switch happens with the EE moving at speed.
* ``t ≥ HAND_RELEASE``: autonomous mode toward :data:`TARGET_OFFSET` from where the hand
  left the EE (variable stiffness, ``v_max``). The mode change keeps the velocity state:
  bumpless if the command's acceleration at the switch is ordinary and its jerk no more
  than the released hand's force step itself causes (``Δf/(M T)``).
* A forearm (2 kg, held, as in :mod:`wbc.scenarios.collision`) is put in the EE's way
  during the autonomous motion: it appears at :data:`FOREARM_ON` and is withdrawn at
  :data:`FOREARM_OFF`. The EE hits it, the contact admittance takes priority, the force
  falls back to zero, the contact is released and the motion resumes to the target from
  wherever the arm is — no trajectory to catch up with. With the controller's default
  release rule (50 ms under 1 N) the goal pulls the EE back onto the forearm while it is
  still there: a few light taps (each met by a new contact admittance) until it is withdrawn.

The forearm is placed from an obstacle-free rehearsal: one link-plus-forearm radius ahead of
the EE along its velocity at :data:`IMPACT_TIME`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import wbc
from wbc.controller.config import DEFAULT_PERIOD, ControllerConfig
from wbc.errors import UnsupportedRobotError
from wbc.scenarios import collision, plots
from wbc.scenarios.cooperative import Hand
from wbc.scenarios.provenance import collects_runs, scenario_config
from wbc.scenarios.result import ScenarioResult, TableRow, progress_bar, write_summary
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.simulation import Capsule, HuntCrossley, Obstacle, RunLog, SimulatedPlant, make_plant

START_Q = np.array([0.3, 0.9, 0.6, 0.3])
HAND_DISPLACEMENT = np.array([0.2, 0.0, 0.0])
HAND_DURATION = 1.6
HAND_RELEASE = 0.8  # halfway along the hand's path: the EE moves at its peak speed
HUMAN_STIFFNESS = 2000.0
TARGET_OFFSET = np.array([-0.45, -0.25])
IMPACT_TIME = 2.3
FOREARM_ON = 2.0
FOREARM_OFF = 2.9
DURATION = 4.8
V_MAX = 0.25
VIRTUAL_MASS = ControllerConfig().mass  # the controller's default M (kg)


class _Hand(Hand):
    """The guiding hand, which lets go at :data:`HAND_RELEASE`."""

    def __call__(self, t: float, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        return super().__call__(t, p, v) if t < HAND_RELEASE else np.zeros(3)


def _controller(robot: wbc.Robot, method: str) -> wbc.UnifiedController:
    return wbc.UnifiedController(robot, scenario_config(method=method, v_max=V_MAX))


def _run(
    robot, method, obstacles, duration, progress=None, meta=None, plant_kind: str = "pinocchio"
) -> tuple[RunLog, dict]:
    hand = _Hand(robot.ee_position(START_Q), HAND_DISPLACEMENT, HAND_DURATION, HUMAN_STIFFNESS)
    plant = make_plant(plant_kind, robot, START_Q, obstacles=obstacles, ee_force=hand)
    state: dict = {"target": None}

    def inputs(t: float, p: SimulatedPlant) -> dict:
        if t < HAND_RELEASE:
            return {"mode": "cooperative"}
        if state["target"] is None:  # the goal is set when the hand lets go
            state["target"] = p.ee_position()[:2] + TARGET_OFFSET
        return {"mode": "autonomous", "target": state["target"]}

    log = run_loop(
        robot,
        _controller(robot, method),
        plant,
        LoopConfig(duration=duration),
        inputs,
        meta or {},
        progress,
    )
    return log, state


def place_forearm(robot: wbc.Robot, method: str = "kkt", plant_kind: str = "pinocchio") -> Capsule:
    """Rehearse without the forearm; put it ahead of the EE at :data:`IMPACT_TIME`."""
    log, _ = _run(robot, method, (), IMPACT_TIME + DEFAULT_PERIOD, plant_kind=plant_kind)
    arrays = log.arrays()
    p, v = arrays["ee_pos"][-1], arrays["ee_vel"][-1]
    reach = 0.04 + collision.FOREARM_RADIUS
    centre = p + reach * v / np.linalg.norm(v)
    return Capsule(centre - [0, 0, 0.15], centre + [0, 0, 0.15], collision.FOREARM_RADIUS)


def simulate(
    robot: wbc.Robot,
    method: str = "kkt",
    duration: float = DURATION,
    progress=None,
    plant_kind: str = "pinocchio",
) -> tuple[RunLog, np.ndarray]:
    """The full run; returns (log, target)."""
    forearm = Obstacle(
        "forearm",
        place_forearm(robot, method, plant_kind),
        HuntCrossley(
            collision.FOREARM_STIFFNESS, collision.FOREARM_EXPONENT, collision.FOREARM_ALPHA
        ),
        mass=collision.FOREARM_MASS,
        hold_stiffness=collision.FOREARM_HOLD_STIFFNESS,
        hold_damping=collision.FOREARM_HOLD_DAMPING,
        soft=collision.FOREARM_SOFT,
        active_from=FOREARM_ON,
        active_until=FOREARM_OFF,
    )
    meta = {
        "robot": robot.name,
        "scenario": "unified",
        "run": "unified",
        "method": method,
        "obstacles": [forearm.to_dict()],
        "hand_release": HAND_RELEASE,
        "v_max": V_MAX,
        "human_stiffness": HUMAN_STIFFNESS,
        "plant": plant_kind,
    }
    log, state = _run(robot, method, [forearm], duration, progress, meta, plant_kind)
    log.meta["target"] = state["target"].tolist()
    return log, state["target"]


def switch_smoothness(arrays: dict[str, np.ndarray], switch: int) -> dict[str, float]:
    """EE speed at the mode switch; the commanded EE acceleration and jerk there, against the
    run's 99th percentiles and the jerk the released hand's force step alone causes."""
    dt = float(arrays["t"][1] - arrays["t"][0])
    command = arrays["ee_vel_cmd"][:, :2]
    accel = np.diff(command, axis=0, prepend=command[:1]) / dt
    jerk = np.diff(accel, axis=0, prepend=accel[:1]) / dt
    accel_norm, jerk_norm = np.linalg.norm(accel, axis=1), np.linalg.norm(jerk, axis=1)
    window = slice(max(switch - 2, 0), switch + 3)  # the force is sensed one tick late
    force = arrays["ee_force"][:, :2]
    step = float(np.linalg.norm(force[switch - 1] - force[switch]))
    mass = float(np.min(VIRTUAL_MASS))
    return {
        "speed_at_switch": float(np.linalg.norm(arrays["ee_vel"][switch - 1, :2])),
        "command_acceleration_at_switch": float(accel_norm[window].max()),
        "command_acceleration_p99": float(np.percentile(accel_norm, 99)),
        "command_jerk_at_switch": float(jerk_norm[window].max()),
        "command_jerk_p99": float(np.percentile(jerk_norm, 99)),
        "hand_force_step": step,
        "force_step_jerk": step / (mass * dt),
    }


def unified_metrics(arrays: dict[str, np.ndarray], target: np.ndarray) -> dict:
    t = arrays["t"]
    switch = int(np.argmax(arrays["mode"] == 1))
    jumps = np.linalg.norm(np.diff(arrays["qdot_cmd"], axis=0), axis=1)
    force = arrays["contact_force_peak"]
    touching = np.flatnonzero(force > 0)
    active = np.flatnonzero(arrays["contact_active"])
    speed = np.linalg.norm(arrays["ee_vel"][:, :2], axis=1)
    auto = arrays["mode"] == 1
    return {
        "mode_switch_time": float(t[switch]),
        "command_jump_at_switch": float(jumps[switch - 1]),
        "command_jump_typical": float(np.percentile(jumps, 99)),
        "impact_time": float(t[touching[0]]) if touching.size else float("nan"),
        "peak_force": float(force.max()),
        "contact_released_time": float(t[active[-1]]) if active.size else float("nan"),
        "peak_speed_autonomous": float(speed[auto].max()),
        "final_error": float(np.linalg.norm(arrays["ee_pos"][-1, :2] - target)),
        **switch_smoothness(arrays, switch),
        "stability_switch_ticks": int(np.sum(arrays["delta"][~auto] < 1.0)),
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
    if robot_name != "planar4":
        raise UnsupportedRobotError("the unified scenario runs on planar4")
    robot = wbc.load_robot(robot_name)
    with progress_bar(int(DURATION / DEFAULT_PERIOD), "unified", progress) as advance:
        log, target = simulate(robot, method, DURATION, advance, plant)
    files = [log.save(out_dir / "unified.npz")]
    arrays = log.arrays()
    metrics = unified_metrics(arrays, target)
    files.append(
        plots.unified_figure(
            arrays,
            target,
            log.meta["obstacles"][0],
            collision.PAIN_THRESHOLD,
            out_dir / "unified.png",
        )
    )
    summary = {
        "robot": robot_name,
        "method": method,
        "plant": plant,
        "target": target.tolist(),
        **metrics,
    }
    files.append(write_summary(out_dir / "summary.json", summary))
    m = metrics
    setup = (
        f"planar4, {plant} plant, hand spring {HUMAN_STIFFNESS:g} N/m lets go at "
        f"{HAND_RELEASE:g} s, the collision scenario's forearm {FOREARM_ON:g}–{FOREARM_OFF:g} s"
    )
    table = (
        TableRow(
            "EE speed at the cooperative → autonomous switch (m/s)",
            "—",
            f"{m['speed_at_switch']:.3f} (v_max {V_MAX:g})",
            "≥ 0.5 v_max (switch while moving)",
            setup,
        ),
        TableRow(
            "at the switch: joint command jump (rad/s)",
            'Eq. 45: "the exact same admittance equation" in both modes',
            f"{m['command_jump_at_switch']:.4f} (99th pct tick: {m['command_jump_typical']:.4f})",
            "< 2 × the 99th percentile",
            setup,
        ),
        TableRow(
            "at the switch: commanded EE acceleration (m/s²)",
            "—",
            f"{m['command_acceleration_at_switch']:.2f} "
            f"(99th pct: {m['command_acceleration_p99']:.2f})",
            "< the 99th percentile",
            setup,
        ),
        TableRow(
            "at the switch: commanded EE jerk (m/s³)",
            "—",
            f"{m['command_jerk_at_switch']:.0f} (the hand's {m['hand_force_step']:.1f} N "
            f"step alone: {m['force_step_jerk']:.0f})",
            "≤ 1.2 × the force step's",
            setup,
        ),
        TableRow(
            "collision during autonomous motion: peak (N)",
            'reaction peaks "considerably lower than the unified pain tolerance threshold"',
            f"{m['peak_force']:.1f}",
            f"< 0.5 × {collision.PAIN_THRESHOLD:.0f} N (the project's threshold)",
            setup,
        ),
        TableRow(
            "autonomous peak speed / v_max",
            'Eqs. 15–16: "velocity is always under v_max"',
            f"{m['peak_speed_autonomous'] / V_MAX:.3f}",
            "≤ 1.02",
            setup,
        ),
        TableRow(
            "final distance to target (mm)",
            "—",
            f"{m['final_error'] * 1e3:.2f}",
            "< 2",
            setup,
        ),
    )
    return ScenarioResult("unified", summary, table, tuple(files))
