"""One run through every mode (Section 5): cooperative → autonomous → contact → resume.

* ``0 ≤ t < HAND_RELEASE``: cooperative mode; a hand (spring ``k_h`` =
  :data:`HUMAN_STIFFNESS`) guides the EE along a minimum-jerk path, then lets go.
* ``t ≥ HAND_RELEASE``: autonomous mode toward :data:`TARGET_OFFSET` from where the hand
  left the EE (variable stiffness, ``v_max``). The mode change keeps the velocity state.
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
from wbc.controller.config import DEFAULT_PERIOD
from wbc.scenarios import collision, plots
from wbc.scenarios.cooperative import Hand
from wbc.scenarios.provenance import scenario_config
from wbc.scenarios.result import ScenarioResult, TableRow, progress_bar, write_summary
from wbc.scenarios.runner import LoopConfig, run_loop
from wbc.simulation import Capsule, HuntCrossley, Obstacle, RunLog, SimulatedPlant, make_plant

START_Q = np.array([0.3, 0.9, 0.6, 0.3])
HAND_DISPLACEMENT = np.array([0.2, 0.0, 0.0])
HAND_DURATION = 1.2
HAND_RELEASE = 1.5
HUMAN_STIFFNESS = 2000.0
TARGET_OFFSET = np.array([-0.45, -0.25])
IMPACT_TIME = 2.3
FOREARM_ON = 2.0
FOREARM_OFF = 2.9
DURATION = 4.8
V_MAX = 0.25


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
        "stability_switch_ticks": int(np.sum(arrays["delta"][~auto] < 1.0)),
    }


def reproduce(
    out_dir: Path,
    robot_name: str = "planar4",
    method: str = "kkt",
    quick: bool = False,
    progress: bool = True,
    plant: str = "pinocchio",
) -> ScenarioResult:
    if robot_name != "planar4":
        raise ValueError("the unified scenario runs on planar4")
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
    table = (
        TableRow(
            "cooperative → autonomous: command jump (rad/s)",
            "bumpless",
            f"{metrics['command_jump_at_switch']:.4f} (99th pct tick: "
            f"{metrics['command_jump_typical']:.4f})",
        ),
        TableRow(
            "collision during autonomous motion: peak (N)",
            f"under {collision.PAIN_THRESHOLD:.0f}",
            f"{metrics['peak_force']:.1f}",
        ),
        TableRow(
            "autonomous peak speed / v_max",
            "≤ 1",
            f"{metrics['peak_speed_autonomous'] / V_MAX:.3f}",
        ),
        TableRow(
            "final distance to target (mm)", "reaches it", f"{metrics['final_error'] * 1e3:.2f}"
        ),
    )
    return ScenarioResult("unified", summary, table, tuple(files))
